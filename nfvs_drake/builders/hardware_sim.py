"""The simulated robot and camera that speak only LCM: what ``nfvs-drake hardware-sim`` runs.

Built as Drake's ``examples/hardware_sim`` builds its robot, from Drake's own pieces:

    IIWA_COMMAND ─► BuildIiwaControl (LcmSubscriberSystem ─► IiwaCommandReceiver ─► SimIiwaDriver,
                    position mode) ─► MultibodyPlant (iiwa, the target) ─► IiwaStatusSender ─► IIWA_STATUS (200 Hz)
                                      └─► RgbdSensor ─► [LensWarp] ─► ImageToLcmImageArrayT ─► image channel

The camera always renders and publishes ``lcmt_image_array`` frames at ``camera.frame_rate_hz``
on ``hardware.image_channel`` (``header.utime`` = the capture time in µs of this
simulator's clock), whatever the scenario's ``camera.kind``, because a real camera sends
images; a lens with distortion warps them as a real lens would. The ground truth (true
features, camera pose, joint state) is exported as ``camera.true_features``,
``camera.pose``, ``camera.point_depths`` and ``iiwa.state`` for the truth logger of
``runs/hardware_sim_run.py`` — nothing of it goes on the bus.
"""

from __future__ import annotations

import dataclasses
import zlib

import numpy as np
from drake import lcmt_image, lcmt_image_array
from pydrake.geometry import SceneGraph
from pydrake.manipulation import BuildIiwaControl, IiwaDriver
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, _Serializer_
from pydrake.systems.primitives import LogVectorOutput
from pydrake.systems.sensors import ImageToLcmImageArrayT, PixelType, RgbdSensor

from ..core.lens_distortion import is_identity
from ..robot.iiwa_model import ArmHandles, add_iiwa
from ..scenarios import Scenario, validate
from ..systems import ArmCamera, LensWarp
from ..vision.rendering import add_rgbd_sensor
from ..vision.synthetic_camera import SyntheticCamera
from ..vision.undistortion import DistortionWarp
from . import ports
from .arm_plant import initial_posture, make_arm_plants

TRUTH_PERIOD_S = 0.01  # s, the ground truth's log period
PLANT_TIME_STEP_S = 0.001  # s: a discrete plant, as Drake's hardware_sim (cheap, regular steps at real time)


@dataclasses.dataclass
class HardwareSim:
    """The hardware simulator's Diagram and handles."""

    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    arm: ArmHandles
    control_plant: MultibodyPlant
    camera: ArmCamera  # the analytic camera: ground truth only
    sensor: RgbdSensor
    image_publisher: LcmPublisherSystem | None  # None: camera=False
    q_initial: np.ndarray  # rad, the plant's initial posture (IK of the scenario's initial camera pose)
    truth: dict  # name -> VectorLogSink of the ground truth


def build_hardware_sim(scenario: Scenario, lcm, *, camera: bool = True, image_channel: str | None = None) -> HardwareSim:
    """The Diagram of the module docstring on the ``pydrake.lcm.DrakeLcm`` ``lcm`` (its own
    ``LcmInterfaceSystem`` polls it, as Drake's hardware_sim does). ``camera=False``: no
    image publisher (a :class:`CameraRig` in another process renders instead, so that a
    20 ms render never delays a 5 ms status). The truth is logged every TRUTH_PERIOD_S in
    ``truth`` (VectorLogSinks: ``features``, ``camera_pose``, ``point_depths``, ``joint_state``).
    ``image_channel``: publish the frames there instead of ``hardware.image_channel``."""
    s = validate(scenario)
    h = s.hardware
    builder = DiagramBuilder()
    builder.AddSystem(LcmInterfaceSystem(lcm))
    plants = make_arm_plants(s, builder, time_step=PLANT_TIME_STEP_S)
    plant, arm = plants.plant, plants.arm
    plant.set_name("iiwa_plant")
    _, q0 = initial_posture(s, plants.control_plant, plants.control_arm)
    plant.SetDefaultPositions(arm.model, q0)
    driver = IiwaDriver(control_mode="position_only", lcm_status_period=h.command_period_s)
    BuildIiwaControl(builder, lcm, plant, arm.model, driver, plants.control_plant)

    body = arm.link7.body()
    X_BC = arm.camera_frame.GetFixedPoseInBodyFrame()
    camera_sys = builder.AddSystem(ArmCamera(s.A(), s.target_points_world(), body.index(), X_BC))
    camera_sys.set_name("camera")
    builder.Connect(plant.get_body_poses_output_port(), camera_sys.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(), camera_sys.GetInputPort("body_spatial_velocities"))
    truth = {}

    sensor, to_lcm = add_lcm_camera(builder, plants.scene_graph, plant.GetBodyFrameIdOrThrow(body.index()), X_BC, s)
    publisher = None
    if camera:
        publisher = builder.AddSystem(LcmPublisherSystem.Make(image_channel or h.image_channel, lcmt_image_array, lcm,
                                                              publish_period=1.0 / s.camera.frame_rate_hz,
                                                              use_cpp_serializer=True))
        publisher.set_name("image_publisher")
        builder.Connect(to_lcm.image_array_t_msg_output_port(), publisher.get_input_port())
    for name, port in (("features", camera_sys.GetOutputPort("features")), ("camera_pose", camera_sys.GetOutputPort("camera_pose")),
                       ("point_depths", camera_sys.GetOutputPort("point_depths")),
                       ("joint_state", plant.get_state_output_port(arm.model))):
        truth[name] = LogVectorOutput(port, builder, TRUTH_PERIOD_S)
        truth[name].set_name(f"truth_{name}")

    builder.ExportOutput(camera_sys.GetOutputPort("features"), ports.TRUE_FEATURES)
    builder.ExportOutput(camera_sys.GetOutputPort("camera_pose"), ports.CAMERA_POSE)
    builder.ExportOutput(camera_sys.GetOutputPort("point_depths"), ports.POINT_DEPTHS)
    builder.ExportOutput(plant.get_state_output_port(arm.model), "iiwa.state")
    diagram = builder.Build()
    diagram.set_name("hardware_sim")
    return HardwareSim(diagram=diagram, plant=plant, scene_graph=plants.scene_graph, arm=arm,
                       control_plant=plants.control_plant, camera=camera_sys, sensor=sensor, image_publisher=publisher,
                       q_initial=q0, truth=truth)


def add_lcm_camera(builder: DiagramBuilder, scene_graph, frame_id, X_PC, s: Scenario):
    """RgbdSensor (the scenario's A) on the geometry frame ``frame_id`` ─► [LensWarp] ─►
    ImageToLcmImageArrayT (colour image "color", RGBA); returns (sensor, the converter)."""
    sensor = add_rgbd_sensor(builder, scene_graph, frame_id, X_PC, s.A(), s.camera.width, s.camera.height)
    image = sensor.color_image_output_port()
    d = s.camera.distortion()
    if not is_identity(d):  # a real lens distorts what it sees
        warp = builder.AddSystem(LensWarp(DistortionWarp(s.A(), d, s.camera.width, s.camera.height)))
        warp.set_name("lens_warp")
        builder.Connect(image, warp.GetInputPort("color_image"))
        image = warp.GetOutputPort("color_image")
    to_lcm = builder.AddSystem(ImageToLcmImageArrayT(do_compress=True))  # zlib: ~1 MB -> tens of kB a frame
    to_lcm.set_name("image_to_lcm")
    builder.Connect(image, to_lcm.DeclareImageInputPort[PixelType.kRgba8U]("color"))
    return sensor, to_lcm


class CameraRig:
    """The camera alone, for a camera process beside a real-time robot simulator: the arm at
    a given posture, the target, and :func:`add_lcm_camera`. ``image_message(q, utime)``
    renders the view from posture ``q`` (rad) and returns the serialised ``lcmt_image_array``
    with ``header.utime`` = ``utime`` (µs)."""

    # The camera process's niceness: a rendered frame costs most of a core at 30 frames/s, so
    # this camera yields the CPU to the robot's loop and to the controller.
    niceness = 10

    def __init__(self, scenario: Scenario):
        s = validate(scenario)
        builder = DiagramBuilder()
        plants = make_arm_plants(s, builder)
        self.plant, self.arm = plants.plant, plants.arm
        body = self.arm.link7.body()
        _, self.to_lcm = add_lcm_camera(builder, plants.scene_graph, self.plant.GetBodyFrameIdOrThrow(body.index()),
                                        self.arm.camera_frame.GetFixedPoseInBodyFrame(), s)
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self._plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self._serializer = _Serializer_[lcmt_image_array]()

    def image_message(self, q, utime: int) -> bytes:
        self.context.SetTime(utime * 1e-6)
        self.plant.SetPositions(self._plant_context, self.arm.model, np.asarray(q, dtype=float))
        value = self.to_lcm.image_array_t_msg_output_port().EvalAbstract(self.to_lcm.GetMyContextFromRoot(self.context))
        return bytes(self._serializer.Serialize(value))


class SyntheticCameraRig:
    """The camera process's cheap alternative to :class:`CameraRig` (``hardware-sim --camera
    synthetic``): the same ``image_message(q, utime)``, the view from posture ``q`` drawn by
    :class:`~nfvs_drake.vision.synthetic_camera.SyntheticCamera` from the camera pose of the
    forward kinematics (about 1 ms a 512² frame, against 20–30 ms of rendering), sent as an
    RGBA ``lcmt_image_array`` (image "color", alpha 255, zlib level 1) — the format in which
    Drake's ImageToLcmImageArrayT sends an RgbdSensor's colour image, as :class:`CameraRig`
    does, and the one the controller's LcmImageArrayToImages unpacks without a per-pixel
    conversion (0.6 ms a frame against 1.5 ms for RGB, measured)."""

    # The default niceness: a frame costs about a millisecond, as a real camera's frames cost
    # the controller's machine nothing. At 10 it was starved where the robot and the controller
    # run under SCHED_OTHER (no CAP_SYS_NICE: a container): a loaded 2-core CI machine went
    # 200 ms without an image.
    niceness = 0

    def __init__(self, scenario: Scenario):
        s = validate(scenario)
        self.plant = MultibodyPlant(0.0)
        self.arm = add_iiwa(self.plant, model_url=s.robot.model_url, X_L7C=s.robot.camera_mount.GetDeterministicValue(),
                            extra_packages=dict(s.robot.packages))
        self.plant.Finalize()
        self._context = self.plant.CreateDefaultContext()
        self.camera = SyntheticCamera(s)

    def image(self, q) -> np.ndarray:
        """The view from posture ``q`` (7, rad): H×W×3 uint8 RGB."""
        self.plant.SetPositions(self._context, self.arm.model, np.asarray(q, dtype=float))
        return self.camera.image(self.arm.camera_frame.CalcPoseInWorld(self._context))

    def image_message(self, q, utime: int) -> bytes:
        rgb = self.image(q)
        rgba = np.empty(rgb.shape[:2] + (4,), dtype=np.uint8)
        rgba[:, :, :3], rgba[:, :, 3] = rgb, 255
        image = lcmt_image()
        image.header.utime, image.header.frame_name = int(utime), "color"
        image.height, image.width = rgba.shape[:2]
        image.row_stride = rgba.shape[1] * 4
        image.pixel_format, image.channel_type = lcmt_image.PIXEL_FORMAT_RGBA, lcmt_image.CHANNEL_TYPE_UINT8
        image.bigendian = False
        image.compression_method = lcmt_image.COMPRESSION_METHOD_ZLIB
        image.data = zlib.compress(rgba.tobytes(), 1)
        image.size = len(image.data)
        msg = lcmt_image_array()
        msg.header.utime = int(utime)
        msg.num_images, msg.images = 1, [image]
        return msg.encode()


CAMERA_RIGS = {"rendered": CameraRig, "synthetic": SyntheticCameraRig}  # hardware-sim --camera


__all__ = ["CAMERA_RIGS", "TRUTH_PERIOD_S", "CameraRig", "SyntheticCameraRig", "HardwareSim", "add_lcm_camera", "build_hardware_sim"]
