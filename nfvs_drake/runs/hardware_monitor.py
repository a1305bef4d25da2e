"""The simulator monitor of a hardware run: watchdog holds, lost features, signals, progress.

It never decides the status (``status.py`` does): it records the events and stops the
simulation when one is terminal —
- the commander holds because the status stopped → ``hardware_timeout``;
- the commander holds because the images stopped → ``features_lost``;
- the detector sees no valid target for ``camera.features_lost_hold_s`` (the arm holds
  meanwhile: the twist is zero) → ``features_lost``;
- SIGINT / SIGTERM → ``interrupted``.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from pydrake.systems.framework import EventStatus

from ..builders import ports
from ..builders.loop import ServoLoop
from ..systems.iiwa_position_commander import MODES, REASONS, CommanderMode, HoldReason
from ..systems.lcm_inbox import LINK
from .hardware_metrics import feature_error
from .interruption import StopRequest
from .status import FeaturesLostEvent, HardwareTimeoutEvent, InterruptedEvent, RunEvents


class HardwareMonitor:
    """Call with the root context after every step (``Simulator.set_monitor``)."""

    def __init__(self, loop: ServoLoop, duration: float, progress: bool, stop: StopRequest):
        self.loop, self.duration, self.progress, self.stop = loop, duration, progress, stop
        self.bus = loop.station.bus  # its clock, and the stop request as of its last drain (replayable)
        self.events = RunEvents()
        s = loop.scenario
        self.hold_s = s.camera.features_lost_hold_s
        self.status_timeout_s = loop.station.watchdogs.status_timeout_s
        self.image_timeout_s = loop.station.watchdogs.image_timeout_s
        d = loop.diagram
        self._mode, self._reason = d.GetOutputPort("hardware.mode"), d.GetOutputPort("hardware.hold_reason")
        self._link, self._valid = d.GetOutputPort("hardware.link"), d.GetOutputPort(ports.FEATURES_VALID)
        self._features, self._marker_valid = d.GetOutputPort(ports.FEATURES), d.GetOutputPort("camera.marker_valid")
        self.next_report = 0.0
        self.t_wall = time.perf_counter()
        self.min_margin = np.inf

    def _end(self, event):
        return EventStatus.ReachedTermination(self.loop.diagram, event.message())

    def __call__(self, root_context):
        t = root_context.get_time()
        ev = self.events
        if self.bus.stop_requested:
            self.loop.station.commander.request_hold(HoldReason.STOP_REQUESTED)
            ev.interrupted = InterruptedEvent(time_s=t, signal=self.stop.signal_name or "SIGINT")
            return self._end(ev.interrupted)
        if self.progress and t >= self.next_report:
            self._report(root_context, t)
        if MODES[int(self._mode.Eval(root_context)[0])] == CommanderMode.HOLDING:
            reason = REASONS[int(self._reason.Eval(root_context)[0])]
            link = self._link.Eval(root_context)
            if reason == HoldReason.STATUS_TIMEOUT:
                ev.hardware_timeout = HardwareTimeoutEvent(
                    time_s=t, channel=self.loop.scenario.hardware.status_channel,
                    status_age_s=float(link[LINK["latched_at"]] - link[LINK["status_received_at"]]),
                    timeout_s=self.status_timeout_s)
                return self._end(ev.hardware_timeout)
            if reason == HoldReason.IMAGE_TIMEOUT:
                age = float(self.bus.clock() - link[LINK["image_received_at"]])
                ev.features_lost = FeaturesLostEvent(
                    time_s=t, missing_markers=[0, 1, 2, 3],
                    reasons=[f"no image on {self.loop.scenario.hardware.image_channel} for {1e3 * age:.0f} ms "
                             f"(limit {1e3 * self.image_timeout_s:.0f} ms)"], hold_s=0.0)
                return self._end(ev.features_lost)
        if ev.features_lost is None and self._valid.Eval(root_context)[0] < 0.5:
            ok = self._marker_valid.Eval(root_context) > 0.5
            losses = self.loop.detector.FindLog(root_context).loss_events
            ev.features_lost = FeaturesLostEvent(time_s=t, missing_markers=np.flatnonzero(~ok).tolist(),
                                                 reasons=list(losses[-1].reasons) if losses else [],
                                                 hold_s=self.hold_s)
            if self.progress:
                print(f"[{self.loop.scenario.name}] the target is not detected at t = {t:.3f} s "
                      f"({ev.features_lost.reasons}); the arm holds", file=sys.stderr, flush=True)
        if ev.features_lost is not None and t >= ev.features_lost.time_s + self.hold_s:
            return self._end(ev.features_lost)
        return EventStatus.Succeeded()

    def _report(self, root_context, t: float) -> None:
        err = float(feature_error(self.loop.scenario, [self._features.Eval(root_context)])[0])
        counts = self.loop.station.inbox.counts()
        rejected = sum(n for c in counts.values() for k, n in c.items() if k != "accepted")
        mode = MODES[int(self._mode.Eval(root_context)[0])]
        print(f"[{self.loop.scenario.name} hardware] t = {t:6.2f} / {self.duration:.2f} s  wall "
              f"{time.perf_counter() - self.t_wall:6.1f} s  {mode}  measured error {err:7.2f} px  "
              f"commands {len(self.loop.station.publisher.record.published_at)}  rejected messages {rejected}",
              file=sys.stderr, flush=True)
        self.next_report += self.duration / 10.0


__all__ = ["HardwareMonitor"]
