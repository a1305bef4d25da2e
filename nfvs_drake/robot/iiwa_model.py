"""The KUKA LBR iiwa 14 that carries the camera: model loading, camera mount, joint limits.

The default model ships with the package (``nfvs_drake/models/iiwa14/iiwa14.sdf``) and loads
offline as ``package://nfvs_drake_models/iiwa14/iiwa14.sdf`` once :func:`register_models`
has added the package to a Drake ``PackageMap``. Any compatible model (joints
``iiwa_joint_1..7``, a body ``iiwa_link_7``, a base body ``iiwa_link_0``), e.g. Drake's
``package://drake_models/iiwa_description/sdf/iiwa14_no_collision.sdf``, loads instead
through ``model_url`` (register its package with ``extra_packages``).

Frames: the world W is the robot base frame (``iiwa_link_0`` welded at the origin). The
camera frame C is rigidly attached to ``iiwa_link_7`` by X_L7C (the flange-to-camera
transform, default: 6 cm along the flange axis z_L7, optical axis = z_L7, turned 180° about it).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import PackageMap, Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, Frame, ModelInstanceIndex

from .model_packages import forbid_downloads, packages_for_model

MODELS_DIR = Path(__file__).resolve().parent / "models"
PACKAGE_NAME = "nfvs_drake_models"
DEFAULT_IIWA_URL = f"package://{PACKAGE_NAME}/iiwa14/iiwa14.sdf"
JOINT_NAMES = tuple(f"iiwa_joint_{i}" for i in range(1, 8))
# Flange-to-camera transform X_L7C: 6 cm beyond the link-7 frame along its z axis, turned
# 180 deg about it (so that at q7 = 0 with the camera looking down, image x = world x).
# The scenario's ``robot.camera_mount`` defaults to these numbers.
CAMERA_MOUNT_XYZ_M = (0.0, 0.0, 0.06)
CAMERA_MOUNT_RPY_DEG = (0.0, 0.0, 180.0)
DEFAULT_X_L7C = RigidTransform(RollPitchYaw(np.radians(CAMERA_MOUNT_RPY_DEG)), np.array(CAMERA_MOUNT_XYZ_M))


class RobotModelError(ValueError):
    """A robot model that cannot be loaded or lacks the expected joints/bodies."""


def model_url_from(text: str) -> str:
    """The URL Drake's parser loads for a robot model given as a ``package://`` or
    ``file://`` URL or as a plain file path (absolute, or relative to the working folder;
    it becomes an absolute ``file://`` URL). RobotModelError if a file does not exist."""
    if "://" in text:
        if text.startswith("file://") and not Path(text[len("file://"):]).is_file():
            raise RobotModelError(f"robot model file {text[len('file://'):]!r} does not exist (from {text!r})")
        return text
    path = Path(text).expanduser()
    if not path.is_file():
        raise RobotModelError(f"robot model file {text!r} does not exist; give an SDF/URDF file path, or a "
                              "package:// or file:// URL")
    return "file://" + str(path.resolve())


def register_models(package_map: PackageMap, extra_packages: dict[str, str] | None = None) -> PackageMap:
    """Add ``nfvs_drake_models`` (and ``extra_packages``: name → folder) to ``package_map``."""
    if not package_map.Contains(PACKAGE_NAME):
        package_map.Add(PACKAGE_NAME, str(MODELS_DIR))
    for name, folder in (extra_packages or {}).items():
        if not (Path(folder) / "package.xml").exists():
            raise RobotModelError(f"package '{name}': folder '{folder}' has no package.xml")
        if package_map.Contains(name):  # e.g. drake_models, which Drake would otherwise download
            package_map.Remove(name)
        package_map.Add(name, str(Path(folder).resolve()))
    return package_map


@dataclasses.dataclass(frozen=True)
class JointLimits:
    """Per-joint limits of the arm (7 entries each): positions (rad), velocity (rad/s),
    effort (N·m)."""

    lower_rad: np.ndarray
    upper_rad: np.ndarray
    velocity_radps: np.ndarray
    effort_nm: np.ndarray


@dataclasses.dataclass
class ArmHandles:
    """What :func:`add_iiwa` put into a plant."""

    model: ModelInstanceIndex
    link7: Frame
    camera_frame: Frame
    X_L7C: RigidTransform


def add_iiwa(plant: MultibodyPlant, *, model_url: str = DEFAULT_IIWA_URL, X_L7C: RigidTransform | None = None,
             extra_packages: dict[str, str] | None = None) -> ArmHandles:
    """Load the arm into ``plant``, weld ``iiwa_link_0`` to the world and add the camera frame
    ``camera`` on ``iiwa_link_7`` at X_L7C (m). Call before ``plant.Finalize()``."""
    parser = Parser(plant)
    model_url = model_url_from(model_url)
    if model_url.startswith("file://"):  # its meshes' packages, found beside it when not given
        try:
            extra_packages = packages_for_model(Path(model_url[len("file://"):]), extra_packages or {}, {PACKAGE_NAME})
        except LookupError as err:
            raise RobotModelError(str(err)) from None
    register_models(parser.package_map(), extra_packages)
    forbid_downloads(parser.package_map(), extra_packages or {})
    if model_url.startswith("package://"):
        package = model_url[len("package://"):].split("/", 1)[0]
        if package == "drake_models" and "drake_models" not in (extra_packages or {}):
            # Drake would try to download it; say what to do instead (this runs offline).
            raise RobotModelError(
                f"robot model '{model_url}' is in Drake's remote package 'drake_models', which is not downloaded "
                "here: give its local folder (robot.packages: {drake_models: DIR} in the scenario, or "
                "--robot-package drake_models=DIR), e.g. a checkout of RobotLocomotion/models")
    try:
        models = parser.AddModels(url=model_url)
    except Exception as err:  # parse errors come as RuntimeError with Drake's message
        msg = str(err).splitlines()[0]
        raise RobotModelError(f"cannot load robot model '{model_url}': {msg} Use a package:// or file:// URL of an "
                              "iiwa14 SDF/URDF and give the folder of its package (robot.packages in the scenario, "
                              "--robot-package NAME=DIR on the command line); nothing is downloaded.") from None
    model = models[0]
    for name in JOINT_NAMES + ("iiwa_link_0", "iiwa_link_7"):
        has = plant.HasJointNamed(name, model) if name.startswith("iiwa_joint") else plant.HasBodyNamed(name, model)
        if not has:
            raise RobotModelError(f"robot model '{model_url}' has no '{name}'; nfvs-drake needs joints "
                                  f"{', '.join(JOINT_NAMES)} and bodies iiwa_link_0, iiwa_link_7")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0", model))
    X = X_L7C if X_L7C is not None else DEFAULT_X_L7C
    link7 = plant.GetFrameByName("iiwa_link_7", model)
    camera = plant.AddFrame(FixedOffsetFrame("camera", link7, X))
    return ArmHandles(model=model, link7=link7, camera_frame=camera, X_L7C=X)


def joint_limits(plant: MultibodyPlant, model: ModelInstanceIndex) -> JointLimits:
    """Limits of the seven arm joints, in joint order 1..7, read from the model."""
    joints = [plant.GetJointByName(n, model) for n in JOINT_NAMES]
    effort = []
    for j in joints:
        actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices(model)
                     if plant.get_joint_actuator(i).joint().index() == j.index()]
        effort.append(actuators[0].effort_limit() if actuators else np.inf)
    lim = JointLimits(
        lower_rad=np.array([j.position_lower_limits()[0] for j in joints]),
        upper_rad=np.array([j.position_upper_limits()[0] for j in joints]),
        velocity_radps=np.array([j.velocity_upper_limits()[0] for j in joints]),
        effort_nm=np.array(effort),
    )
    if not (np.all(np.isfinite(lim.velocity_radps)) and np.all(lim.velocity_radps > 0)):
        raise RobotModelError("the robot model must give a finite positive velocity limit for every arm joint")
    return lim


__all__ = ["CAMERA_MOUNT_RPY_DEG", "CAMERA_MOUNT_XYZ_M", "DEFAULT_IIWA_URL", "DEFAULT_X_L7C", "JOINT_NAMES",
           "ArmHandles", "JointLimits", "RobotModelError", "add_iiwa", "model_url_from", "joint_limits",
           "register_models"]
