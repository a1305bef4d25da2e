"""Figures of a Monte Carlo campaign (PNG): success rate against the initial rotation angle
and against the pixel noise σ (binned, with 95 % Wilson intervals), and the distribution of
the minimum border margins, one curve per controller; for a sweep of noise levels, success
against the level per variant and controller.

Rows are those of ``results.csv`` (strings, as read back); ``interval(k, n)`` gives the
(low, high) interval of a proportion (the campaign's Wilson interval).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

_COLORS = {"nf": "tab:blue", "ibvs": "tab:orange", "pbvs": "tab:green", "2.5d": "tab:red"}


def _groups(rows, controllers):
    """(label, colour, line style, rows) per controller, and per variant when there are variants."""
    variants = sorted({r.get("variant", "") for r in rows} - {""})
    styles = ["-", "--", ":", "-."]
    if not variants:
        return [(c, _COLORS.get(c), "-", [r for r in rows if r["controller"] == c]) for c in controllers]
    palette = plt.get_cmap("tab10").colors  # a colour per variant, a line style per controller
    return [(f"{v} {c}", palette[i % len(palette)], styles[j % len(styles)],
             [r for r in rows if r["controller"] == c and r.get("variant") == v])
            for i, v in enumerate(variants) for j, c in enumerate(controllers)]


def _binned_success(ax, rows, controllers, key, bins, interval, xlabel, title):
    groups = _groups(rows, controllers)
    for j, (label, color, style, mine) in enumerate(groups):
        x = np.array([float(r[key]) for r in mine])
        ok = np.array([r["success"] == "1" for r in mine])
        centres, rates, lows, highs = [], [], [], []
        for lo, hi in zip(bins[:-1], bins[1:]):
            inside = (x >= lo) & ((x < hi) | (hi == bins[-1]) & (x <= hi))
            n = int(inside.sum())
            if n == 0:
                continue
            k = int(ok[inside].sum())
            a, b = interval(k, n)
            width = hi - lo
            centres.append(lo + width * (0.5 + 0.06 * (j - (len(groups) - 1) / 2)))
            rates.append(100 * k / n)
            lows.append(max(0.0, 100 * (k / n - a)))  # ≥ 0 also under round-off
            highs.append(max(0.0, 100 * (b - k / n)))
        if centres:
            ax.errorbar(centres, rates, yerr=[lows, highs], fmt="o" + style, capsize=3, ms=4, color=color, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("success rate [%] (95 % Wilson interval)")
    ax.set_ylim(-3, 103)
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)


def _bins(values: np.ndarray, count: int) -> np.ndarray | None:
    lo, hi = (float(values.min()), float(values.max())) if values.size else (0.0, 0.0)
    if hi <= lo:
        return None
    return np.linspace(lo, hi, count + 1)


def _noise_levels_figure(name: str, summaries: list[dict], path: Path) -> None:
    """Success against the discrete noise levels, one curve per (variant, controller)."""
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    curves = sorted({(s["variant"], s["controller"]) for s in summaries})
    styles = ["-", "--", ":", "-."]
    variants = sorted({v for v, _ in curves})
    for variant, controller in curves:
        mine = sorted((s for s in summaries if (s["variant"], s["controller"]) == (variant, controller) and s["runs"]),
                      key=lambda s: s["pixel_noise_px"])
        if not mine:
            continue
        x = [s["pixel_noise_px"] for s in mine]
        y = [100 * s["success_rate"] for s in mine]
        err = [[max(0.0, yi - 100 * s["wilson_low"]) for yi, s in zip(y, mine)],
               [max(0.0, 100 * s["wilson_high"] - yi) for yi, s in zip(y, mine)]]
        ax.errorbar(x, y, yerr=err, fmt="o" + styles[variants.index(variant) % len(styles)], capsize=3, ms=4,
                    color=_COLORS.get(controller), label=f"{variant} {controller}".strip())
    ax.set_xlabel("pixel noise σ per coordinate [px]")
    ax.set_ylabel("success rate [%] (95 % Wilson interval)")
    ax.set_ylim(-3, 103)
    ax.grid(alpha=0.3)
    ax.set_title(f"campaign {name}: success rate vs noise level", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def save_campaign_figures(name: str, rows: list[dict], controllers: list[str], out_dir: Path, interval,
                          bins: int = 8, summaries: list[dict] | None = None) -> list[Path]:
    """Write the campaign's figures into ``out_dir``; returns their paths. With ``summaries``
    of discrete noise levels (``pixel_noise_levels_px``) also ``success_vs_noise_level.png``."""
    out = Path(out_dir)
    written = []
    if summaries and any(s.get("pixel_noise_px") is not None for s in summaries):
        _noise_levels_figure(name, summaries, out / "success_vs_noise_level.png")
        written.append(out / "success_vs_noise_level.png")
    for key, xlabel, fname, what in [
        ("rotation_deg", "initial rotation angle θ [deg]", "success_vs_rotation.png", "initial rotation"),
        ("pixel_noise_px", "pixel noise σ [px]", "success_vs_noise.png", "pixel noise"),
    ]:
        values = np.array([float(r[key]) for r in rows]) if rows else np.zeros(0)
        edges = _bins(values, bins)
        fig, ax = plt.subplots(figsize=(7, 4.5))
        if edges is None:
            value = f"{values[0]:g}" if values.size else "–"
            ax.text(0.5, 0.5, f"{what} is the same in every sample ({value})", ha="center", va="center",
                    transform=ax.transAxes)
            ax.set_axis_off()
        else:
            _binned_success(ax, rows, controllers, key, edges, interval, xlabel,
                            f"campaign {name}: success rate vs {what} ({len(rows)} runs)")
        fig.tight_layout()
        fig.savefig(out / fname, dpi=110)
        plt.close(fig)
        written.append(out / fname)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, color, style, mine in _groups(rows, controllers):
        m = np.sort([float(r["min_margin_px"]) for r in mine if r["min_margin_px"] != ""])
        if m.size:
            ax.step(m, np.arange(1, m.size + 1) / m.size * 100, where="post", color=color, ls=style, label=label)
    ax.axvline(0.0, color="gray", ls="--", lw=1, label="image border")
    ax.set_xlabel("minimum border margin over the run [px] (< 0: a feature left the image)")
    ax.set_ylabel("runs with a smaller margin [%]")
    ax.set_title(f"campaign {name}: distribution of the minimum border margin", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "min_margin_distribution.png", dpi=110)
    plt.close(fig)
    written.append(out / "min_margin_distribution.png")
    return written


__all__ = ["save_campaign_figures"]
