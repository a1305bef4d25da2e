"""Export the block diagrams of the built loops as Graphviz (.dot, and .svg with `dot`).

Each loop is drawn two levels deep: the station and the servo controller as clusters with
their systems inside, so the port names that join them are visible."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

from ..builders import build_fused_loop, build_loop
from ..kinds import CameraKind, FilterKind
from ..scenarios import builtin_scenarios

MAX_WIDTH_IN = 14  # the SVG's width limit, inches (96 px each in a browser)
_ID_PATTERN = re.compile(r"(\bs|clusters|cluster|digraph _)(\d+)")


def normalized_graphviz(diagram, max_depth: int = 2) -> str:
    """``diagram.GetGraphvizString`` with its process-dependent system ids renumbered in
    order of appearance, so the export is reproducible (and can be checked for staleness)."""
    text = diagram.GetGraphvizString(max_depth=max_depth)
    ids: dict[str, str] = {}

    def renumber(match):
        ids.setdefault(match.group(2), str(len(ids)))
        return match.group(1) + ids[match.group(2)]

    # Top to bottom, at most 14 in (1344 px) wide: Drake's left-to-right layout of these
    # loops is 2–4× wider than a browser window.
    text = text.replace("rankdir=LR", f"rankdir=TB\nsize=\"{MAX_WIDTH_IN},100\"", 1)
    lines = _ID_PATTERN.sub(renumber, text).splitlines()
    # Drake orders edges by system address; sort each run of edge lines for a stable file.
    out, edges = [], []
    for line in lines + [""]:
        if " -> " in line:
            edges.append(line)
            continue
        out.extend(sorted(edges))
        edges = []
        out.append(line)
    return "\n".join(out[:-1]) + "\n"


def diagram_builders() -> dict:
    """name → function returning a freshly built Diagram (without loggers)."""
    scenarios = builtin_scenarios()
    return {"free_flying": lambda: build_loop(scenarios["task1"], log=False).diagram,
            "free_flying_fused": lambda: build_fused_loop(scenarios["task1"], log=False).diagram,
            "iiwa": lambda: build_loop(scenarios["iiwa_task1"], log=False).diagram,
            "iiwa_rendered": lambda: build_loop(_rendered(scenarios["iiwa_task1"]), log=False).diagram,
            "apriltag_free": lambda: build_loop(scenarios["apriltag_free"], log=False).diagram,
            "lab_board_filtered": lambda: build_loop(_filtered(scenarios["lab_board"]), log=False).diagram}


def _filtered(s):
    s.measurement_filter.kind = FilterKind.KALMAN.value
    return s


def _rendered(s):
    s.camera.kind = CameraKind.RENDERED.value
    return s


def export_diagrams(out_dir: str | Path = "diagrams") -> list[Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    dot_exe = shutil.which("dot")
    for name, build in diagram_builders().items():
        dot_path = out / f"{name}.dot"
        dot_path.write_text(normalized_graphviz(build()))
        written.append(dot_path)
        if dot_exe:
            svg_path = out / f"{name}.svg"
            subprocess.run([dot_exe, "-Tsvg", str(dot_path), "-o", str(svg_path)], check=True)
            written.append(svg_path)
    return written
