"""The paper's figure set (Figs. 2–8) plus φ and V2 and the n* estimate, as matplotlib PNG files."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..builders.servo_controller import make_controller  # noqa: E402
from ..core.normal_estimator_model import EVIDENCE, FRAMES  # noqa: E402
from ..core.rotations import angle_deg  # noqa: E402
from ..core.tracking_law import lyapunov_v2  # noqa: E402
from ..kinds import CameraKind, ControllerKind  # noqa: E402
from ..scenarios import Scenario  # noqa: E402

_COLORS = ["tab:blue", "tab:orange", "tab:green", "tab:red"]


def plot_image_trajectory(ax, features, goal, bounds, title):
    """Image paths of the 4 points (px), their start (○) and goal (★), the image border."""
    p = features.reshape(len(features), 4, 2)
    for i in range(4):
        ax.plot(p[:, i, 0], p[:, i, 1], color=_COLORS[i], lw=1.2, label=f"point {i + 1}")
        ax.plot(p[0, i, 0], p[0, i, 1], "o", color=_COLORS[i], mfc="none")
        ax.plot(goal[2 * i], goal[2 * i + 1], "*", color=_COLORS[i], ms=10)
    ax.add_patch(plt.Rectangle((bounds.u_min, bounds.v_min), bounds.u_max - bounds.u_min, bounds.v_max - bounds.v_min,
                               fill=False, ls="--", color="gray"))
    ax.plot([], [], "o", color="k", mfc="none", label="start")
    ax.plot([], [], "*", color="k", ms=9, label="goal")
    ax.plot([], [], "--", color="gray", label="image border")
    ax.set_xlim(bounds.u_min - 10, bounds.u_max + 10)
    ax.set_ylim(bounds.v_max + 10, bounds.v_min - 10)  # image v axis points down
    ax.set_aspect("equal")
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="lower right", fontsize=7, ncol=2)


def transient_end(t, data, fraction: float = 0.01) -> float:
    """The time after which every column of ``data`` stays within ``fraction`` of its
    largest excursion from its final value (s): where the action ends."""
    t = np.asarray(t, dtype=float)
    if len(t) < 2:
        return float(t[-1]) if len(t) else 0.0
    dev = np.abs(np.asarray(data, dtype=float) - np.asarray(data, dtype=float)[-1])
    scale = np.nanmax(dev, axis=0)
    busy = np.any(dev > fraction * np.where(scale > 0, scale, np.inf), axis=1)
    idx = np.flatnonzero(busy)
    return float(t[min(idx[-1] + 1, len(t) - 1)]) if len(idx) else float(t[0])


def _time_plot(path, t, series, labels, title, overlays=None):
    """One row per label; a second column zooms on the transient when it is short (the
    paper's signals settle in well under a second of a 10 s run). ``overlays``: per row
    an optional (values, label) drawn dashed, e.g. the true z1*."""
    t_end = transient_end(t, series) if len(t) > 1 else 0.0
    zoom = len(t) > 1 and t_end < 0.5 * (t[-1] - t[0])
    t_zoom = min(t[-1], max(1.3 * t_end, 0.05)) if zoom else None
    rows = len(labels)
    fig, axes = plt.subplots(rows, 2 if zoom else 1, figsize=(10 if zoom else 6, 1.6 * rows + 0.7), sharex="col",
                             squeeze=False)
    for k in range(rows):
        for c, ax in enumerate(axes[k]):
            ax.plot(t, series[:, k], lw=1.2)
            if overlays and overlays[k] is not None:
                ax.plot(t, overlays[k][0], lw=1.0, ls="--", color="k", label=overlays[k][1])
                ax.legend(fontsize=7, loc="best")
            ax.grid(alpha=0.3)
            if c == 1:
                ax.set_xlim(t[0], t_zoom)
        axes[k, 0].set_ylabel(labels[k])
    axes[-1, 0].set_xlabel("time [s]")
    axes[0, 0].set_title("whole run", fontsize=9)
    if zoom:
        axes[-1, 1].set_xlabel("time [s]")
        axes[0, 1].set_title(f"first {t_zoom:.3g} s (the transient)", fontsize=9)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _figure_name_suffix(s: Scenario) -> str:
    return " — rendered camera (the loop used features measured in the images)" if s.camera.kind == CameraKind.RENDERED else ""


def save_figures(s: Scenario, logs: dict, out_dir: Path, limits=None) -> list[Path]:
    """Write the figure set to ``out_dir``; returns the files written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bounds = s.image_bounds
    goal = s.goal_features()
    t = logs["t"]
    files = []
    label = f"{s.name}{_figure_name_suffix(s)}"

    for key, name, title in [("desired_features", "fig2_desired_image_trajectory.png", "Desired image trajectory"),
                             ("features", "fig3_actual_image_trajectory.png", "Actual image trajectory")]:
        fig, ax = plt.subplots(figsize=(5.8, 6.0))
        plot_image_trajectory(ax, logs[key], goal, bounds, f"{title}\n{label}")
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        files.append(out / name)

    z1 = s.z1_star_true_m()
    specs = [
        ("fig4_translational_error.png", logs["e_v"], ["e_v1 [px]", "e_v2 [px]", "e_v3 [-]"], None,
         "Translational tracking error e_v (eq. 37)"),
        ("fig5_rotational_error.png", logs["e_omega"], ["e_ω1 [rad]", "e_ω2 [rad]", "e_ω3 [rad]"], None,
         "Rotational tracking error e_ω (eq. 36)"),
        ("fig6_z1_hat.png", logs["z1_hat"][:, :1], ["depth [m]"], [(np.full(len(t), z1), f"true z1* = {z1:.3f} m")],
         "Depth estimate ẑ1* (eq. 42) and the true z1*"),
        ("fig7_angular_velocity.png", logs["camera_twist"][:, 3:], ["ω_c1 [rad/s]", "ω_c2 [rad/s]", "ω_c3 [rad/s]"],
         None, "Angular velocity input ω_c (eq. 40)"),
        ("fig8_linear_velocity.png", logs["camera_twist"][:, :3], ["v_c1 [m/s]", "v_c2 [m/s]", "v_c3 [m/s]"], None,
         "Linear velocity input v_c (eq. 41)"),
    ]
    for name, data, labels, overlays, title in specs:
        _time_plot(out / name, t, data, labels, f"{title}\n{label}", overlays)
        files.append(out / name)

    V2 = lyapunov_v2(logs["e_omega"], logs["e_v"], s.z1_star_true_m(), logs["z1_hat"][:, 0], s.gains.k2)
    fig, axes = plt.subplots(2, 1, figsize=(6, 4.2), sharex=True)
    axes[0].plot(t, logs["phi"][:, 0])
    axes[0].set_ylabel("φ = V1 (eq. 31)")
    axes[1].semilogy(t, np.maximum(V2, 1e-300))
    axes[1].set_ylabel("V2 (eq. 47)")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"Lyapunov functions — {label}")
    fig.tight_layout()
    fig.savefig(out / "fig9_lyapunov.png", dpi=110)
    plt.close(fig)
    files.append(out / "fig9_lyapunov.png")
    if "joint_state" in logs and limits is not None:
        files += save_joint_figures(s, logs, limits, out)
    if s.controller == ControllerKind.NF and "n_star_estimator" in logs:
        files += save_normal_estimate_figure(s, logs, out, label)
    return files


def save_normal_estimate_figure(s: Scenario, logs: dict, out: Path, label: str) -> list[Path]:
    """The n* estimate over time (core/normal_estimation): its angle from the true normal with
    its 95 % cone (deg) and the evidence against the branch in use (CUSUM, reset at a swap, with
    the swap threshold τ); none when no frame was fused (e.g. exact features)."""
    states = logs["n_star_estimator"]
    if not np.all(np.isfinite(states)) or states[-1, FRAMES] == 0:
        return []
    normals = make_controller(s).normals
    t, true = logs["t"], s.n_star_true()
    est = [normals.estimate(x) for x in states]
    error = np.array([angle_deg(n, true) for n, _, _ in est])
    cone = np.array([c for _, _, c in est])
    fig, axes = plt.subplots(2, 1, figsize=(6.4, 4.6), sharex=True)
    axes[0].plot(t, error, lw=1.2, label="angle of the estimate from the true n*")
    axes[0].plot(t, cone, lw=1.0, ls="--", color="k", label="its 95 % cone")
    axes[0].set_ylabel("[deg]")
    axes[1].plot(t, states[:, EVIDENCE], lw=1.2, label="evidence against the branch in use")
    axes[1].axhline(normals.settings.evidence_threshold, ls=":", color="k", lw=1.0, label="swap threshold τ")
    axes[1].set_ylabel("CUSUM E")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle(f"n* estimate and branch evidence — {label}")
    fig.tight_layout()
    fig.savefig(out / "fig_normal_estimate.png", dpi=110)
    plt.close(fig)
    return [out / "fig_normal_estimate.png"]


def save_joint_figures(s: Scenario, logs: dict, limits, out: Path) -> list[Path]:
    """Joint positions and velocities with their limits, and commanded vs realised twist."""
    t = logs["t"]
    n = len(limits.velocity_radps)
    files = []
    for name, data, lo, hi, unit, title in [
            ("fig10_joint_positions.png", logs["joint_state"][:, :n], limits.lower_rad, limits.upper_rad, "rad",
             "Joint positions"),
            ("fig11_joint_velocities.png", logs["joint_state"][:, n:2 * n], -limits.velocity_radps,
             limits.velocity_radps, "rad/s", "Joint velocities")]:
        fig, axes = plt.subplots(n, 1, figsize=(6, 1.25 * n + 0.6), sharex=True)
        for k, ax in enumerate(axes):
            ax.plot(t, data[:, k], lw=1.2)
            for b in (lo[k], hi[k]):
                ax.axhline(b, color="tab:red", ls="--", lw=0.8)
            pad = 0.08 * (hi[k] - lo[k])
            ax.set_ylim(lo[k] - pad, hi[k] + pad)
            ax.set_ylabel(f"q{k + 1}" if unit == "rad" else f"q̇{k + 1}")
            ax.grid(alpha=0.3)
        axes[-1].set_xlabel("time [s]")
        fig.suptitle(f"{title} [{unit}] with limits (red) — {s.name}")
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        files.append(out / name)
    fig, axes = plt.subplots(6, 1, figsize=(6, 8.2), sharex=True)
    labels = ["v1 [m/s]", "v2 [m/s]", "v3 [m/s]", "ω1 [rad/s]", "ω2 [rad/s]", "ω3 [rad/s]"]
    for k, ax in enumerate(axes):
        ax.plot(t, logs["camera_twist"][:, k], lw=1.2, label="commanded")
        ax.plot(t, logs["realised_camera_twist"][:, k], lw=1.0, ls="--", label="realised")
        ax.set_ylabel(labels[k])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"Camera twist, commanded vs realised by the arm — {s.name}")
    fig.tight_layout()
    fig.savefig(out / "fig12_twist_tracking.png", dpi=110)
    plt.close(fig)
    files.append(out / "fig12_twist_tracking.png")
    return files
