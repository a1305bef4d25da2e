"""Run several controllers on several scenarios and tabulate Gans–Hutchinson–Corke style
metrics (Markdown + CSV), with one image-trajectory figure per scenario.

The runs keep going after a feature leaves the image (``stop_at_fov_exit=False``), so the
table can say how far it went; the status still reports ``features_left_fov``. A point
behind the camera, a divergence (a target point farther than
``divergence_depth_factor`` × z1*) or a numerical failure end a run early.
"""

from __future__ import annotations

import copy
import csv
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..kinds import ControllerKind, parse_kind  # noqa: E402
from ..runs import RunStatus, run  # noqa: E402
from ..scenarios import get_scenario  # noqa: E402
from .figures import plot_image_trajectory  # noqa: E402

CONTROLLERS = tuple(ControllerKind)
DEFAULT_SCENARIOS = ("task1", "task2", "task3", "task4", "rot160", "rot180", "general_large",
                     "iiwa_task1", "iiwa_task2", "iiwa_task3", "iiwa_task4")
COLUMNS = [
    ("scenario", "scenario", "{}"), ("controller", "controller", "{}"), ("status", "status", "{}"),
    ("t_conv [s]", "time_to_converge_s", "{:.2f}"), ("final err [px]", "final_feature_error_px", "{:.3g}"),
    ("max outside [px]", "max_feature_excursion_px", "{:.1f}"), ("min margin [px]", "min_border_margin_px", "{:.1f}"),
    ("image path / straight", "image_path_straightness", "{:.2f}"), ("camera path [m]", "camera_path_length_m", "{:.3f}"),
    ("max retreat [m]", "max_camera_retreat_m", "{:.3f}"), ("peak v [m/s]", "peak_camera_linear_speed_mps", "{:.3g}"),
    ("peak ω [rad/s]", "peak_camera_angular_speed_radps", "{:.3g}"),
    ("peak joint speed", "peak_joint_speed_fraction", "{:.2f}"),
]


def _fmt(value, fmt):
    if value is None:
        return "–"
    if isinstance(value, float) and not np.isfinite(value):
        return "–"
    return fmt.format(value)


def compare(scenarios=DEFAULT_SCENARIOS, controllers=CONTROLLERS, out_dir="out/compare", progress=True):
    """Run every controller on every scenario; write ``compare.md``, ``compare.csv`` and
    ``traj_<scenario>.png`` to ``out_dir``. Returns the list of metric rows.

    The tables are rewritten after every scenario, so an interrupted comparison (Ctrl-C,
    SIGTERM: that run ends as ``interrupted``) keeps every finished run; it then stops."""
    controllers = [parse_kind(ControllerKind, c, "controller") for c in controllers]
    bases = {name: get_scenario(name) for name in scenarios}  # all valid before the first run
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name, base in bases.items():
        runs = {}
        for ctrl in controllers:
            s = copy.deepcopy(base)
            s.controller = ctrl.value
            t0 = time.perf_counter()
            r = run(s, progress=False, stop_at_fov_exit=False)
            m = dict(r.metrics)
            m["scenario"], m["controller"] = name, ctrl.value
            rows.append(m)
            runs[ctrl] = r
            if progress:
                print(f"[compare] {name:14s} {ctrl:5s} {r.status:18s} ({time.perf_counter() - t0:5.1f} s) {r.message}",
                      file=sys.stderr, flush=True)
            if r.status == RunStatus.INTERRUPTED:
                break
        _trajectory_figure(base, runs, out / f"traj_{name}.png")
        _write_tables(rows, out)
        if rows[-1]["status"] == RunStatus.INTERRUPTED:
            break
    return rows


def _trajectory_figure(s, runs: dict, path: Path):
    bounds = s.image_bounds
    fig, axes = plt.subplots(1, len(runs), figsize=(4.2 * len(runs), 4.6))
    for ax, (ctrl, r) in zip(np.atleast_1d(axes), runs.items()):
        f = r.logs["features"]
        f = f[np.all(np.isfinite(f), axis=1)]
        plot_image_trajectory(ax, f, s.goal_features(), bounds, f"{ctrl}: {r.status}")
        span = np.r_[f.reshape(-1, 2).min(axis=0) - 20, f.reshape(-1, 2).max(axis=0) + 20] if len(f) else None
        if span is not None:
            ax.set_xlim(min(span[0], bounds.u_min - 10), max(span[2], bounds.u_max + 10))
            ax.set_ylim(max(span[3], bounds.v_max + 10), min(span[1], bounds.v_min - 10))
    fig.suptitle(f"Image trajectories — {s.name} (dashed: image border, o start, * goal)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def markdown_table(rows) -> str:
    lines = ["| " + " | ".join(c[0] for c in COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for m in rows:
        lines.append("| " + " | ".join(_fmt(m.get(key), fmt) for _, key, fmt in COLUMNS) + " |")
    return "\n".join(lines) + "\n"


def notes(rows) -> str:
    """One line per run that did not converge: what happened."""
    lines = [f"- {m['scenario']} / {m['controller']}: **{m['status']}** — {m.get('message', '')}"
             for m in rows if m["status"] != RunStatus.CONVERGED]
    return ("\nRuns that did not converge:\n\n" + "\n".join(lines) + "\n") if lines else ""


def _write_tables(rows, out: Path):
    (out / "compare.md").write_text(markdown_table(rows) + notes(rows))
    with open(out / "compare.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([key for _, key, _ in COLUMNS] + ["message"])
        for m in rows:
            w.writerow([m.get(key) for _, key, _ in COLUMNS] + [m.get("message", "")])


__all__ = ["CONTROLLERS", "DEFAULT_SCENARIOS", "compare", "markdown_table", "notes"]
