"""The scenario checks of the lab measurement chain: calibration files read into the camera
and mount fields, the AprilTag board (its outer corners become ``target.points``), the lens
distortion and the ideal camera's tag dropout. Called by :func:`~nfvs_drake.scenarios.validate`;
each returns a message naming the field, or None."""

from __future__ import annotations

import copy
import functools
import math
from pathlib import Path

import numpy as np

from ..core.tag_board import TAG36H11_CELLS
from ..kinds import FilterKind, TargetKind
from ..vision.tag_images import TAG_FAMILY_SIZE
from .calibration_files import CalibrationFileError, apply_camera_calibration, read_camera_calibration, read_camera_mount
from .schema import Scenario
from .sections import TargetConfig

SUPPORTED_FAMILIES = ("tag36h11",)
_DEFAULT_POINTS = TargetConfig().points


@functools.lru_cache(maxsize=32)
def _read_cached(reader, path: str, mtime_ns: int, size: int):
    return reader(path)


def _read_once(reader, path: str):
    """``reader(path)``, read once per version of the file: validate() runs at every build
    step, and a campaign validates every sample with the same file."""
    try:
        st = Path(path).stat()
    except OSError:
        return reader(path)  # the reader words the missing or unreadable file
    return _read_cached(reader, str(Path(path).resolve()), st.st_mtime_ns, st.st_size)


def apply_files(s: Scenario) -> str | None:
    """Read ``camera.calibration_file`` and ``robot.camera_mount_file`` into their sections."""
    try:
        if s.camera.calibration_file:
            apply_camera_calibration(s.camera, _read_once(read_camera_calibration, s.camera.calibration_file))
        if s.robot.camera_mount_file:
            s.robot.camera_mount = copy.deepcopy(_read_once(read_camera_mount, s.robot.camera_mount_file))
    except CalibrationFileError as err:
        return str(err)
    return None


def check_board(s: Scenario) -> str | None:
    """For ``target.kind: apriltag_board`` (normalised by ``_check_kinds``), the board's fields;
    sets ``target.points`` to its outer corners."""
    t = s.target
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
    if not (isinstance(b.quad_decimate, (int, float)) and math.isfinite(b.quad_decimate) and b.quad_decimate >= 1):
        return (f"target.board.quad_decimate must be a number >= 1 (1 = no decimation; 3 is the default), got "
                f"{b.quad_decimate!r}")
    if b.family not in SUPPORTED_FAMILIES:
        return f"target.board.family must be one of {', '.join(SUPPORTED_FAMILIES)}; got {b.family!r}"
    if b.ids and (len(b.ids) != b.rows * b.cols or len(set(b.ids)) != len(b.ids)):
        return f"target.board.ids must list rows × cols = {b.rows * b.cols} different ids (or be empty)"
    layout = b.layout()
    if min(layout.ids) < 0 or max(layout.ids) >= TAG_FAMILY_SIZE:
        return (f"target.board ids must be in 0..{TAG_FAMILY_SIZE - 1} (the tag36h11 family), got "
                f"{min(layout.ids)}..{max(layout.ids)}")
    t.points = layout.outer_corners().tolist()  # derived (a scenario file may not contradict it: io.py)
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
        c.distortion()
    except ValueError as err:
        return f"camera.distortion_coefficients: {err}"
    if not (0.0 <= c.tag_dropout < 1.0):
        return f"camera.tag_dropout must be a probability in [0, 1), got {c.tag_dropout!r}"
    if c.tag_dropout > 0 and s.target.kind != TargetKind.APRILTAG_BOARD:
        return "camera.tag_dropout applies to target.kind apriltag_board (a tag missed); set it to 0"
    f = s.measurement_filter
    if f.kind != FilterKind.NONE:
        if not (math.isfinite(f.process_noise_px2_per_s) and f.process_noise_px2_per_s > 0
                and math.isfinite(f.measurement_noise_px) and f.measurement_noise_px > 0):
            return ("measurement_filter.process_noise_px2_per_s and measurement_filter.measurement_noise_px must be "
                    "positive")
        if not s.measures_at_frame_rate():
            return ("measurement_filter needs a camera measuring frame by frame (rendered, camera.sampled, pixel "
                    "noise, a lens or an AprilTag board); set camera.sampled: true")
    return None


__all__ = ["apply_files", "board_points_conflict", "check_board", "check_lens"]
