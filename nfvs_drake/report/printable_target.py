"""The printable target of a scenario: a PDF page with the board at true scale (vector
graphics), a scale bar to check the print with a ruler, and the family, ids and sizes, so a
lab prints exactly what the scenario assumes (``nfvs-drake target SCENARIO --out board.pdf``).

For ``target.kind: apriltag_board`` the tags' black cells are drawn at the layout's positions
(:mod:`nfvs_drake.core.tag_board`, row 0 at the top, +y_T up); for ``points`` the four
coloured discs of radius ``target.marker_radius_m`` at ``target.points``.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402

from ..core.tag_board import TAG36H11_CELLS  # noqa: E402
from ..kinds import TargetKind  # noqa: E402
from ..scenarios import Scenario, validate  # noqa: E402
from ..vision.tag_images import tag_cells  # noqa: E402
from ..vision.target_board import BOARD_MARGIN_M, MARKER_COLORS  # noqa: E402

INCH_M = 0.0254
PAGE_MARGIN_M = 0.015  # white paper around the board
TEXT_BAND_M = 0.035  # below the board: the scale bar and the description


def _scale_bar_m(width_m: float) -> float:
    for bar in (0.2, 0.1, 0.05, 0.02, 0.01):
        if bar <= 0.8 * width_m:
            return bar
    return 0.005


def write_printable_target(scenario: Scenario, path) -> Path:
    """Write the scenario's target as a PDF page at 1:1 scale; returns the path."""
    s = validate(scenario)
    path = Path(path)
    t = s.target
    if t.kind == TargetKind.APRILTAG_BOARD:
        layout, margin = t.board.layout(), t.board.margin_m
        w, h = layout.width_m + 2 * margin, layout.height_m + 2 * margin
        what = (f"{t.board.family}, {layout.rows} x {layout.cols} tags, ids {', '.join(map(str, layout.ids))} "
                f"(row-major from the top left); tag size {1000 * layout.tag_size_m:.1f} mm (black square), "
                f"gap {1000 * layout.gap_m:.1f} mm")
    else:
        pts = np.asarray(t.points, dtype=float)[:, :2]
        lo, hi = pts.min(axis=0) - BOARD_MARGIN_M, pts.max(axis=0) + BOARD_MARGIN_M
        w, h = float(hi[0] - lo[0]), float(hi[1] - lo[1])
        what = f"4 discs of radius {1000 * t.marker_radius_m:.1f} mm (red, green, blue, yellow = points 1-4)"
    page_w, page_h = w + 2 * PAGE_MARGIN_M, h + 2 * PAGE_MARGIN_M + TEXT_BAND_M
    fig = plt.figure(figsize=(page_w / INCH_M, page_h / INCH_M))
    ax = fig.add_axes([PAGE_MARGIN_M / page_w, (PAGE_MARGIN_M + TEXT_BAND_M) / page_h, w / page_w, h / page_h])
    ax.set_xlim(-w / 2, w / 2)
    ax.set_ylim(-h / 2, h / 2)
    ax.set_axis_off()
    ax.add_patch(Rectangle((-w / 2, -h / 2), w, h, facecolor="white", edgecolor="0.8", lw=0.3))
    if t.kind == TargetKind.APRILTAG_BOARD:
        cell = layout.tag_size_m / TAG36H11_CELLS
        for k, tag_id in enumerate(layout.ids):
            x0, y_top = layout.tag_center(k) + np.array([-1.0, 1.0]) * layout.tag_size_m / 2
            cells = tag_cells(tag_id)
            for r in range(TAG36H11_CELLS):
                for q in range(TAG36H11_CELLS):
                    if cells[r, q] == 0:
                        ax.add_patch(Rectangle((x0 + q * cell, y_top - (r + 1) * cell), cell, cell, facecolor="black",
                                               edgecolor="none", antialiased=False))
    else:
        centre = (lo + hi) / 2
        for p, rgb in zip(pts, MARKER_COLORS):
            ax.add_patch(Circle(tuple(p - centre), t.marker_radius_m, facecolor=rgb, edgecolor="none"))
    bar = _scale_bar_m(w)
    band = fig.add_axes([PAGE_MARGIN_M / page_w, 0.0, (page_w - 2 * PAGE_MARGIN_M) / page_w, TEXT_BAND_M / page_h])
    band.set_xlim(0, page_w - 2 * PAGE_MARGIN_M)
    band.set_ylim(0, TEXT_BAND_M)
    band.set_axis_off()
    band.plot([0, bar], [0.027, 0.027], color="black", lw=1.5)
    for x in (0, bar):
        band.plot([x, x], [0.025, 0.029], color="black", lw=1)
    band.text(bar + 0.003, 0.027, f"{1000 * bar:g} mm: check with a ruler (print at 100 %, no 'fit to page')",
              va="center", fontsize=5)
    band.text(0, 0.017, f"nfvs-drake scenario '{s.name}': {what}", fontsize=5, va="center", wrap=True)
    band.text(0, 0.009, f"printed area {1000 * w:.1f} x {1000 * h:.1f} mm; the target frame's origin is its centre, "
                        "+x to the right, +y up", fontsize=5, va="center")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format=path.suffix.lstrip(".") or "pdf")
    plt.close(fig)
    return path


__all__ = ["write_printable_target"]
