"""The free-flying rendered camera station: the free camera (eq. 14) carrying an RgbdSensor,
so that rendered runs and campaigns need no arm.

    camera_twist ─► CameraKinematics ─camera_pose─► CameraFramePose ─► SceneGraph (target board)
                         │                                               └─► RgbdSensor ─► [LensWarp]
                         └─► camera.true_features, camera.pose, camera.point_depths    ─► detector ─► camera.features

The SceneGraph holds the scenario's target (a MultibodyPlant with no bodies registers it on
the world) and one frame, the camera's, whose pose CameraKinematics drives. The ports are
the free-flying station's plus the rendered camera's (``camera.rgb_image``,
``camera.marker_valid``, …; see ``rendered_camera.py``).
"""

from __future__ import annotations

from pydrake.geometry import GeometryFrame, MeshcatVisualizer, MeshcatVisualizerParams
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from ..scenarios import Scenario, validate
from ..systems import CameraFramePose
from . import ports
from .free_flying_station import FreeFlyingStation, make_free_camera
from .rendered_camera import add_rendered_camera
from .scene_target import add_scenario_target


def build_rendered_free_station(scenario: Scenario, *, meshcat=None, record_every: int = 0) -> FreeFlyingStation:
    """The station of the module docstring (``camera.kind: rendered``, ``robot.kind: free_flying``)."""
    s = validate(scenario)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    add_scenario_target(plant, s)
    plant.Finalize()
    source = scene_graph.RegisterSource("free_camera")
    frame = scene_graph.RegisterFrame(source, GeometryFrame("camera"))
    camera = builder.AddSystem(make_free_camera(s))
    camera.set_name("camera")
    pose = builder.AddSystem(CameraFramePose(frame))
    pose.set_name("camera_frame_pose")
    builder.Connect(camera.GetOutputPort("camera_pose"), pose.GetInputPort("camera_pose"))
    builder.Connect(pose.GetOutputPort("geometry_pose"), scene_graph.get_source_pose_port(source))
    rendered = add_rendered_camera(builder, scene_graph, frame, RigidTransform(), s, record_every)
    builder.ExportInput(camera.GetInputPort("camera_twist"), ports.CAMERA_TWIST)
    builder.ExportOutput(camera.GetOutputPort("features"), ports.TRUE_FEATURES)
    builder.ExportOutput(camera.GetOutputPort("camera_pose"), ports.CAMERA_POSE)
    builder.ExportOutput(camera.GetOutputPort("point_depths"), ports.POINT_DEPTHS)
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, MeshcatVisualizerParams(publish_period=1 / 30))
    diagram = builder.Build()
    diagram.set_name("rendered_free_station")
    return FreeFlyingStation(diagram=diagram, camera=camera, frame_rate_hz=s.camera.frame_rate_hz,
                             detector=rendered.detector)


__all__ = ["build_rendered_free_station"]
