"""ArmCamera: the ideal pinhole camera rigidly attached to a MultibodyPlant body (eqs. 7–9)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.framework import LeafSystem

from ..core.camera_model import check_intrinsics, project_points_or_nan
from ..core.camera_pose import points_in_camera
from ..core.kernels import camera_kernel, kernels_enabled
from .cached_value import declare_object_cache


class ArmCamera(LeafSystem):
    """Analytic image of the target seen from a camera mounted on a plant body.

    X_WC = X_WB · X_BC with X_WB the body's pose from the plant's ``body_poses`` output.
    The image is p_i = A m̄_i / z_i (eq. 8) with m̄_i the target points in C. The realised
    camera twist, for comparing with the commanded one, is the body's spatial velocity
    shifted to C and expressed in C, in the paper's order [v_c; ω_c].

    Ports (same names as :class:`CameraKinematics` so loops and monitors are shared):
      inputs ``body_poses`` and ``body_spatial_velocities`` (abstract, from the plant).
      outputs ``features`` (8, px), ``camera_pose`` (7: quaternion w,x,y,z of R_WC, then
      p_WC m), ``point_depths`` (4, m), ``camera_twist`` (6: v_c m/s, ω_c rad/s, in C).
    No state: everything follows from the plant's state.
    """

    def __init__(self, A, target_points_W, body_index, X_BC: RigidTransform):
        super().__init__()
        self.A = check_intrinsics(A)
        self.points_W = np.asarray(target_points_W, dtype=float).reshape(-1, 3)
        self.body_index = int(body_index)
        self.X_BC = X_BC
        self._X_BC_matrix = np.ascontiguousarray(X_BC.GetAsMatrix4())
        self._compiled = kernels_enabled()  # core/kernels/camera_kernel.body_view; else the pydrake/numpy below
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._vels = self.DeclareAbstractInputPort("body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        pose_dep = {self._poses.ticket()}
        # (R_WC, p_WC, camera-frame points, features) once per plant pose: three outputs read it.
        self._view = declare_object_cache(self, "camera view", self._compute_view, pose_dep)
        self.DeclareVectorOutputPort("features", 8, lambda c, o: o.SetFromVector(self._view.Eval(c)[3]),
                                     prerequisites_of_calc=pose_dep)
        self.DeclareVectorOutputPort("camera_pose", 7, self._calc_pose, prerequisites_of_calc=pose_dep)
        self.DeclareVectorOutputPort("point_depths", 4, lambda c, o: o.SetFromVector(self._view.Eval(c)[2][:, 2]),
                                     prerequisites_of_calc=pose_dep)
        self.DeclareVectorOutputPort("camera_twist", 6, self._calc_twist,
                                     prerequisites_of_calc={self._poses.ticket(), self._vels.ticket()})

    def _compute_view(self, context):
        """(R_WC (3, 3), p_WC (3,) m, m̄_i (4, 3) m, p̄ (8,) px)."""
        if self._compiled:
            # C order, as the warm-up compiled it (Drake's 4×4 comes column-major: another specialisation)
            X_WB = np.ascontiguousarray(self._poses.Eval(context)[self.body_index].GetAsMatrix4())
            return camera_kernel.body_view(X_WB, self._X_BC_matrix, self.points_W, self.A)
        X_WC = self.pose(context)
        P = points_in_camera(X_WC, self.points_W)
        return X_WC.rotation().matrix(), X_WC.translation(), P, project_points_or_nan(self.A, P)

    def _calc_pose(self, context, output):
        R_WC, p_WC = self._view.Eval(context)[:2]
        q = RotationMatrix(R_WC).ToQuaternion()  # camera_pose is logged per step: Drake's conversion
        output.SetFromVector([q.w(), q.x(), q.y(), q.z(), p_WC[0], p_WC[1], p_WC[2]])

    def pose(self, context) -> RigidTransform:
        return self._poses.Eval(context)[self.body_index].multiply(self.X_BC)

    def features(self, X_WC: RigidTransform) -> np.ndarray:
        return project_points_or_nan(self.A, points_in_camera(X_WC, self.points_W))

    def _calc_twist(self, context, output):
        X_WB = self._poses.Eval(context)[self.body_index]
        V_WB = self._vels.Eval(context)[self.body_index]
        p_BC_W = X_WB.rotation().multiply(self.X_BC.translation())
        V_WC = V_WB.Shift(p_BC_W)
        R_CW = X_WB.rotation().multiply(self.X_BC.rotation()).inverse()
        output.SetFromVector(np.concatenate([R_CW.multiply(V_WC.translational()), R_CW.multiply(V_WC.rotational())]))


__all__ = ["ArmCamera"]
