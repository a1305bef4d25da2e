"""CameraFramePose: a free-flying camera's pose (from CameraKinematics) as the pose of a
SceneGraph frame, so that an RgbdSensor on that frame renders what the camera sees."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.geometry import FramePoseVector
from pydrake.systems.framework import LeafSystem

from ..core.camera_pose import vector_to_pose


class CameraFramePose(LeafSystem):
    """Ports: input ``camera_pose`` (7: quaternion w, x, y, z of R_WC, then p_WC m); output
    ``geometry_pose`` (FramePoseVector: X_WC for ``frame_id``, for SceneGraph's source pose
    port). No state."""

    def __init__(self, frame_id):
        super().__init__()
        self.frame_id = frame_id
        self._pose = self.DeclareVectorInputPort("camera_pose", 7)
        self.DeclareAbstractOutputPort("geometry_pose", lambda: AbstractValue.Make(FramePoseVector()), self._calc)

    def _calc(self, context, output):
        poses = FramePoseVector()
        poses.set_value(self.frame_id, vector_to_pose(self._pose.Eval(context)))
        output.set_value(poses)


__all__ = ["CameraFramePose"]
