"""Run a scenario with Drake's Simulator: monitors, progress, logs and metrics."""

from __future__ import annotations

import dataclasses
import math
import sys
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import EventStatus

from .free_flying_diagram import ServoLoop, build_free_flying_loop
from .metrics import compute_metrics
from .scenario import Scenario


@dataclasses.dataclass
class RunResult:
    """Outcome of :func:`run`: status, metrics, and the logged signals (name → (t, data))."""

    scenario: Scenario
    status: str
    message: str
    metrics: dict
    logs: dict[str, np.ndarray]
    loop: ServoLoop | None = None


class _RunMonitor:
    """Simulator monitor: stops the run when a feature leaves the image or a point gets
    behind the camera (status ``features_left_fov``), and prints progress."""

    def __init__(self, loop: ServoLoop, duration: float, progress: bool, stop_at_fov_exit: bool = True):
        self.loop, self.duration, self.progress = loop, duration, progress
        self.stop_at_fov_exit = stop_at_fov_exit
        self.max_depth = loop.scenario.divergence_depth_factor * loop.scenario.z1_star_true_m()
        self.diverged: dict | None = None
        self.bounds = loop.scenario.image_bounds.to_bounds()
        self.min_margin = math.inf
        self.event: dict | None = None
        self.next_report = 0.0
        self.t_wall = time.perf_counter()
        self.detector = loop.extras.get("detector")
        self.lost: dict | None = None
        self.hold_s = loop.scenario.camera.features_lost_hold_s

    def __call__(self, root_context):
        t = root_context.get_time()
        cam_ctx = self.loop.camera.GetMyContextFromRoot(root_context)
        features = self.loop.camera.GetOutputPort("features").Eval(cam_ctx)
        depths = self.loop.camera.GetOutputPort("point_depths").Eval(cam_ctx)
        margin = self.bounds.border_margin(features) if np.all(np.isfinite(features)) else -math.inf
        self.min_margin = min(self.min_margin, margin)
        if self.progress and t >= self.next_report:
            print(f"[{self.loop.scenario.name}] t = {t:6.2f} / {self.duration:.2f} s  "
                  f"({100 * t / self.duration:3.0f} %)  wall {time.perf_counter() - self.t_wall:6.1f} s  "
                  f"border margin {margin:6.1f} px", file=sys.stderr, flush=True)
            self.next_report += self.duration / 10.0
        if self.detector is not None:
            det_ctx = self.detector.GetMyContextFromRoot(root_context)
            if self.lost is None and self.detector.GetOutputPort("valid").Eval(det_ctx)[0] < 0.5:
                ok = self.detector.GetOutputPort("marker_valid").Eval(det_ctx) > 0.5
                frame_t = float(self.detector.GetOutputPort("frame_time").Eval(det_ctx)[0])
                reasons = self.detector.events[-1]["reasons"] if self.detector.events else []
                self.lost = {"time_s": frame_t, "missing_markers": np.flatnonzero(~ok).tolist(), "reasons": reasons}
                if self.progress:
                    print(f"[{self.loop.scenario.name}] marker(s) {self.lost['missing_markers']} lost at t = {frame_t:.3f} s "
                          f"({reasons}); commanding zero twist", file=sys.stderr, flush=True)
            if self.lost is not None and t >= self.lost["time_s"] + self.hold_s:
                return EventStatus.ReachedTermination(
                    self.loop.diagram, f"marker(s) {self.lost['missing_markers']} lost at t = {self.lost['time_s']:.3f} s")
        if np.max(depths) > self.max_depth:
            self.diverged = {"time_s": t, "max_depth_m": float(np.max(depths))}
            return EventStatus.ReachedTermination(
                self.loop.diagram, f"the camera diverged: target {np.max(depths):.2f} m away at t = {t:.3f} s")
        if np.any(depths <= 0.0) or margin <= 0.0:
            pts = np.flatnonzero((depths <= 0.0) | ~self._inside(features)).tolist()
            if self.event is None:
                self.event = {"time_s": t, "points": pts, "margin_px": margin}
            if self.stop_at_fov_exit or np.any(depths <= 0.0):
                return EventStatus.ReachedTermination(
                    self.loop.diagram, f"target point(s) {pts} left the field of view at t = {t:.3f} s")
        return EventStatus.Succeeded()

    def _inside(self, features):
        p = np.asarray(features).reshape(4, 2)
        b = self.bounds
        with np.errstate(invalid="ignore"):
            return (p[:, 0] > b.u_min) & (p[:, 0] < b.u_max) & (p[:, 1] > b.v_min) & (p[:, 1] < b.v_max)


def collect_logs(loop: ServoLoop, context) -> dict[str, np.ndarray]:
    """Logged signals as arrays: ``t`` (N,) and one (N, n) array per signal."""
    logs = {}
    for name, sink in loop.loggers.items():
        log = sink.FindLog(context)
        logs.setdefault("t", log.sample_times().copy())
        logs[name] = log.data().T.copy()
    return logs


def build_loop(scenario: Scenario, **kwargs) -> ServoLoop:
    """The scenario's diagram: free-flying camera or the iiwa (``scenario.robot.kind``)."""
    if scenario.robot.kind == "iiwa":
        from .iiwa_diagram import build_iiwa_loop
        return build_iiwa_loop(scenario, **kwargs)
    return build_free_flying_loop(scenario, **kwargs)


def run(scenario: Scenario, *, duration: float | None = None, progress: bool = True,
        build=build_loop, meshcat=None, record_every: int = 0, stop_at_fov_exit: bool = True) -> RunResult:
    """Build the scenario's diagram, simulate it and compute its metrics.

    Never raises for a failing run: the status is ``converged``, ``features_left_fov``,
    ``features_lost`` (rendered camera), ``diverged`` (a target point farther than
    ``divergence_depth_factor`` × z1*), ``timeout`` (not converged within the duration) or
    ``error`` (with the message). ``stop_at_fov_exit=False`` keeps simulating after a
    feature leaves the image (to measure how far it goes; the status still reports it).
    Invalid scenarios raise :class:`~nfvs_drake.scenario.ScenarioError` before simulating.
    """
    kwargs = {}
    if meshcat is not None:
        kwargs["meshcat"] = meshcat
    if record_every:
        kwargs["record_every"] = record_every
    loop = build(scenario, **kwargs)
    duration = scenario.duration_s if duration is None else float(duration)
    simulator = Simulator(loop.diagram)
    ApplySimulatorConfig(scenario.simulator, simulator)
    monitor = _RunMonitor(loop, duration, progress, stop_at_fov_exit)
    simulator.set_monitor(monitor)
    message = ""
    t0 = time.perf_counter()
    failed = False
    try:
        simulator.Initialize()
        simulator.AdvanceTo(duration)
    except Exception as err:  # a numerical failure inside a system: report, do not crash
        failed, message = True, f"{type(err).__name__}: {err}"
    wall = time.perf_counter() - t0
    context = simulator.get_context()
    logs = collect_logs(loop, context)
    integrator = simulator.get_integrator()
    run_info = {
        "wall_time_s": wall,
        "sim_time_s": context.get_time(),
        "integrator_steps": integrator.get_num_steps_taken(),
        "derivative_evaluations": integrator.get_num_derivative_evaluations(),
        "min_border_margin_px": monitor.min_margin,
        "fov_event": monitor.event,
        "desired_speed_scale_m": 1.0 if loop.planner.speed_limits else scenario.z1_star_true_m(),
    }
    if "limits" in loop.extras:
        run_info["joint_limits"] = loop.extras["limits"]
    run_info["features_lost_event"] = monitor.lost
    run_info["diverged_event"] = monitor.diverged
    metrics = compute_metrics(scenario, logs, run_info)
    if failed:
        status = "error"
    elif monitor.diverged is not None:
        status = "diverged"
        message = (f"the camera diverged: a target point {monitor.diverged['max_depth_m']:.2f} m away "
                   f"(> {scenario.divergence_depth_factor:g} × z1*) at t = {monitor.diverged['time_s']:.3f} s")
    elif monitor.lost is not None:
        status = "features_lost"
        message = (f"marker(s) {monitor.lost['missing_markers']} lost at t = {monitor.lost['time_s']:.3f} s "
                   f"({'; '.join(r for r in monitor.lost['reasons'] if r)}); the arm held for {scenario.camera.features_lost_hold_s} s")
    elif monitor.event is not None:
        status = "features_left_fov"
        message = f"target point(s) {monitor.event['points']} left the field of view at t = {monitor.event['time_s']:.3f} s"
    elif metrics["converged"]:
        status = "converged"
    else:
        status = "timeout"
        message = f"feature error {metrics['final_feature_error_px']:.3g} px after {duration} s"
    metrics["status"] = status
    metrics["message"] = message
    return RunResult(scenario=scenario, status=status, message=message, metrics=metrics, logs=logs, loop=loop)
