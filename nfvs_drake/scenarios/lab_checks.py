"""The scenario checks of the lab measurement chain: calibration files read into the camera
and mount fields, the AprilTag board (its outer corners become ``target.points``), the lens
distortion and the ideal camera's tag dropout. Called by :func:`~nfvs_drake.scenarios.validate`;
each returns a message naming the field, or None."""

from __future__ import annotations

import math

import numpy as np

from ..core.lens_distortion import full_coefficients
from ..core.tag_board import TAG36H11_CELLS
from ..kinds import DistortionModel, FilterKind, KindError, TargetKind, parse_kind
from .calibration_files import CalibrationFileError, apply_camera_calibration, read_camera_calibration, read_camera_mount
from .schema import Scenario
from .sections import TargetConfig

SUPPORTED_FAMILIES = ("tag36h11",)
_DEFAULT_POINTS = TargetConfig().points


def apply_files(s: Scenario) -> str | None:
    """Read ``camera.calibration_file`` and ``robot.camera_mount_file`` into their sections."""
    try:
        if s.camera.calibration_file:
            apply_camera_calibration(s.camera, read_camera_calibration(s.camera.calibration_file))
        if s.robot.camera_mount_file:
            s.robot.camera_mount = read_camera_mount(s.robot.camera_mount_file)
    except CalibrationFileError as err:
        return str(err)
    return None


def check_image_bounds(s: Scenario) -> str | None:
    """The visibility set D (image_bounds) inside the camera's image. Left at its default (the
    paper's 512 × 512 image) for a camera of another size — a calibration file's — it becomes
    that camera's whole image."""
    b, c = s.image_bounds, s.camera
    if (b.u_min, b.u_max, b.v_min, b.v_max) == (0.0, 512.0, 0.0, 512.0) and (c.width, c.height) != (512, 512):
        b.u_max, b.v_max = float(c.width), float(c.height)
    if b.u_min < 0 or b.v_min < 0 or b.u_max > c.width or b.v_max > c.height:
        return (f"image_bounds (u {b.u_min:g}..{b.u_max:g}, v {b.v_min:g}..{b.v_max:g} px) exceed the camera's "
                f"{c.width}×{c.height} image; set them inside it (e.g. u_max: {c.width}, v_max: {c.height})")
    return None


def check_target_kind(s: Scenario) -> str | None:
    """``target.kind`` and, for a board, its fields; sets ``target.points`` to its outer corners."""
    t = s.target
    try:
        t.kind = parse_kind(TargetKind, t.kind, "target.kind").value
    except KindError as err:
        return str(err)
    if t.kind != TargetKind.APRILTAG_BOARD:
        return None
    b = t.board
    if not (isinstance(b.rows, int) and isinstance(b.cols, int) and b.rows >= 1 and b.cols >= 1):
        return f"target.board.rows and target.board.cols must be whole numbers >= 1, got {b.rows!r}, {b.cols!r}"
    for name in ("tag_size_m", "gap_m", "margin_m"):
        value = getattr(b, name)
        if not (math.isfinite(value) and value > 0):
            return f"target.board.{name} must be a positive length in m, got {value!r}"
    cell = b.tag_size_m / TAG36H11_CELLS
    if b.gap_m < 2 * cell - 1e-12 and b.rows * b.cols > 1:
        return (f"target.board.gap_m ({b.gap_m} m) must be at least 2 tag cells (tag_size_m / 4 = {2 * cell:.4g} m) "
                "so that each tag keeps its white border")
    if b.margin_m < cell - 1e-12:
        return f"target.board.margin_m ({b.margin_m} m) must be at least one tag cell (tag_size_m / 8 = {cell:.4g} m)"
    if b.family not in SUPPORTED_FAMILIES:
        return f"target.board.family must be one of {', '.join(SUPPORTED_FAMILIES)}; got {b.family!r}"
    if b.ids and (len(b.ids) != b.rows * b.cols or len(set(b.ids)) != len(b.ids)):
        return f"target.board.ids must list rows × cols = {b.rows * b.cols} different ids (or be empty)"
    ids = b.layout().ids
    if min(ids) < 0 or max(ids) >= 587:
        return f"target.board ids must be in 0..586 (the tag36h11 family), got {min(ids)}..{max(ids)}"
    t.points = b.layout().outer_corners().tolist()  # derived (a scenario file may not contradict it: io.py)
    return None


def board_points_conflict(s: Scenario) -> str | None:
    """For a scenario as read from a file: a board whose file also lists ``target.points``
    that are not its outer corners (a file written by ``dump_scenario`` lists exactly those)."""
    t = s.target
    if str(t.kind) != TargetKind.APRILTAG_BOARD.value or t.points == _DEFAULT_POINTS:
        return None
    try:
        corners = t.board.layout().outer_corners()
        if np.allclose(np.asarray(t.points, dtype=float), corners, atol=1e-9):
            return None
    except (TypeError, ValueError):
        return None  # validate() words a malformed board
    return ("target.points is derived from target.board for kind apriltag_board (its outer corners); "
            "remove target.points from the scenario")


def check_lens(s: Scenario) -> str | None:
    """Distortion model and coefficients, and the ideal camera's tag dropout."""
    c = s.camera
    try:
        c.distortion_model = parse_kind(DistortionModel, c.distortion_model, "camera.distortion_model").value
        full_coefficients(c.distortion_model, c.distortion_coefficients)
    except (KindError, ValueError) as err:
        return f"camera.distortion_coefficients: {err}" if not isinstance(err, KindError) else str(err)
    if not (0.0 <= c.tag_dropout < 1.0):
        return f"camera.tag_dropout must be a probability in [0, 1), got {c.tag_dropout!r}"
    if c.tag_dropout > 0 and s.target.kind != TargetKind.APRILTAG_BOARD:
        return "camera.tag_dropout applies to target.kind apriltag_board (a tag missed); set it to 0"
    f = s.measurement_filter
    try:
        f.kind = parse_kind(FilterKind, f.kind, "measurement_filter.kind").value
    except KindError as err:
        return str(err)
    if f.kind != FilterKind.NONE:
        if not (math.isfinite(f.process_noise_px2_per_s) and f.process_noise_px2_per_s > 0
                and math.isfinite(f.measurement_noise_px) and f.measurement_noise_px > 0):
            return ("measurement_filter.process_noise_px2_per_s and measurement_filter.measurement_noise_px must be "
                    "positive")
        if not s.measures_at_frame_rate():
            return ("measurement_filter needs a camera measuring frame by frame (rendered, camera.sampled, pixel "
                    "noise, a lens or an AprilTag board); set camera.sampled: true")
    return None


__all__ = ["apply_files", "board_points_conflict", "check_image_bounds", "check_lens", "check_target_kind"]
