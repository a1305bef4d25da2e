"""``run --hardware``: the servo controller against a robot and a camera over LCM.

1. **Wait** for the first status, for the camera to stream (STREAMING_FRAMES frames in a
   row, each within the image watchdog's limit of the previous) with the target detected
   in the newest, and for the driver's start guard (``hardware.start_guard_s`` after the first status);
   nothing is commanded meanwhile. No status within ``hardware.first_message_timeout_s`` →
   ``hardware_timeout``; no usable image → ``features_lost``.
2. **Servo** at real time (``Simulator`` paced at rate 1, the watchdogs on
   ``time.monotonic``), or in lockstep with a robot simulator in the same process
   (``peer``: the two advance one control period at a time; the watchdogs run on the
   robot's clock).
3. **Hold**: however the run ends (converged, a watchdog, SIGINT/SIGTERM, an error), a
   hold command at the last measured position goes out (armed only), then the results are
   computed from what was measured, joined with the simulator's ground truth when there is one.

Everything the controller reads from the bus, and the times it reads it at, goes through
the run's MessageBus (``systems/message_bus.py``): ``record`` writes it all to a standard
LCM log, and ``runs/hardware_replay.py`` re-runs the controller on such a log.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import sys
import time

import numpy as np
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorStatus

from ..builders import ports
from ..builders.hardware_station import HardwareInterface
from ..builders.loop import build_loop
from ..core.kernels import warm_up
from ..robot.joint_velocity import camera_jacobian
from ..scenarios import Scenario, dump_scenario, validate
from ..systems.lcm_log import LcmLogWriter
from ..systems.message_bus import MessageBus
from .hardware_metrics import HardwareRecord, hardware_metrics, join_truth
from .hardware_monitor import HardwareMonitor
from .interruption import StopRequest, stop_signals
from .realtime_scheduling import (
    CONTROLLER_FIFO_PRIORITY,
    CONTROLLER_NICENESS,
    collect_when_idle,
    quiet_gc,
    scheduled,
)
from .simulation import RunResult, collect_logs
from .status import ConvergenceCheck, FeaturesLostEvent, HardwareTimeoutEvent, InterruptedEvent, RunEvents, classify_run

STREAMING_FRAMES = 5  # the camera streams: this many frames in a row, each within the image watchdog's limit
HOLD_COMMANDS = 3  # hold commands sent at the end, one control period apart (UDP may drop one)
CLOCK_NAMES = {"real_time": "monotonic", "lockstep": "lockstep", "replay": "replay"}  # metrics' "clock"


def publishes(lcm_url: str, armed: bool) -> bool:
    """Whether commands go out: always on ``memq://`` (one process), elsewhere only with ``--arm``."""
    return armed or lcm_url.startswith("memq://")


def wait_for_first_messages(loop, context, bus, stop: StopRequest) -> object | None:
    """Step 1 of the module docstring; None when ready, else the event that ends the run."""
    s = loop.scenario
    inbox, h, limits = loop.station.inbox, s.hardware, loop.station.watchdogs
    valid = loop.diagram.GetOutputPort(ports.FEATURES_VALID)
    deadline = bus.clock() + limits.first_message_timeout_s
    images_tried, reasons, arrivals = 0, [], []
    while True:
        bus.pump()
        if bus.stop_requested:
            return InterruptedEvent(time_s=0.0, signal=stop.signal_name or "SIGINT")
        status, image = inbox.status, inbox.images
        if status.latest is not None and image.latest is not None and image.accepted != images_tried:
            images_tried = image.accepted
            arrivals = (arrivals + [image.latest.received_at])[-STREAMING_FRAMES:]
            inbox.latch(context)
            loop.detector.detect_now(context)
            if valid.Eval(context)[0] > 0.5:
                streaming = len(arrivals) == STREAMING_FRAMES and max(np.diff(arrivals)) <= limits.image_timeout_s
                if streaming and bus.clock() - status.first_received_at >= limits.start_guard_s:
                    return None
            else:  # the detection just run says why (the detector's log keeps it)
                reasons = [r for r in loop.detector.FindLog(context).last_reasons if r]
        if bus.clock() > deadline:
            break
    if inbox.status.latest is None:
        return HardwareTimeoutEvent(time_s=0.0, channel=h.status_channel, status_age_s=math.inf,
                                    timeout_s=limits.first_message_timeout_s)
    why = ([f"no image on {h.image_channel} within {limits.first_message_timeout_s:g} s"
            + (f" ({inbox.images.last_rejection})" if inbox.images.last_rejection else "")]
           if inbox.images.latest is None else [f"the target is not detected in the camera's images: {reasons}"])
    return FeaturesLostEvent(time_s=0.0, missing_markers=[0, 1, 2, 3], reasons=why, hold_s=0.0)


RESYNC_TIMEOUT_S = 1.0  # at most this long waiting for fresh messages before the first tick


def _resync(loop, bus) -> None:
    """Real time, between the simulator's initialisation (the plan's set-up, ~0.1 s) and the
    first tick: poll the bus until the newest status is within one control period and the
    newest image within one frame period of now (at most RESYNC_TIMEOUT_S), so the first
    tick's watchdogs judge the link, not the start-up's own pause."""
    s = loop.scenario
    inbox = loop.station.inbox
    frame = 1.0 / s.camera.frame_rate_hz
    deadline = bus.clock() + RESYNC_TIMEOUT_S
    while bus.clock() < deadline:
        bus.pump()
        now = bus.clock()
        status, image = inbox.status.latest, inbox.images.latest
        if status is not None and image is not None and now - status.received_at <= bus.period \
                and now - image.received_at <= frame:
            return


def run_hardware(scenario: Scenario, *, lcm=None, lcm_url: str | None = None, armed: bool = False, peer=None,
                 duration: float | None = None, progress: bool = True, catch_signals: bool = True,
                 truth=None, record: str | None = None, bus=None, fused_servo: bool = True) -> RunResult:
    """The run of the module docstring. ``lcm``: a DrakeLcm (else one on ``lcm_url``,
    default ``hardware.lcm_url``); ``peer``: a lockstep robot simulator (``time()``,
    ``advance_to(t)``, ``truth()``), sharing ``lcm``; ``truth``: a callable giving the
    simulator's ground truth (dict of arrays) at the end, for a hardware-sim in another
    process; ``record``: write every message received and sent, with its times, to this LCM
    log file; ``bus``: a ready bus instead of ``lcm`` (a replay's,
    ``runs/hardware_replay.py``); ``fused_servo``: False for the modular servo diagram
    (``build_loop``'s; the same commands). Never raises for a failing run: the status says how it ended."""
    s = validate(scenario)
    url = lcm_url or s.hardware.lcm_url
    sends = publishes(url, armed)
    h = s.hardware.command_period_s
    duration = s.duration_s if duration is None else float(duration)
    if bus is None:
        lcm = lcm if lcm is not None else DrakeLcm(url)
        bus = MessageBus(lcm, period_s=h, peer=peer, recorder=LcmLogWriter(record) if record else None)
        bus.begin_record({"scenario_yaml": dump_scenario(s), "duration_s": duration, "armed": sends,
                          "lcm_url": url, "control_period_s": h})
    warm_up()
    real_time = bus.kind == "real_time"  # a replay follows the recorded run's path, unpaced
    follows_real_time = bus.follows == "real_time"
    loop = build_loop(s, hardware=HardwareInterface(bus=bus, armed=sends), fused_servo=fused_servo)
    simulator = Simulator(loop.diagram)
    ApplySimulatorConfig(s.simulator, simulator)
    if real_time:
        simulator.set_target_realtime_rate(1.0)
    context = simulator.get_mutable_context()
    t0 = time.perf_counter()
    events = RunEvents()
    cpu = None  # the servo loop's CPU time per wall second (1 = one core)
    with stop_signals(catch_signals) as stop, _real_time(real_time, progress) as policy:
        bus.watch(stop)
        monitor = HardwareMonitor(loop, duration, progress, stop)
        try:
            first = wait_for_first_messages(loop, context, bus, stop)
            if first is not None:
                _note_event(events, first)
            else:
                events = monitor.events
                simulator.set_monitor(monitor)
                # Real time: the full collection of quiet_gc (~0.1 s) and the initialisation (the
                # plan's set-up) come first; then fresh messages, and the pacing starts from now.
                with quiet_gc() if real_time else contextlib.nullcontext():
                    simulator.Initialize()
                    if follows_real_time:
                        _resync(loop, bus)
                    if real_time:
                        simulator.ResetStatistics()  # Drake's real-time pacing restarts here (no catch-up burst)
                        loop.station.publisher.set_pacing(time.monotonic() - context.get_time(), collect_when_idle)
                    cpu0, wall0 = time.process_time(), time.perf_counter()
                    _advance(simulator, bus, duration, context)
                cpu = (time.process_time() - cpu0) / max(time.perf_counter() - wall0, 1e-9)
        except KeyboardInterrupt:
            events.interrupted = InterruptedEvent(time_s=context.get_time(), signal=stop.signal_name or "SIGINT")
        except Exception as err:  # an unexpected failure inside a system: report, hold, do not crash
            events.error = f"{type(err).__name__}: {err} (at t = {context.get_time():.3f} s)"
        finally:
            try:
                _hold(loop, bus)
            finally:
                bus.end_record()
    peer = bus.peer
    result = _result(s, loop, simulator, events, bus, url, sends, time.perf_counter() - t0, duration,
                     peer.truth() if peer is not None else (truth() if truth is not None else None))
    result.metrics["loop_cpu_fraction"] = cpu
    result.metrics["scheduling"] = policy.as_dict() if policy is not None else None
    if record:
        result.metrics["record"] = {"path": str(record), "events": bus.recorder.events}
    return result


@contextlib.contextmanager
def _real_time(real_time: bool, progress: bool):
    """The controller's scheduling (runs/realtime_scheduling) for a real-time run, said on
    stderr; nothing in lockstep (yields None)."""
    if not real_time:
        yield None
        return
    with scheduled(CONTROLLER_FIFO_PRIORITY, CONTROLLER_NICENESS) as policy:
        if progress:
            print(f"run --hardware: the control loop runs under {policy.describe()}", file=sys.stderr)
        yield policy


def _note_event(events: RunEvents, event) -> None:
    name = {HardwareTimeoutEvent: "hardware_timeout", FeaturesLostEvent: "features_lost",
            InterruptedEvent: "interrupted"}[type(event)]
    setattr(events, name, event)


def _advance(simulator, bus, duration: float, context) -> None:
    peer = bus.peer
    if peer is None:
        simulator.AdvanceTo(duration)
        return
    offset = peer.time() - context.get_time()
    k = 0
    while context.get_time() < duration - 1e-9:
        k += 1
        t_next = min(k * bus.period, duration)
        peer.advance_to(offset + t_next)
        status = simulator.AdvanceTo(t_next)
        if status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition:
            return


def _hold(loop, bus) -> None:
    """Hold commands at the last measured position (nothing when no status ever came)."""
    latest = loop.station.inbox.status.latest
    if latest is None:
        return
    for _ in range(HOLD_COMMANDS):
        loop.station.publisher.publish_hold(latest.message.joint_position_measured, latest.utime)
        try:
            bus.pump()
        except Exception:  # the bus may be gone; the hold was sent
            return


def realised_twist(station, joint_state) -> np.ndarray:
    """The camera twist the arm realised (N, 6: v m/s, ω rad/s in the camera frame): J(q) q̇
    of the measured joint states (the status's positions and velocity estimates)."""
    plant = station.control_plant
    context = plant.CreateDefaultContext()
    return np.array([camera_jacobian(plant, context, station.camera_frame, x[:7]) @ x[7:14] for x in joint_state])


def event_dicts(events: RunEvents) -> dict:
    """The events that happened, as JSON-safe dicts (a non-finite number becomes None)."""
    out = {}
    for f in dataclasses.fields(events):
        value = getattr(events, f.name)
        if value is None:
            continue
        if dataclasses.is_dataclass(value):
            value = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                     for k, v in dataclasses.asdict(value).items()}
        out[f.name] = value
    return out


def _result(s, loop, simulator, events, bus, url, sends, wall, duration, truth) -> RunResult:
    context = simulator.get_context()
    logs = collect_logs(loop, context) if loop.loggers else {}
    if truth is not None and len(logs.get("t", [])):
        logs["true_features"] = join_truth(logs, truth)
    st = loop.station
    record = HardwareRecord(
        wall_time_s=wall, sim_time_s=context.get_time(), lcm_url=url, armed=sends,
        command_times_s=list(st.publisher.record.published_at), latencies_s=list(st.latency.latencies_s),
        message_counts=st.inbox.counts(), commands_withheld=st.publisher.record.withheld,
        hold_commands=len(st.publisher.record.hold_at),
        clamped=int(loop.diagram.GetOutputPort("hardware.clamped").Eval(context)[0]),
        control_period_s=s.hardware.command_period_s, clock=CLOCK_NAMES[bus.kind], stalls=list(st.inbox.stalls))
    metrics = hardware_metrics(s, logs, record)
    metrics["events"] = event_dicts(events)
    branch_log = loop.branch_log(context)  # the re-plans, as a simulated run's metrics give them
    metrics["branch_switches"] = [dataclasses.asdict(e) for e in branch_log.switches] if branch_log else []
    status, message = classify_run(events, ConvergenceCheck(
        final_error_px=metrics["final_feature_error_px"], time_to_converge_s=metrics["time_to_converge_s"],
        threshold_px=s.convergence_threshold_px, min_border_margin_px=1.0), duration)
    metrics.update(status=status.value, message=message, converged=status.value == "converged")
    if len(logs.get("t", [])):  # the figures' "features": the truth when known, else what was measured
        logs["features"] = logs["true_features"] if "true_features" in logs else logs["measured_features"]
        logs["realised_camera_twist"] = realised_twist(st, logs["joint_state"])
    return RunResult(scenario=s, status=status, message=message, metrics=metrics, logs=logs, events=events, loop=loop,
                     detector_log=loop.detector.FindLog(context))


__all__ = ["event_dicts", "publishes", "run_hardware", "wait_for_first_messages"]
