"""Campaign statistics: success rates with Wilson score intervals, status counts, quantiles,
and the summary tables (``summary.csv``, ``summary.md``)."""

from __future__ import annotations

import math

import numpy as np

from ..runs.status import RunStatus
from .results_table import format_row
from .sampling import REJECTION_REASONS

Z_95 = 1.959963984540054  # two-sided 95 % normal quantile


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (Wilson 1927): the set of p for
    which |p̂ − p| ≤ z √(p(1−p)/n). Unlike p̂ ± z√(p̂(1−p̂)/n) it stays inside [0, 1] and is
    not empty at p̂ = 0 or 1. (0, 1) when n = 0."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo, hi = max(0.0, centre - half), min(1.0, centre + half)
    return (0.0 if successes == 0 else lo), (1.0 if successes == n else hi)  # exact ends (no round-off)


def _floats(rows, key) -> np.ndarray:
    return np.array([float(r[key]) for r in rows if r.get(key) not in ("", None)], dtype=float)


def _quantile(values: np.ndarray, q: float):
    return float(np.quantile(values, q)) if values.size else None


def controller_summary(rows: list[dict], controller: str, variant: str | None = None,
                       noise_px: float | None = None) -> dict:
    """Success rate, interval, status counts and quantiles of one controller's rows (of one
    variant and noise level, when given)."""
    mine = [r for r in rows if r["controller"] == controller and (variant is None or r.get("variant") == variant)
            and (noise_px is None or float(r["pixel_noise_px"]) == noise_px)]
    n = len(mine)
    k = sum(r["success"] in ("1", True) for r in mine)
    lo, hi = wilson_interval(k, n)
    t_conv = _floats([r for r in mine if r["success"] in ("1", True)], "t_conv_s")
    margins = _floats(mine, "min_margin_px")
    errors = _floats(mine, "final_error_px")  # every run's true final error, converged or not
    out = {"variant": variant or "", "pixel_noise_px": noise_px, "controller": controller, "runs": n,
           "successes": k, "success_rate": k / n if n else None,
           "wilson_low": lo, "wilson_high": hi,
           "t_conv_median_s": _quantile(t_conv, 0.5), "t_conv_p95_s": _quantile(t_conv, 0.95),
           "min_margin_median_px": _quantile(margins, 0.5), "min_margin_p05_px": _quantile(margins, 0.05),
           "min_margin_p95_px": _quantile(margins, 0.95),
           "final_error_median_px": _quantile(errors, 0.5), "final_error_p95_px": _quantile(errors, 0.95)}
    for key in ("replans", "replans_after_t_conv"):  # per cell: median and maximum over its runs
        values = _floats(mine, key)
        out[f"{key}_median"] = _quantile(values, 0.5)
        out[f"{key}_max"] = float(values.max()) if values.size else None
    for status in RunStatus:
        out[f"status_{status.value}"] = sum(r["status"] == status.value for r in mine)
    return out


def summary_groups(spec) -> list[tuple[str | None, float | None, str]]:
    """The (variant, noise level, controller) groups a campaign is summarised by: one per
    controller, times the variants and the noise levels when the spec has them."""
    variants = [v.name for v in spec.variants] or [None]
    levels = sorted(set(float(x) for x in spec.perturbations.pixel_noise_levels_px)) or [None]
    return [(v, s, c) for v in variants for s in levels for c in spec.controllers]


def group_label(summary: dict) -> str:
    """'nf', 'board nf' or 'board σ=0.5 nf': the group of a summary, for tables and progress."""
    parts = [summary["variant"]] if summary.get("variant") else []
    if summary.get("pixel_noise_px") is not None:
        parts.append(f"σ={summary['pixel_noise_px']:g}")
    return " ".join(parts + [summary["controller"]])


SUMMARY_COLUMNS = (["variant", "pixel_noise_px", "controller", "runs", "successes", "success_rate", "wilson_low",
                    "wilson_high", "t_conv_median_s",
                    "t_conv_p95_s", "min_margin_median_px", "min_margin_p05_px", "min_margin_p95_px",
                    "final_error_median_px", "final_error_p95_px", "replans_median",
                    "replans_max", "replans_after_t_conv_median", "replans_after_t_conv_max"]
                   + [f"status_{s.value}" for s in RunStatus])


def _fmt(x, digits=3) -> str:
    return "–" if x is None else f"{x:.{digits}g}"


def summary_csv(summaries: list[dict]) -> str:
    return format_row({c: c for c in SUMMARY_COLUMNS}, SUMMARY_COLUMNS) + "".join(
        format_row(s, SUMMARY_COLUMNS) for s in summaries)


def summary_markdown(spec_name: str, description: str, summaries: list[dict], samples: list[dict],
                     total_samples: int, complete: bool, threshold_px: float) -> str:
    """The human-readable summary: per controller the success rate with its 95 % Wilson
    interval, every status's count, t_conv and min-margin quantiles; the rejected draws."""
    lines = [f"# Campaign `{spec_name}`", ""]
    if description:
        lines += [description.strip(), ""]
    if not complete:
        lines += ["**Incomplete**: the campaign was interrupted; rerun the same command to finish it. "
                  "The numbers below are those of the runs finished so far.", ""]
    lines += [f"{total_samples} samples; success = the true feature error (max of the 8 coordinates) ends and stays "
              f"below {threshold_px:g} px, with every feature inside the image throughout.", "",
              "| group | runs | success | 95 % Wilson interval | t_conv median / p95 (s) | "
              "min margin median / p5 / p95 (px) | re-plans median / max (after t_conv) |",
              "|---|---|---|---|---|---|---|"]
    for s in summaries:
        rate = "–" if s["success_rate"] is None else f"{100 * s['success_rate']:.1f} % ({s['successes']}/{s['runs']})"
        lines.append(f"| {group_label(s)} | {s['runs']} | {rate} | [{100 * s['wilson_low']:.1f} %, "
                     f"{100 * s['wilson_high']:.1f} %] | {_fmt(s['t_conv_median_s'])} / {_fmt(s['t_conv_p95_s'])} | "
                     f"{_fmt(s['min_margin_median_px'])} / {_fmt(s['min_margin_p05_px'])} / "
                     f"{_fmt(s['min_margin_p95_px'])} | {_fmt(s['replans_median'])} / {_fmt(s['replans_max'])} "
                     f"({_fmt(s['replans_after_t_conv_median'])} / {_fmt(s['replans_after_t_conv_max'])}) |")
    statuses = [st.value for st in RunStatus if any(s[f"status_{st.value}"] for s in summaries)]
    lines += ["", "Status counts:", "", "| group | " + " | ".join(statuses) + " |",
              "|---|" + "---|" * len(statuses)]
    for s in summaries:
        lines.append(f"| {group_label(s)} | " + " | ".join(str(s[f"status_{st}"]) for st in statuses) + " |")
    rejected = {r: sum(int(row.get(f"rejected_{r}") or 0) for row in samples) for r in REJECTION_REASONS}
    draws = sum(int(row.get("attempts") or 0) for row in samples)
    lines += ["", f"Initial poses: {draws} draws for {len(samples)} feasible samples; rejected draws by reason: "
              + (", ".join(f"{k} {v}" for k, v in rejected.items() if v) or "none") + ".", ""]
    return "\n".join(lines)


__all__ = ["SUMMARY_COLUMNS", "controller_summary", "group_label", "summary_groups", "summary_csv", "summary_markdown", "wilson_interval"]
