"""The manual's results tables as Markdown, from real runs: the built-in free-flying tasks
(method page), the iiwa tasks (iiwa page), the rendered iiwa tasks (rendered page), and
campaign tables from a campaign's ``summary.csv`` (campaigns page). One formatting per
table, used by ``examples/reproduce_section5.py``, ``examples/reproduce_iiwa.py`` and by
:mod:`nfvs_drake.cli.manual_tables`, which writes them into the pages.

No timing appears here (wall time, real-time factor, ms per frame): timings live on the
benchmarks page only, dated with their commit and machine.
"""

from __future__ import annotations

import math

from ..runs.metrics import image_path_deviation_px, same_time_deviation_px

CONTROLLER_NAMES = {"nf": "NF", "ibvs": "IBVS", "pbvs": "PBVS", "2.5d": "2.5D"}


def _table(header: list[str], rows: list[str]) -> str:
    return "\n".join(["| " + " | ".join(header) + " |", "|" + "---|" * len(header), *rows]) + "\n"


def method_table(metrics: dict[str, dict]) -> str:
    """Free-flying tasks (eqs. 36–42 closed on the ideal camera): ``{task: metrics.json}``.
    Units: s, px, rad, m, m/s, rad/s."""
    rows = [f"| {name} | {m['status']} | {m['time_to_converge_s']:.2f} | {m['final_feature_error_px']:.1e} | "
            f"{m['final_rotation_error_rad']:.1e} | {m['final_translation_error_m']:.1e} | "
            f"{m['min_border_margin_px']:.0f} | {m['peak_camera_linear_speed_mps']:.2f} | "
            f"{m['peak_camera_angular_speed_radps']:.2f} | {m['z1_hat_final_m']:.3f} |" for name, m in metrics.items()]
    return _table(["task", "status", "t_conv [s]", "final err [px]", "rot err [rad]", "trans err [m]",
                   "min margin [px]", "peak v [m/s]", "peak ω [rad/s]", "ẑ1* final [m]"], rows)


def iiwa_table(metrics: dict[str, dict]) -> str:
    """The iiwa tasks on the ideal camera: ``{task: metrics.json}``; joint speeds and torques
    as fractions of the limits, twist tracking RMS in m/s and rad/s."""
    rows = [f"| {name} | {m['status']} | {m['time_to_converge_s']:.2f} | {m['final_feature_error_px']:.3g} | "
            f"{m['final_translation_error_m']:.1e} | {m['final_rotation_error_rad']:.1e} | "
            f"{m['peak_joint_speed_fraction']:.2f} | {m['peak_requested_joint_speed_fraction']:.2f} | "
            f"{m['min_joint_limit_margin_rad']:.3f} | {m['max_joint_torque_fraction']:.2f} | "
            f"{m['twist_tracking_error_rms_mps']:.4f} / {m['twist_tracking_error_rms_radps']:.4f} |"
            for name, m in metrics.items()]
    return _table(["task", "status", "t_conv [s]", "final err [px]", "trans err [m]", "rot err [rad]",
                   "peak joint speed", "requested (unlimited)", "min joint-limit margin [rad]", "peak torque",
                   "twist tracking RMS [m/s / rad/s]"], rows)


def rendered_table(pairs: dict[str, tuple]) -> str:
    """The iiwa tasks closed on rendered images: ``{task: (rendered RunResult, ideal RunResult)}``;
    the deviations (px) of the rendered run's image path from the ideal run's."""
    rows = []
    for name, (rendered, ideal) in pairs.items():
        r = rendered.metrics
        rows.append(f"| {name} | {r['status']} | {r['all_markers_valid_every_sample']} | {r['time_to_converge_s']:.2f} | "
                    f"{r['final_feature_error_px']:.3g} | {r['max_measured_vs_analytic_px']:.2f} | "
                    f"{image_path_deviation_px(rendered.logs, ideal.logs):.2f} | "
                    f"{same_time_deviation_px(rendered.logs, ideal.logs):.2f} | {rendered.detector_log.frames_timed} |")
    return _table(["task", "status", "all markers every frame", "t_conv [s]", "final err [px]",
                   "max measured − analytic [px]", "path dev. vs ideal [px]", "same-time dev. [px]", "frames"], rows)


# ---- campaign tables, from a campaign's summary.csv rows (dicts of strings) ----

def _f(row: dict, key: str) -> float | None:
    value = row.get(key, "")
    return None if value in ("", None) else float(value)


def _g(value: float | None, digits: int = 3) -> str:
    return "–" if value is None or not math.isfinite(value) else f"{value:.{digits}g}"


def _success(row: dict) -> str:
    return f"{100 * _f(row, 'success_rate'):.1f} % ({int(row['successes'])}/{int(row['runs'])})"


def _wilson(row: dict) -> str:
    return f"[{100 * _f(row, 'wilson_low'):.1f}, {100 * _f(row, 'wilson_high'):.1f}] %"


def controller_campaign_table(summary: list[dict]) -> str:
    """One row per controller (a campaign without variants): success with its 95 % Wilson
    interval, the statuses, t_conv and the minimum border margin's quantiles."""
    rows = [f"| {CONTROLLER_NAMES.get(r['controller'], r['controller'])} | {_success(r)} | {_wilson(r)} | "
            f"{r['status_converged']} / {r['status_features_left_fov']} / {r['status_self_occlusion']} / "
            f"{r['status_timeout']} | {_g(_f(r, 't_conv_median_s'))} / {_g(_f(r, 't_conv_p95_s'))} | "
            f"{_g(_f(r, 'min_margin_median_px'))} / {_g(_f(r, 'min_margin_p05_px'))} |" for r in summary]
    return _table(["controller", "success", "95 % Wilson", "converged / features_left_fov / self_occlusion / timeout",
                   "t_conv median / p95 [s]", "min margin median / p5 [px]"], rows)


def variant_campaign_table(summary: list[dict], controller: str = "nf") -> str:
    """One row per variant (measurement chain) for one controller: success, interval, the
    failures by status, t_conv, the true final error over all runs, re-plans."""
    rows = [f"| `{r['variant']}` | {_success(r)} | {_wilson(r)} | {r['status_timeout']} | "
            f"{r['status_self_occlusion']} | {_g(_f(r, 't_conv_median_s'))} | "
            f"{_g(_f(r, 'final_error_median_px'))} / {_g(_f(r, 'final_error_p95_px'))} | "
            f"{_g(_f(r, 'replans_median'))} / {_g(_f(r, 'replans_max'))} |"
            for r in summary if r["controller"] == controller]
    name = CONTROLLER_NAMES.get(controller, controller)
    return _table(["variant", f"{name} success", "95 % Wilson", "timeouts", "self_occlusion", "t_conv median [s]",
                   "final error median / p95 [px]", "re-plans median / max"], rows)


def noise_grid_table(summary: list[dict], value: str, controllers=("nf", "ibvs")) -> str:
    """Variants × noise levels, each cell 'NF / IBVS': ``value`` = ``success`` (the success
    rate, %) or ``final_error`` (the median true final error over all runs, px)."""
    levels = sorted({_f(r, "pixel_noise_px") for r in summary})
    variants = list(dict.fromkeys(r["variant"] for r in summary))
    cell = {(r["variant"], _f(r, "pixel_noise_px"), r["controller"]): r for r in summary}
    rows = []
    for v in variants:
        cells = []
        for s in levels:
            parts = []
            for c in controllers:
                r = cell.get((v, s, c))
                if r is None:
                    parts.append("–")
                elif value == "success":
                    parts.append(f"{100 * _f(r, 'success_rate'):.1f}")
                else:
                    parts.append(_g(_f(r, "final_error_median_px")))
            cells.append(" / ".join(parts) + (" %" if value == "success" else ""))
        rows.append(f"| `{v}` | " + " | ".join(cells) + " |")
    names = " / ".join(CONTROLLER_NAMES.get(c, c) for c in controllers)
    return _table([f"variant ({names})", *[f"σ = {s:g} px" for s in levels]], rows)


__all__ = ["controller_campaign_table", "iiwa_table", "method_table", "noise_grid_table", "rendered_table",
           "variant_campaign_table"]
