"""The campaign's CSV tables: rows appended as runs finish, read back on resume, sorted at the end.

``results.csv`` has one row per (sample, controller): the sample's parameters, then the
run's outcome. Wall-clock facts go to ``timings.csv``, so the same seed gives a
byte-identical ``results.csv`` (numbers are written as Python's shortest round-trip
``repr``). A row is one ``write`` of one line, flushed and synced: a campaign killed at
any moment leaves at most a partial last line, which :func:`read_rows` drops (the run is
then simply missing and is run again).
"""

from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path

from .sampling import REJECTION_REASONS, SampleParameters

PARAMETER_COLUMNS = ["sample", "controller", "variant", "rotation_deg", "axis_x", "axis_y", "axis_z", "translation_x_m",
                     "translation_y_m", "translation_z_m", "pixel_noise_px", "focal_error_u", "focal_error_v",
                     "principal_offset_u_px", "principal_offset_v_px", "z1_hat_error", "board_tilt_deg", "tag_dropout",
                     "frame_rate_hz", "target_scale", "attempts"]
OUTCOME_COLUMNS = ["status", "success", "t_conv_s", "final_error_px", "min_margin_px", "max_retreat_m",
                   "max_goal_distance_m", "peak_v_mps", "peak_omega_radps", "replans", "replans_after_t_conv",
                   "message"]
RESULT_COLUMNS = PARAMETER_COLUMNS + OUTCOME_COLUMNS
TIMING_COLUMNS = ["sample", "controller", "wall_s", "sim_time_s", "integrator_steps", "derivative_evaluations",
                  "worker"]
SAMPLE_COLUMNS = ["sample", "attempts"] + [f"rejected_{r}" for r in REJECTION_REASONS] + PARAMETER_COLUMNS[2:-1]
# Columns 0.4.0 added to results.csv (a folder written by 0.3 is refused, see read_rows).
ADDED_IN_0_4 = ("variant", "tag_dropout", "frame_rate_hz", "target_scale")
# Columns 0.6.0 added: the NF run's re-plans (branch switches) over the run and after t_conv.
ADDED_IN_0_6 = ("replans", "replans_after_t_conv")


def cell(value) -> str:
    """One CSV cell: numbers as their shortest round-trip repr, None / NaN as empty."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value).replace("\r", " ").replace("\n", " ")


def parameter_cells(p: SampleParameters, controller: str) -> dict:
    return {"sample": p.sample, "controller": controller, "variant": p.variant, "rotation_deg": p.rotation_deg,
            "axis_x": p.axis[0], "axis_y": p.axis[1], "axis_z": p.axis[2],
            "translation_x_m": p.translation_m[0], "translation_y_m": p.translation_m[1],
            "translation_z_m": p.translation_m[2], "pixel_noise_px": p.pixel_noise_px,
            "focal_error_u": p.focal_length_error[0], "focal_error_v": p.focal_length_error[1],
            "principal_offset_u_px": p.principal_point_offset_px[0],
            "principal_offset_v_px": p.principal_point_offset_px[1], "z1_hat_error": p.z1_hat_error,
            "board_tilt_deg": p.board_tilt_deg, "tag_dropout": p.tag_dropout, "frame_rate_hz": p.frame_rate_hz,
            "target_scale": p.target_scale, "attempts": p.attempts}


def sample_cells(p: SampleParameters) -> dict:
    row = {k: v for k, v in parameter_cells(p, "").items() if k in SAMPLE_COLUMNS}
    row.update({f"rejected_{r}": p.rejections.get(r, 0) for r in REJECTION_REASONS})
    return row


def format_row(row: dict, columns: list[str]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([cell(row.get(c)) for c in columns])
    return buf.getvalue()


class AppendOnlyTable:
    """A CSV file that rows are appended to one line at a time (created with its header)."""

    def __init__(self, path: Path, columns: list[str]):
        self.path, self.columns = Path(path), columns
        if not self.path.exists() or self.path.stat().st_size == 0:
            self.write_all([])

    def append(self, row: dict) -> None:
        with open(self.path, "a", encoding="utf-8", newline="") as f:
            f.write(format_row(row, self.columns))
            f.flush()
            os.fsync(f.fileno())

    def rows(self) -> list[dict]:
        return read_rows(self.path, self.columns)

    def write_all(self, rows: list[dict]) -> None:
        write_table(self.path, self.columns, rows)


def write_table(path: Path, columns: list[str], rows: list[dict]) -> None:
    """Write ``rows`` (header first) to ``path`` atomically (a ``.partial`` file, then renamed)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".partial")
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(format_row({c: c for c in columns}, columns))
        for row in rows:
            f.write(format_row(row, columns))
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def read_rows(path: Path, columns: list[str]) -> list[dict]:
    """The complete rows of a table written by :class:`AppendOnlyTable` (a partial last
    line — the process was killed while writing it — is cut off the file and ignored)."""
    path = Path(path)
    if not path.exists():
        return []
    text = path.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
        with open(path, "r+", encoding="utf-8") as f:
            f.truncate(len(text.encode("utf-8")))
    lines = list(csv.reader(io.StringIO(text)))
    if not lines:
        return []
    if lines[0] != columns:
        added = [c for c in columns if c not in lines[0]]
        hint = (f" (this version adds the columns {', '.join(added)})" if added else "")
        raise ValueError(f"{path} has the columns {lines[0][:4]}..., not those of this version{hint}; "
                         "move it away to start the campaign over")
    return [dict(zip(columns, line)) for line in lines[1:] if len(line) == len(columns)]


__all__ = ["ADDED_IN_0_4", "ADDED_IN_0_6", "AppendOnlyTable", "OUTCOME_COLUMNS", "PARAMETER_COLUMNS", "RESULT_COLUMNS", "SAMPLE_COLUMNS",
           "TIMING_COLUMNS", "cell", "format_row", "parameter_cells", "read_rows", "sample_cells", "write_table"]
