"""Metrics of a run (metrics.json), computed from logged signals and ground truth, and
comparisons of two runs' image paths."""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import RigidTransform

from ..builders.servo_controller import frame_rate_bound_of
from ..core.camera_pose import vector_to_pose
from ..core.rotations import angle_deg, axis_angle_from_rotation
from ..core.tracking_law import lyapunov_v2
from ..kinds import ControllerKind
from ..scenarios import Scenario
from .event_times import depth_interpolant, feature_interpolant, refined_max, refined_time_to_converge
from .run_record import RunRecord


def _finite_or_none(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def max_relative_increase(values) -> float:
    """Largest increase between consecutive samples divided by the initial value (≥ 0)."""
    v = np.asarray(values, dtype=float).reshape(-1)
    if len(v) < 2:
        return 0.0
    inc = float(max(np.max(np.diff(v)), 0.0))
    return inc / max(abs(v[0]), 1e-300)


def time_to_converge(t, error, threshold) -> float | None:
    """First time after which ``error`` stays below ``threshold`` (None if never)."""
    above = np.flatnonzero(np.asarray(error) >= threshold)
    if len(above) == 0:
        return float(t[0])
    if above[-1] == len(t) - 1:
        return None
    return float(t[above[-1] + 1])


def pose_errors(X_WC: RigidTransform, X_WG: RigidTransform) -> tuple[float, float]:
    """(rotation angle rad, translation m) between the camera and goal poses."""
    X_GC = X_WG.inverse().multiply(X_WC)
    return (float(np.linalg.norm(axis_angle_from_rotation(X_GC.rotation().matrix()))),
            float(np.linalg.norm(X_GC.translation())))


def compute_metrics(s: Scenario, logs: dict, record: RunRecord) -> dict:
    """The metrics of a run from its logs (on the true features) and ``record`` (what the
    simulator and monitor recorded). The status, its message and ``converged`` are added
    by :func:`~nfvs_drake.runs.simulation.run` from :func:`~nfvs_drake.runs.status.classify_run`."""
    t = logs["t"]
    goal = s.goal_features()
    feat = logs["features"]
    finite = np.all(np.isfinite(feat), axis=1)
    if not finite.all():  # a point got behind the camera in the last sample(s)
        keep = np.flatnonzero(finite)
        logs = {k: v[keep] for k, v in logs.items()}
        t = logs["t"]
        feat = logs["features"]
    err = np.max(np.abs(feat - goal[None, :]), axis=1)
    final_err = float(err[-1])
    ttc_steps = time_to_converge(t, err, s.convergence_threshold_px)
    interp = feature_interpolant(s.A(), logs, realised_twist_key(logs))
    ttc = ttc_steps if interp is None else refined_time_to_converge(interp, goal, s.convergence_threshold_px, err)
    X_WC = vector_to_pose(logs["camera_pose"][-1])
    rot_err, trans_err = pose_errors(X_WC, s.X_WG())
    z1_true = s.z1_star_true_m()
    V2 = lyapunov_v2(logs["e_omega"], logs["e_v"], z1_true, logs["z1_hat"][:, 0], s.gains.k2)
    twist = logs["camera_twist"]
    sim_t = record.sim_time_s
    wall = record.wall_time_s
    fov_event = record.event("fov_exit")
    metrics = {
        "scenario": s.name,
        "sim_time_s": sim_t,
        "wall_time_s": wall,
        "realtime_factor": sim_t / wall if wall > 0 else None,
        "integrator_steps": record.integrator_steps,
        "derivative_evaluations": record.derivative_evaluations,
        "features_always_in_fov": fov_event is None and record.min_border_margin_px > 0,
        "min_border_margin_px": _finite_or_none(record.min_border_margin_px),
        "fov_event": fov_event,
        "final_feature_error_px": final_err,
        "time_to_converge_s": ttc,  # from the continuous solution (event_times.py)
        "time_to_converge_at_steps_s": ttc_steps,  # the first logged step after it
        "final_rotation_error_rad": rot_err,
        "final_translation_error_m": trans_err,
        "z1_hat_final_m": float(logs["z1_hat"][-1, 0]),
        "z1_true_m": z1_true,
        "peak_camera_linear_speed_mps": float(np.max(np.linalg.norm(twist[:, :3], axis=1))),
        "peak_camera_angular_speed_radps": float(np.max(np.linalg.norm(twist[:, 3:], axis=1))),
        # Without time scaling the planner reports v_cd per metre of z1* (eq. B.3).
        "peak_desired_linear_speed_mps": float(np.max(np.linalg.norm(logs["desired_camera_twist"][:, :3], axis=1))
                                               * record.desired_speed_scale_m),
        "peak_desired_angular_speed_radps": float(np.max(np.linalg.norm(logs["desired_camera_twist"][:, 3:], axis=1))),
        "min_distance_ratio_gamma": float(np.min(logs["gamma"])),
        "V1_max_increase": max_relative_increase(logs["phi"][:, 0]),
        "V2_max_increase": max_relative_increase(V2),
        "V1_initial": float(logs["phi"][0, 0]),
        "V2_initial": float(V2[0]),
    }
    if "marker_pixel_counts" in logs:
        metrics.update(detector_metrics(logs, s))
        metrics["features_lost_event"] = record.event("features_lost")
    if "joint_state" in logs and record.joint_limits is not None:
        metrics.update(arm_metrics(logs, record.joint_limits))
    metrics.update(path_metrics(s, logs))
    metrics.update(plane_normal_metrics(s, logs, record))
    metrics["controller"] = s.controller
    # The frame camera's bounds on the adaptive gain and the plan (core/frame_rate_bound), None when off.
    metrics["frame_rate_bound"] = frame_rate_bound_of(s)
    metrics["diverged_event"] = record.event("diverged")
    metrics["self_occlusion_event"] = record.event("self_occlusion")
    metrics["workspace_event"] = record.event("workspace_exceeded")
    if "measured_features" in logs and "marker_pixel_counts" not in logs:  # sampled ideal camera
        diff = np.abs(logs["measured_features"] - logs["features"])
        metrics["max_measured_vs_true_px"] = float(np.max(diff))
        metrics["final_measured_vs_true_px"] = float(np.max(diff[-1]))
    metrics["planner_stall_event"] = record.event("planner_stall")
    if s.controller != ControllerKind.NF:  # V1, V2 are the NF method's Lyapunov functions
        for k in ("V1_max_increase", "V2_max_increase", "V1_initial", "V2_initial"):
            metrics[k] = None
    return metrics


def fallback_metrics(s: Scenario, record: RunRecord) -> dict:
    """What is known of a run whose logs do not allow :func:`compute_metrics` (e.g. it
    failed or was interrupted before the first sample): the run facts, None elsewhere."""
    sim_t, wall = record.sim_time_s, record.wall_time_s
    return {
        "scenario": s.name, "controller": s.controller, "sim_time_s": sim_t, "wall_time_s": wall,
        "realtime_factor": sim_t / wall if wall > 0 else None, "integrator_steps": record.integrator_steps,
        "derivative_evaluations": record.derivative_evaluations,
        "min_border_margin_px": _finite_or_none(record.min_border_margin_px), "fov_event": record.event("fov_exit"),
        "final_feature_error_px": None, "time_to_converge_s": None,
    }


def arm_metrics(logs: dict, limits) -> dict:
    """Joint-space metrics of a robot run: speed, limit margin and torque use, and how well the
    realised camera twist tracked the commanded one."""
    n = len(limits.velocity_radps)
    q, qd = logs["joint_state"][:, :n], logs["joint_state"][:, n:2 * n]
    margin = np.minimum(q - limits.lower_rad[None, :], limits.upper_rad[None, :] - q)
    tau = logs["joint_torque"]
    err = logs["camera_twist"] - logs["realised_camera_twist"]
    ev, ew = np.linalg.norm(err[:, :3], axis=1), np.linalg.norm(err[:, 3:], axis=1)
    t = logs["t"]
    after = t >= t[0] + 0.1  # the arm starts at rest while the first command is not zero
    return {
        "peak_joint_speed_fraction": float(np.max(np.abs(qd) / limits.velocity_radps[None, :])),
        "peak_joint_speed_fraction_per_joint": (np.max(np.abs(qd), axis=0) / limits.velocity_radps).tolist(),
        "peak_requested_joint_speed_fraction": float(np.max(logs["requested_joint_speed_fraction"])),
        "min_task_scale": float(np.min(logs["task_scale"])),
        "min_joint_limit_margin_rad": float(np.min(margin)),
        "joint_limit_reached": bool(np.min(margin) <= 0.0),
        "max_joint_torque_fraction": float(np.max(np.abs(tau) / limits.effort_nm[None, :])),
        "twist_tracking_error_max_mps": float(np.max(ev)),
        "twist_tracking_error_max_radps": float(np.max(ew)),
        "twist_tracking_error_rms_mps": float(np.sqrt(np.mean(ev ** 2))),
        "twist_tracking_error_rms_radps": float(np.sqrt(np.mean(ew ** 2))),
        "twist_tracking_error_max_after_0p1s_mps": float(np.max(ev[after])) if after.any() else None,
        "twist_tracking_error_max_after_0p1s_radps": float(np.max(ew[after])) if after.any() else None,
    }


def detector_metrics(logs: dict, s: Scenario) -> dict:
    """Rendered-camera metrics: how often all markers were seen and how far the measured
    (held) features were from the analytic projection (sampling delay included)."""
    valid = logs["features_valid"][:, 0] > 0.5
    diff = np.abs(logs["measured_features"] - logs["features"])
    return {
        "all_markers_valid_every_sample": bool(valid.all()),
        "first_invalid_time_s": float(logs["t"][np.argmin(valid)]) if not valid.all() else None,
        "max_measured_vs_analytic_px": float(np.max(diff[valid])) if valid.any() else None,
        "final_measured_vs_analytic_px": float(np.max(diff[-1])),
        "min_marker_pixel_count": int(np.min(logs["marker_pixel_counts"][valid])) if valid.any() else 0,
    }


def path_metrics(s: Scenario, logs: dict) -> dict:
    """Comparison metrics in the style of Gans, Hutchinson & Corke (2003): how far features
    went outside the image, how straight the image paths were, how far the camera travelled
    and retreated along its optical axis."""
    feat = logs["features"]
    ok = np.all(np.isfinite(feat), axis=1)
    f = feat[ok].reshape(-1, 4, 2)
    b = s.image_bounds
    outside = np.maximum.reduce([b.u_min - f[..., 0], f[..., 0] - b.u_max, b.v_min - f[..., 1], f[..., 1] - b.v_max])
    goal = s.goal_features().reshape(4, 2)
    seg = np.linalg.norm(np.diff(f, axis=0), axis=2).sum(axis=0)  # per point, px
    straight = np.linalg.norm(goal - f[0], axis=1)
    ratio = seg / np.maximum(straight, 1e-9)
    p = np.array([vector_to_pose(x).translation() for x in logs["camera_pose"][ok]])
    depth = np.nanmean(logs["point_depths"][ok], axis=1)
    z_goal = float(np.mean(s.points_in_camera(s.X_WG())[:, 2]))
    depth_interp = depth_interpolant(s.A(), {k: v[ok] for k, v in logs.items()}, realised_twist_key(logs))
    max_depth = refined_max(depth_interp) if depth_interp is not None and len(depth) > 1 else float(depth.max())
    return {
        "max_feature_excursion_px": float(max(0.0, outside.max())) if outside.size else None,
        "image_path_length_px": seg.tolist(),
        "image_path_straightness": float(np.mean(ratio)),  # path / straight line, mean over points (1 = straight)
        "camera_path_length_m": float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0,
        "max_camera_retreat_m": float(max(0.0, max_depth - max(depth[0], z_goal))),
        # Farthest logged camera position from the goal camera's (the workspace a run needs), m.
        "max_goal_distance_m": float(np.linalg.norm(p - s.X_WG().translation(), axis=1).max()) if len(p) else None,
    }


def realised_twist_key(logs: dict) -> str:
    """The log of the twist the camera really moved with: the arm's realised twist, else
    the servo controller's applied command (the free-flying camera moves with it)."""
    return "realised_camera_twist" if "realised_camera_twist" in logs else "applied_camera_twist"


def plane_normal_metrics(s: Scenario, logs: dict, record: RunRecord) -> dict:
    """Which plane normal the run used and how far it was from the true one (deg): the
    planner's n* (its Π), the decomposition branch the controller chose at the start and
    at the end, and the branch switches the controller logged."""
    true = s.n_star_true()
    out = {"n_star_true": true.tolist(), "branch_switches": list(record.branch_switches)}
    for key, name, row in (("n_star", "n_star_planner", 0), ("branch_normal", "branch_normal_initial", 0),
                           ("branch_normal", "branch_normal_final", -1)):
        n = logs[key][row] if key in logs else np.full(3, np.nan)
        out[name] = n.tolist()
        out[f"{name}_error_deg"] = angle_deg(n, true) if np.all(np.isfinite(n)) else None
    return out


def same_time_deviation_px(logs_a: dict, logs_b: dict, samples: int = 1500) -> float:
    """Max over time (common grid) and coordinates of |p_a(t) − p_b(t)| between two runs'
    ``features`` logs, px."""
    t = np.linspace(0.0, min(logs_a["t"][-1], logs_b["t"][-1]), samples)
    fa = np.column_stack([np.interp(t, logs_a["t"], logs_a["features"][:, k]) for k in range(8)])
    fb = np.column_stack([np.interp(t, logs_b["t"], logs_b["features"][:, k]) for k in range(8)])
    return float(np.abs(fa - fb).max())


def image_path_deviation_px(logs_a: dict, logs_b: dict) -> float:
    """Symmetric Hausdorff distance (px) between two runs' image paths, max over the 4
    points: how far one run's path strays from the other's, whatever the timing."""
    worst = 0.0
    for i in range(4):
        pa, pb = logs_a["features"][:, 2 * i:2 * i + 2], logs_b["features"][:, 2 * i:2 * i + 2]
        d = np.linalg.norm(pa[:, None, :] - pb[None, :, :], axis=2)
        worst = max(worst, d.min(axis=1).max(), d.min(axis=0).max())
    return float(worst)
