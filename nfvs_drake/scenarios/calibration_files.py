"""Calibration files a lab already has: camera intrinsics + distortion (ROS camera_info YAML,
as written by camera_calibration_parsers, or OpenCV FileStorage YAML), and the camera's mount
on the flange (hand-eye: X_FC).

Every problem is a :class:`CalibrationFileError` with one line naming the file and the field
(``camera_matrix.data: expected 9 numbers, got 6``); the CLI turns it into exit code 2.

Pixel convention: OpenCV and ROS put pixel centres at integers; the paper's coordinates here
have u = column + 0.5 (:mod:`nfvs_drake.vision.rendering`), so u0 = cx + 0.5, v0 = cy + 0.5.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
from pydrake.common.schema import Rotation, Transform
from pydrake.common.yaml import yaml_load
from pydrake.math import RigidTransform, RotationMatrix

from ..core.lens_distortion import COEFFICIENT_COUNTS
from ..kinds import DistortionModel, KindError, parse_kind
from .builtins import transform_from_rigid

OPENCV_PIXEL_CENTER_PX = 0.5  # the project's u minus OpenCV's u for the same point


class CalibrationFileError(ValueError):
    """A calibration file that cannot be used; the message names the file and the field."""


@dataclasses.dataclass(frozen=True)
class CameraCalibration:
    """Intrinsics in the project's pixel convention (px), image size (px) and distortion."""

    width: int
    height: int
    fx: float
    fy: float
    skew: float
    u0: float
    v0: float
    distortion_model: str
    distortion_coefficients: tuple[float, ...]


def _fail(path, message):
    raise CalibrationFileError(f"calibration file {path}: {message}")


def _read_text(path: Path) -> str:
    if not path.is_file():
        raise CalibrationFileError(f"calibration file {path} does not exist")
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise CalibrationFileError(f"calibration file {path} cannot be read ({err})") from None


def _opencv_to_yaml(text: str) -> str:
    """OpenCV FileStorage YAML as plain YAML: drop the ``%YAML:1.0`` directive (PyYAML wants
    ``%YAML 1.0``) and the ``!!opencv-matrix`` tags (the mapping under them stays)."""
    lines = [ln for ln in text.splitlines() if not ln.strip().startswith("%YAML")]
    return "\n".join(lines).replace("!!opencv-matrix", "")


def _mapping(path: Path) -> dict:
    text = _read_text(path)
    try:
        data = yaml_load(data=_opencv_to_yaml(text))
    except Exception as err:
        first = (str(err).strip().splitlines() or [type(err).__name__])[0]
        _fail(path, f"not YAML ({first})")
    if not isinstance(data, dict):
        _fail(path, "expected a YAML mapping of fields")
    return data


def _matrix(path, data: dict, key: str, rows: int | None, cols: int | None, *, required: bool = True):
    """A matrix field: ROS/OpenCV ``{rows, cols, data}`` or a plain list (of rows)."""
    if key not in data:
        if required:
            _fail(path, f"missing field '{key}'")
        return None
    node = data[key]
    if isinstance(node, dict):
        if "data" not in node:
            _fail(path, f"'{key}' has no 'data'")
        values, r, c = node["data"], node.get("rows"), node.get("cols")
    else:
        values, r, c = node, None, None
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        _fail(path, f"'{key}' must hold numbers")
    if r is not None and c is not None:
        if not (isinstance(r, int) and isinstance(c, int)) or arr.size != r * c:
            _fail(path, f"{key}.data: expected rows × cols = {r} × {c} numbers, got {arr.size}")
        arr = arr.reshape(r, c)
    if rows is not None and arr.size != rows * (cols or 1):
        _fail(path, f"{key}: expected {rows}×{cols} = {rows * (cols or 1)} numbers, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        _fail(path, f"{key} contains NaN or inf")
    return arr.reshape(rows, cols) if rows is not None and cols is not None else arr.reshape(-1)


def _size(path, data: dict) -> tuple[int, int]:
    for wk, hk in (("image_width", "image_height"), ("width", "height")):
        if wk in data or hk in data:
            w, h = data.get(wk), data.get(hk)
            if not (isinstance(w, int) and isinstance(h, int) and w > 0 and h > 0):
                _fail(path, f"{wk} and {hk} must be positive whole numbers of px, got {w!r}, {h!r}")
            return w, h
    _fail(path, "missing field 'image_width' / 'image_height' (the image size the calibration is for)")


def read_camera_calibration(path) -> CameraCalibration:
    """The calibration in ``path`` (ROS camera_info or OpenCV FileStorage YAML)."""
    path = Path(path)
    data = _mapping(path)
    width, height = _size(path, data)
    K = _matrix(path, data, "camera_matrix", 3, 3)
    if not (K[2, 0] == 0 and K[2, 1] == 0 and K[2, 2] == 1 and K[1, 0] == 0):
        _fail(path, "camera_matrix must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]]")
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        _fail(path, f"camera_matrix: fx and fy must be positive, got {K[0, 0]}, {K[1, 1]}")
    u0, v0 = K[0, 2] + OPENCV_PIXEL_CENTER_PX, K[1, 2] + OPENCV_PIXEL_CENTER_PX
    if not (0 < u0 < width and 0 < v0 < height):
        _fail(path, f"camera_matrix: the principal point ({K[0, 2]}, {K[1, 2]}) is outside the {width}×{height} "
                    "image (image_width / image_height do not match the matrix?)")
    d = _matrix(path, data, "distortion_coefficients", None, None, required=False)
    d = np.zeros(0) if d is None else d
    model_text = data.get("distortion_model")
    if model_text is None:  # OpenCV files do not name it: by the number of coefficients
        model_text = {0: "none", 4: "plumb_bob", 5: "plumb_bob", 8: "rational_polynomial"}.get(
            len(d), "rational_polynomial")
    try:
        model = parse_kind(DistortionModel, model_text, "distortion_model").value
    except KindError as err:
        _fail(path, str(err))
    if model == DistortionModel.NONE.value and np.any(d != 0):
        _fail(path, "distortion_model is none but distortion_coefficients are not zero")
    if model != DistortionModel.NONE.value and not np.any(d != 0):
        model, d = DistortionModel.NONE.value, np.zeros(0)
    if model == DistortionModel.RATIONAL_POLYNOMIAL.value and len(d) > 8 and not np.any(d[8:] != 0):
        d = d[:8]  # OpenCV may write 12 or 14 with the thin-prism / tilt terms zero
    if model == DistortionModel.PLUMB_BOB.value and len(d) == 8 and not np.any(d[5:] != 0):
        d = d[:5]
    if len(d) not in COEFFICIENT_COUNTS[model]:
        counts = " or ".join(map(str, COEFFICIENT_COUNTS[model]))
        _fail(path, f"distortion_coefficients: model {model} takes {counts} numbers, got {len(d)}")
    return CameraCalibration(width, height, float(K[0, 0]), float(K[1, 1]), float(K[0, 1]), float(u0), float(v0),
                             model, tuple(float(x) for x in d))


def apply_camera_calibration(camera, calibration: CameraCalibration) -> None:
    """Write ``calibration`` into a scenario's ``camera`` section (CameraConfig): image size,
    k_u, k_v (focal length kept), φ from the skew, u0, v0 and the distortion."""
    c = calibration
    camera.width, camera.height = c.width, c.height
    camera.ku_px_per_mm = c.fx / camera.focal_length_mm
    # A = [[f k_u, −f k_u cot φ, u0], [0, f k_v / sin φ, v0], ...] (eq. 56)
    phi = math.atan2(1.0, -c.skew / c.fx) if c.skew else math.pi / 2
    camera.phi_deg = math.degrees(phi)
    camera.kv_px_per_mm = c.fy * math.sin(phi) / camera.focal_length_mm
    camera.u0_px, camera.v0_px = c.u0, c.v0
    camera.distortion_model = c.distortion_model
    camera.distortion_coefficients = list(c.distortion_coefficients)


def read_camera_mount(path) -> Transform:
    """X_FC (camera in the flange frame) from a hand-eye file (see RobotConfig.camera_mount_file)."""
    path = Path(path)
    data = _mapping(path)
    for key in ("X_FC", "T_flange_camera"):
        if key in data:
            X = _matrix(path, data, key, 4, 4)
            if np.abs(X[3] - [0, 0, 0, 1]).max() > 1e-9:
                _fail(path, f"{key}: the last row of a 4×4 pose must be [0, 0, 0, 1]")
            R = X[:3, :3]
            if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
                _fail(path, f"{key}: the upper-left 3×3 block is not a rotation matrix (orthonormality error "
                            f"{np.abs(R.T @ R - np.eye(3)).max():.1e})")
            return transform_from_rigid(RigidTransform(RotationMatrix(_orthonormal(R)), X[:3, 3]))
    if "translation" not in data:
        _fail(path, "missing field 'translation' (m), or a 4×4 'X_FC' / 'T_flange_camera' matrix")
    p = _matrix(path, data, "translation", 3, None)
    rot = data.get("rotation")
    if rot is None:
        return transform_from_rigid(RigidTransform(p))
    if isinstance(rot, dict) and "matrix" in rot:
        R = _matrix(path, rot, "matrix", 3, 3)
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
            _fail(path, "rotation.matrix is not a rotation matrix")
        return transform_from_rigid(RigidTransform(RotationMatrix(_orthonormal(R)), p))
    if isinstance(rot, dict) and ("deg" in rot or "rpy_deg" in rot):
        rpy = _matrix(path, rot, "deg" if "deg" in rot else "rpy_deg", 3, None)
        return Transform(translation=p.tolist(), rotation=Rotation(value=Rotation.Rpy(deg=rpy.tolist())))
    _fail(path, "rotation must be {deg: [roll, pitch, yaw]} (deg) or {matrix: 3×3}")


def _orthonormal(R):
    U, _, Vt = np.linalg.svd(R)
    return U @ Vt


__all__ = ["CalibrationFileError", "CameraCalibration", "apply_camera_calibration", "read_camera_calibration",
           "read_camera_mount"]
