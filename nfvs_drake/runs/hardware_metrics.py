"""Metrics of a hardware run (``run --hardware``): the image error as measured, the link's
timing (command period, command → status latency, image age), the message counts, and —
joined with the simulator's ground truth when there is one — the true image error."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..scenarios import Scenario
from ..systems.lcm_inbox import LINK
from .metrics import time_to_converge


@dataclasses.dataclass
class HardwareRecord:
    """What the hardware run measured besides its logs."""

    wall_time_s: float
    sim_time_s: float
    lcm_url: str
    armed: bool
    command_times_s: list[float]  # clock times of the commands sent, s
    latencies_s: list[float]  # command → status echo, s
    message_counts: dict  # channel -> {"accepted": n, reason: n}
    commands_withheld: int  # not armed: computed, not sent
    hold_commands: int  # hold commands sent after the loop ended
    clamped: int  # commands limited by the final reach clamp
    control_period_s: float
    clock: str  # "monotonic" (real time) or "lockstep" (the robot simulator's time)
    stalls: list = dataclasses.field(default_factory=list)  # the controller's own pauses (LcmInbox.stalls: Pause)


def percentiles_ms(values, qs=(50, 99)) -> dict | None:
    """{"p50": …, "p99": …, "max": …} in ms of ``values`` (s); None when empty."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return None
    out = {f"p{q}": float(np.percentile(v, q) * 1e3) for q in qs}
    out["max"] = float(v.max() * 1e3)
    out["samples"] = int(len(v))
    return out


def robot_clock(logs: dict) -> np.ndarray:
    """Per logged sample, the robot's clock now (s): the newest status's utime plus its age."""
    link = logs["link"]
    return link[:, LINK["status_utime_s"]] + (link[:, LINK["latched_at"]] - link[:, LINK["status_received_at"]])


def image_ages_s(logs: dict) -> np.ndarray:
    """The age of each image when the detector used it (robot clock − capture stamp), s."""
    stamp = logs["frame_stamp"][:, 0]
    new = np.flatnonzero((stamp >= 0) & (np.diff(np.concatenate([[-1.0], stamp])) != 0))
    return robot_clock(logs)[new] - stamp[new]


def feature_error(s: Scenario, features) -> np.ndarray:
    """max over the 8 coordinates of |p − p*|, px, per sample."""
    return np.max(np.abs(np.asarray(features) - s.goal_features()), axis=1)


def join_truth(logs: dict, truth: dict) -> np.ndarray:
    """The true features (N, 8, px) at the logged samples, interpolated in the truth's time
    (the robot clock); NaN outside it."""
    t_robot = robot_clock(logs)
    out = np.full((len(t_robot), 8), np.nan)
    tt = np.asarray(truth["t"])
    if len(tt) < 2:
        return out
    inside = (t_robot >= tt[0]) & (t_robot <= tt[-1])
    for k in range(8):
        out[inside, k] = np.interp(t_robot[inside], tt, truth["features"][:, k])
    return out


def hardware_metrics(s: Scenario, logs: dict, record: HardwareRecord) -> dict:
    """metrics.json of a hardware run (the status and its message are added by the run)."""
    m: dict = {"hardware": True, "lcm_url": record.lcm_url, "armed": record.armed, "clock": record.clock,
               "wall_time_s": record.wall_time_s, "sim_time_s": record.sim_time_s,
               "realtime_factor": record.sim_time_s / record.wall_time_s if record.wall_time_s > 0 else None}
    t = logs.get("t", np.zeros(0))
    m["final_feature_error_px"] = m["time_to_converge_s"] = None
    if len(t):
        valid = logs["features_valid"][:, 0] > 0.5
        err = feature_error(s, logs["measured_features"])
        err = np.where(valid, err, np.inf)  # an image without the target is not converged
        m["final_feature_error_px"] = float(err[-1]) if np.isfinite(err[-1]) else None
        m["time_to_converge_s"] = time_to_converge(t, err, s.convergence_threshold_px)
        m["initial_feature_error_px"] = float(feature_error(s, logs["measured_features"][:1])[0])
    periods = np.diff(np.asarray(record.command_times_s))
    h = record.control_period_s
    m["commands"] = {"published": len(record.command_times_s), "withheld": record.commands_withheld,
                     "hold_commands": record.hold_commands, "reach_clamped": record.clamped,
                     "period_ms": percentiles_ms(periods), "jitter_ms": percentiles_ms(np.abs(periods - h)),
                     "control_period_ms": h * 1e3}
    m["command_status_latency_ms"] = percentiles_ms(record.latencies_s)
    m["image_age_ms"] = percentiles_ms(image_ages_s(logs)) if len(t) else None
    m["status_age_ms"] = percentiles_ms(logs["link"][:, LINK["latched_at"]] - logs["link"][:, LINK["status_received_at"]]) \
        if len(t) else None
    pauses = record.stalls
    m["controller_stalls"] = {"count": len(pauses), "looked_again": sum(1 for p in pauses if p.looked_again),
                              "max_ms": float(1e3 * max(p.gap_s for p in pauses)) if pauses else None,
                              "pauses": [{"at_s": float(p.at_s), "gap_ms": float(1e3 * p.gap_s),
                                          "looked_again": bool(p.looked_again)} for p in pauses]}
    m["messages"] = record.message_counts
    m["messages_rejected"] = int(sum(n for c in record.message_counts.values() for k, n in c.items() if k != "accepted"))
    if "true_features" in logs and len(t):
        true_err = feature_error(s, logs["true_features"])
        known = np.isfinite(true_err)
        if known.any():
            m["true_final_feature_error_px"] = float(true_err[known][-1])
            m["true_time_to_converge_s"] = time_to_converge(t[known], true_err[known], s.convergence_threshold_px)
    return m


__all__ = ["HardwareRecord", "feature_error", "hardware_metrics", "image_ages_s", "join_truth", "percentiles_ms",
           "robot_clock"]
