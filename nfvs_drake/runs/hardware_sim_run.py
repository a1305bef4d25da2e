"""``nfvs-drake hardware-sim``: a simulated iiwa and camera that speak only LCM, and its ground truth.

Two ways to run it:
- :class:`LockstepRobot`, in the controller's process on ``memq://``: the controller
  advances it one control period at a time (``run_hardware(peer=...)``), deterministic;
- :func:`serve_hardware_sim`, stand-alone at real time (``Simulator`` paced at rate 1):
  the robot (200 Hz status) in this process under ``SCHED_FIFO`` where permitted
  (runs/realtime_scheduling, the garbage collector quiet inside the loop), the camera in a
  child process (:func:`camera_process_main`: it draws — ``--camera synthetic``, about 1 ms
  — or renders — ``--camera rendered``, 20–30 ms — the target at the posture of the newest
  status, so a frame never delays a 5 ms status), until ``duration`` or SIGINT / SIGTERM.

The ground truth (true features, camera pose, point depths, joint state every
``TRUTH_PERIOD_S``, and every command received) is written to ``DIR`` every
``TRUTH_FLUSH_S`` of robot time, each write only the rows since the last
(``runs/truth_store.py``: a write's cost does not grow with the run), and as one
``DIR/truth.npz`` at the end, with ``DIR/truth.json`` saying how it ended, so a rehearsal can
be judged even when the simulator is killed.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import sys
import time
from pathlib import Path

from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from ..builders.hardware_sim import CAMERA_RIGS, build_hardware_sim
from ..scenarios import Scenario, dump_scenario, load_scenario, validate
from ..systems.lcm_messages import Rejected, check_status, drain
from .interruption import stop_signals
from .realtime_lag import RealTimeLag
from .realtime_scheduling import ROBOT_FIFO_PRIORITY, ROBOT_NICENESS, quiet_gc, scheduled
from .simulation import logs_of
from .truth_store import CommandLog, TruthStore, load_truth, write_info

TRUTH_FLUSH_S = 2.0  # s of robot time between truth writes (each the rows since the last: 1.3-1.8 ms, measured)
CAMERA_GIVES_UP_S = 1.0  # the camera process ends after this long without a new status (robot gone)


class LockstepRobot:
    """The hardware simulator in this process, advanced by the caller (the lockstep peer of
    :func:`~nfvs_drake.runs.hardware_run.run_hardware`). Rehearsed faults, in robot time:
    ``images_until`` — the camera stops publishing then (its frames go to a private channel
    and are forwarded until then); ``alive_until`` — the whole robot stops (no status, no
    image: the process died). ``after_step(robot)`` is called after every advance (tests
    inject messages with it)."""

    def __init__(self, scenario: Scenario, lcm, *, images_until: float | None = None,
                 alive_until: float | None = None, after_step=None):
        h = scenario.hardware
        private = f"{h.image_channel}_LOCKSTEP" if images_until is not None else None
        self.sim = build_hardware_sim(scenario, lcm, image_channel=private)
        self.simulator = Simulator(self.sim.diagram)
        self.simulator.Initialize()
        self._now = 0.0
        self.commands = CommandLog(lcm, h.command_channel, self.time)
        self.lcm, self.alive_until, self.after_step = lcm, alive_until, after_step
        if private is not None:
            lcm.Subscribe(private, lambda data: lcm.Publish(h.image_channel, data) if self.time() < images_until else None)

    def time(self) -> float:
        """The lockstep clock (s): the robot's time — which goes on after the robot died."""
        return self._now

    def advance_to(self, t: float) -> None:
        self._now = max(self._now, t)
        if self.alive_until is not None:
            t = min(t, self.alive_until)
        if t > self.simulator.get_context().get_time():
            self.simulator.AdvanceTo(t)
        if self.after_step is not None:
            self.after_step(self)

    def truth(self) -> dict:
        return {**truth_arrays(self.sim, self.simulator.get_context()), **self.commands.arrays()}


def truth_arrays(sim, context) -> dict:
    """The logged ground truth: ``t`` (N,) robot time, s, and (N, n) per signal."""
    return logs_of(sim.truth, context)


@dataclasses.dataclass
class HardwareSimResult:
    ended: str  # "duration" or "stopped"
    signal: str | None
    sim_time_s: float
    wall_time_s: float
    commands_received: int
    scheduling: str = ""  # what the robot's loop ran under (runs/realtime_scheduling)
    camera: str = ""  # the camera process's rig (CAMERA_RIGS)
    # RealTimeLag.summary(): statuses_late (status periods passed more than one period late),
    # how far it fell behind its real-time schedule, and when
    lag: dict = dataclasses.field(default_factory=dict)

    def info(self) -> dict:
        d = dataclasses.asdict(self)
        d.update(d.pop("lag"))
        d["realtime_factor"] = self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else None
        return d


def serve_hardware_sim(scenario: Scenario, *, lcm_url: str, out: Path, duration: float | None = None,
                       progress: bool = True, stop_images_at: float | None = None,
                       catch_signals: bool = True, camera: str = "synthetic") -> HardwareSimResult:
    """The stand-alone real-time hardware simulator of the module docstring; writes
    ``out/scenario.yaml`` (for the camera process), ``truth.npz`` and ``truth.json``.
    ``camera``: how the camera process makes its frames, a key of ``CAMERA_RIGS``
    (``synthetic``: drawn, about 1 ms a frame; ``rendered``: RgbdSensor, 20–30 ms); on
    ``memq://`` the camera is the robot diagram's own rendered one."""
    s = validate(scenario)
    out = Path(out)
    rig = camera
    if rig not in CAMERA_RIGS:
        raise ValueError(f"camera '{rig}': expected one of {', '.join(CAMERA_RIGS)}")
    lcm = DrakeLcm(lcm_url)
    in_process_camera = lcm_url.startswith("memq://")  # memq does not cross processes
    if in_process_camera and stop_images_at is not None:
        raise ValueError("stop_images_at needs the camera process: a bus other than memq://")
    sim = build_hardware_sim(s, lcm, camera=in_process_camera)
    simulator = Simulator(sim.diagram)
    simulator.set_target_realtime_rate(1.0)
    context = simulator.get_context()
    commands = CommandLog(lcm, s.hardware.command_channel, context.get_time)
    store = TruthStore(out, sim.truth, commands)
    camera = None
    if not in_process_camera:
        (out / "scenario.yaml").write_text(dump_scenario(s, header="The hardware simulator's scenario."))
        stop_event = multiprocessing.get_context("spawn").Event()
        camera = multiprocessing.get_context("spawn").Process(
            target=camera_process_main, args=(str(out / "scenario.yaml"), lcm_url, stop_event, stop_images_at,
                                              os.getpid(), rig), daemon=True, name="nfvs-camera")
        camera.start()
    t_wall = time.perf_counter()
    ended, signal_name = "duration", None
    lag = RealTimeLag(s.hardware.command_period_s)  # the robot's own lateness (its statuses' period)
    with stop_signals(catch_signals) as stop, scheduled(ROBOT_FIFO_PRIORITY, ROBOT_NICENESS) as policy, quiet_gc():
        if progress:
            print(f"hardware-sim: the robot's loop runs under {policy.describe()}", file=sys.stderr)
        def running_info(ctx) -> dict:  # truth.json while it runs
            return {"ended": "running", "sim_time_s": ctx.get_time(), "scheduling": policy.describe(), **lag.summary()}

        def monitor(ctx):
            if stop.requested:
                return EventStatus.ReachedTermination(sim.diagram, "stopped")
            closed = len(lag.episodes)
            lag.observe(time.perf_counter(), ctx.get_time())
            if len(lag.episodes) != closed:  # it has caught up after falling behind: say so now (rare)
                write_info(out, running_info(ctx))
            return EventStatus.Succeeded()
        simulator.set_monitor(monitor)
        simulator.Initialize()
        t = 0.0
        try:
            while duration is None or t < duration - 1e-9:
                t = t + TRUTH_FLUSH_S if duration is None else min(t + TRUTH_FLUSH_S, duration)
                simulator.AdvanceTo(t)
                if stop.requested:
                    break
                # Between two chunks of the loop: the rows since the last write (uncompressed, 1.3-1.8
                # ms whatever the run's length; rewriting the whole truth took 8-14 ms at 10-60 s and
                # grew with the run). No collection inside the loop: with the collector off, the young
                # generation keeps every surviving object (the logs), and collecting it paused the
                # robot 4 ms every 0.5 s, 20+ ms after 10 s (measured); the loop makes no cyclic
                # garbage to speak of (RSS, docs/hardware.md).
                store.flush(context, running_info(context))
                if progress:
                    print(f"[hardware-sim {s.name}] t = {context.get_time():7.2f} s  commands received "
                          f"{len(commands.t)}", file=sys.stderr, flush=True)
        except KeyboardInterrupt:
            pass
        if stop.requested:
            ended, signal_name = "stopped", stop.signal_name
    if camera is not None:
        stop_event.set()
        camera.join(timeout=3.0)
        if camera.is_alive():
            camera.terminate()
    result = HardwareSimResult(ended=ended, signal=signal_name, sim_time_s=context.get_time(),
                               wall_time_s=time.perf_counter() - t_wall, commands_received=len(commands.t),
                               scheduling=policy.describe(), camera=rig, lag=lag.summary())
    store.finish(context, result.info())
    return result


def camera_process_main(scenario_path: str, lcm_url: str, stop_event, stop_images_at: float | None,
                        parent_pid: int, camera: str = "rendered") -> None:
    """The camera of :func:`serve_hardware_sim`: every frame period, when a newer status has
    arrived, render the arm at its measured posture and publish the frame with the status's
    utime; ends on ``stop_event``, when the parent is gone, or after CAMERA_GIVES_UP_S
    without a new status; ``stop_images_at`` s of robot time after the controller's first
    command (a rehearsed camera fault; counted from the controller's start, not the robot's,
    so a controller slow to start on a loaded machine still sees the camera first) it stops
    publishing. ``camera`` names its rig in ``CAMERA_RIGS``; it runs at that rig's
    ``niceness``."""
    try:  # rendering may wait; the robot's 5 ms status and the controller must not
        if hasattr(os, "sched_setscheduler"):  # never the parent's real-time class
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        os.nice(CAMERA_RIGS[camera].niceness - os.nice(0))
    except OSError:
        pass
    os.environ.setdefault("LP_NUM_THREADS", "1")  # Mesa's llvmpipe: render on one core, not on all of them
    s = load_scenario(scenario_path)
    rig = CAMERA_RIGS[camera](s)
    lcm = DrakeLcm(lcm_url)
    latest: dict = {}

    def on_status(data: bytes) -> None:
        try:
            latest["status"] = check_status(bytes(data))
        except Rejected:
            pass
    lcm.Subscribe(s.hardware.status_channel, on_status)
    if stop_images_at is not None:
        def on_command(data: bytes) -> None:  # the robot time of the controller's first command
            if "fault_at" not in latest and "status" in latest:
                latest["fault_at"] = latest["status"].utime + int(round(1e6 * stop_images_at))
        lcm.Subscribe(s.hardware.command_channel, on_command)
    period = 1.0 / s.camera.frame_rate_hz
    next_frame, last_utime, last_new = time.monotonic(), None, time.monotonic()
    while not stop_event.is_set() and os.getppid() == parent_pid:
        drain(lcm, max(1, int(1e3 * min(period, max(0.0, next_frame - time.monotonic())))))
        now = time.monotonic()
        status = latest.get("status")
        if status is not None and status.utime != last_utime:
            last_new = now
        if now - last_new > CAMERA_GIVES_UP_S and last_utime is not None:
            return
        if now < next_frame or status is None or status.utime == last_utime:
            continue
        next_frame = max(next_frame + period, now - period)
        # DrakeLcm keeps the OLDEST waiting message of a channel (a queue of one): after a
        # render that one is a render old. The queue was just emptied, so the next status is
        # fresh: wait for it (at most two status periods) and render from it.
        lcm.HandleSubscriptions(int(2e3 * s.hardware.command_period_s) + 1)
        status = latest["status"]
        last_utime = status.utime
        if "fault_at" in latest and status.utime >= latest["fault_at"]:
            continue
        lcm.Publish(s.hardware.image_channel, rig.image_message(status.joint_position_measured, status.utime))


__all__ = ["CommandLog", "HardwareSimResult", "LockstepRobot", "camera_process_main", "load_truth",
           "serve_hardware_sim", "truth_arrays"]
