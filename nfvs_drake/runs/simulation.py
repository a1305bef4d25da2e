"""Run a scenario with Drake's Simulator: build the loop, monitor, simulate, classify,
compute the metrics."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from ..builders.fused_loop import FusedServoLoop, build_run_loop
from ..builders.iiwa_station import IiwaStation
from ..builders.loop import ServoLoop
from ..core.kernels import warm_up
from ..scenarios import Scenario
from ..systems import DetectorLog
from .event_times import feature_interpolant, refined_fov_exit_time
from .interruption import stop_signals
from .metrics import compute_metrics, fallback_metrics, realised_twist_key
from .monitor import RunMonitor
from .run_record import RunRecord
from .status import ConvergenceCheck, InterruptedEvent, RunEvents, RunStatus, classify_run


@dataclasses.dataclass
class RunResult:
    """Outcome of :func:`run`: status, metrics, the logged signals (name → (N, n) arrays,
    plus ``t``), the monitor's events, the loop (for its handles) and the detector's log."""

    scenario: Scenario
    status: RunStatus
    message: str
    metrics: dict
    logs: dict[str, np.ndarray]
    events: RunEvents
    loop: ServoLoop | FusedServoLoop | None = None  # FusedServoLoop for the free-flying NF loop (run's default)
    # The rendered camera's detector log at the end of the run (loss events, timing,
    # recorded frames), else None.
    detector_log: DetectorLog | None = None


def collect_logs(loop: ServoLoop | FusedServoLoop, context) -> dict[str, np.ndarray]:
    """Logged signals as arrays: ``t`` (N,) and one (N, n) array per signal."""
    return logs_of(loop.loggers, context)


def logs_of(loggers: dict, context) -> dict[str, np.ndarray]:
    """``t`` (N,) and one (N, n) array per entry of ``loggers`` (name → anything with ``FindLog``)."""
    logs = {}
    for name, sink in loggers.items():
        log = sink.FindLog(context)
        logs.setdefault("t", log.sample_times().copy())
        logs[name] = log.data().T.copy()
    return logs


def run(scenario: Scenario, *, duration: float | None = None, progress: bool = True, build=build_run_loop,
        meshcat=None, record_every: int = 0, stop_at_fov_exit: bool = True, catch_signals: bool = True) -> RunResult:
    """Build the scenario's loop, simulate it for ``duration`` s (default: the scenario's)
    and compute its metrics.

    Never raises for a failing run: the status (:class:`~nfvs_drake.runs.status.RunStatus`)
    says how it ended — ``converged``, ``features_left_fov``, ``features_lost`` (rendered
    camera), ``diverged``, ``workspace_exceeded``, ``self_occlusion``, ``planner_local_minimum``, ``timeout`` or
    ``interrupted`` or ``error`` (unexpected; with the message and the time).
    ``stop_at_fov_exit=False`` keeps simulating after a feature leaves the image (to measure
    how far it goes; the status still reports it). With ``catch_signals`` (in the main
    thread) Ctrl-C or SIGTERM ends the run at the current step as ``interrupted``, with its
    partial logs and metrics (``interruption.py``). Invalid scenarios raise
    :class:`~nfvs_drake.scenarios.ScenarioError` before simulating.
    """
    warm_up()  # compile (first run on a machine, with a note) or load the kernels, once per process
    kwargs = {}
    if meshcat is not None:
        kwargs["meshcat"] = meshcat
    if record_every:
        kwargs["record_every"] = record_every
    loop = build(scenario, **kwargs)
    duration = scenario.duration_s if duration is None else float(duration)
    simulator = Simulator(loop.diagram)
    ApplySimulatorConfig(scenario.simulator, simulator)
    # Witness functions (the controller's branch validity) are isolated to this accuracy.
    simulator.get_mutable_context().SetAccuracy(scenario.simulator.accuracy)
    t0 = time.perf_counter()
    with stop_signals(catch_signals) as stop:
        monitor = RunMonitor(loop, duration, progress, stop_at_fov_exit, stop)
        simulator.set_monitor(monitor)
        try:
            simulator.Initialize()
            simulator.AdvanceTo(duration)
        except KeyboardInterrupt:  # a second Ctrl-C, or one outside our handler
            monitor.events.interrupted = InterruptedEvent(time_s=simulator.get_context().get_time(),
                                                          signal=stop.signal_name or "SIGINT")
        except Exception as err:  # an unexpected failure inside a system: report, do not crash
            monitor.events.error = f"{type(err).__name__}: {err} (at t = {simulator.get_context().get_time():.3f} s)"
    wall = time.perf_counter() - t0
    context = simulator.get_context()
    logs = collect_logs(loop, context)
    integrator = simulator.get_integrator()
    events = monitor.events
    if events.fov_exit is not None:  # the step that detected it ended after the exit: find when
        interp = feature_interpolant(scenario.A(), logs, realised_twist_key(logs))
        if interp is not None:
            events.fov_exit.time_s = refined_fov_exit_time(interp, scenario.image_bounds, events.fov_exit.time_s)
    branch_log = loop.branch_log(context)
    record = RunRecord(
        wall_time_s=wall, sim_time_s=context.get_time(), integrator_steps=integrator.get_num_steps_taken(),
        derivative_evaluations=integrator.get_num_derivative_evaluations(), min_border_margin_px=monitor.min_margin,
        desired_speed_scale_m=1.0 if loop.planner.speed_limits else scenario.z1_star_true_m(),
        joint_limits=loop.station.limits if isinstance(loop.station, IiwaStation) else None, events=events,
        branch_switches=[dataclasses.asdict(e) for e in branch_log.switches] if branch_log else [])
    try:
        metrics = compute_metrics(scenario, logs, record)
    except Exception as err:  # e.g. no sample was logged before an error: keep what is known
        metrics = fallback_metrics(scenario, record)
        metrics["metrics_error"] = f"{type(err).__name__}: {err}"
        if events.error is None and events.interrupted is None:
            events.error = f"the metrics could not be computed: {metrics['metrics_error']}"
    status, message = classify_run(events, ConvergenceCheck(
        final_error_px=metrics["final_feature_error_px"], time_to_converge_s=metrics["time_to_converge_s"],
        threshold_px=scenario.convergence_threshold_px, min_border_margin_px=monitor.min_margin), duration)
    metrics["status"] = status.value
    metrics["message"] = message
    metrics["converged"] = status == RunStatus.CONVERGED
    detector = loop.detector
    return RunResult(scenario=scenario, status=status, message=message, metrics=metrics, logs=logs, events=events,
                     loop=loop, detector_log=detector.FindLog(context) if detector is not None else None)


__all__ = ["RunResult", "collect_logs", "logs_of", "run"]
