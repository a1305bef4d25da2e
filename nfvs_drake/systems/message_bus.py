"""The controller's side of the LCM bus: drains, the tick clock, and the record of a run.

The hardware controller is a function of the messages it received and of the times it read
them. To make that exact (and a run replayable, ``runs/hardware_replay.py``), everything it
reads from the bus goes through a :class:`MessageBus`:

- :meth:`MessageBus.drain` handles the waiting messages, then reads the clock **once**; that
  time stamps every message of the drain and is what :meth:`MessageBus.clock` returns until
  the next drain — the inbox's latch, the commander's watchdogs and its Δt all read it, so
  no computation time leaks into a command;
- :meth:`MessageBus.publish` sends a command and returns its send time (the live clock: the
  command period's figures are real);
- with a recorder (``run --hardware --record FILE.lcmlog``), each drain writes a marker
  (``DRAIN_CHANNEL``: an ``lcmt_scope`` whose values are the exact drain time, s, whether a
  stop was requested, and how many messages follow) followed by the messages it handled,
  stamped with the drain time; each command sent is written with its send time. The first event
  (``RUN_CHANNEL``, JSON) says what ran: the scenario, the clock, the duration.

Live, the clock is ``time.monotonic`` (a robot at real time) or the lockstep robot's time
(``peer``); a replay's bus (:class:`~nfvs_drake.runs.hardware_replay.ReplayBus`) has the
same methods over a recorded log.
"""

from __future__ import annotations

import json
import time

from drake import lcmt_scope

from .lcm_messages import drain

RUN_CHANNEL = "NFVS_RUN"  # the record's first event: JSON of what ran
DRAIN_CHANNEL = "NFVS_DRAIN"  # one lcmt_scope per drain: value = [drain time s, stop requested 0/1, messages]
RECORD_FORMAT = 1
FLUSH_EVERY_S = 0.5  # the record is flushed to its file at most this long apart (a kill keeps the rest)


def drain_marker(now: float, stop: bool, messages: int) -> bytes:
    """The ``DRAIN_CHANNEL`` event of a drain at ``now`` (s) that handled ``messages``."""
    msg = lcmt_scope()
    msg.utime, msg.size = int(round(now * 1e6)), 3
    msg.value = [float(now), 1.0 if stop else 0.0, float(messages)]
    return msg.encode()


def read_drain_marker(data: bytes) -> tuple[float, bool, int]:
    """(drain time s, stop requested, messages that follow) of a ``DRAIN_CHANNEL`` event."""
    msg = lcmt_scope.decode(data)
    if msg.size != 3:
        raise ValueError(f"a {DRAIN_CHANNEL} event of {msg.size} values (3 expected)")
    return float(msg.value[0]), msg.value[1] > 0.5, int(msg.value[2])


class MessageBus:
    """The live bus of the module docstring on ``lcm`` (a DrakeLcm). ``kind``: ``real_time``
    (clock ``time.monotonic``) or ``lockstep`` (``peer``'s clock, advanced one ``period_s`` per
    :meth:`pump`); ``recorder``: an :class:`~nfvs_drake.systems.lcm_log.LcmLogWriter` or None."""

    def __init__(self, lcm, *, period_s: float, peer=None, recorder=None):
        self.lcm, self.peer, self.period, self.recorder = lcm, peer, float(period_s), recorder
        self.kind = "lockstep" if peer is not None else "real_time"
        self.follows = self.kind  # the path the run takes (a replay's bus follows its recorded run's)
        self._source = peer.time if peer is not None else time.monotonic
        self.now = self._source()
        self.stop_requested = False
        self._stop = None
        # (channel, bytes) handled by LCM, waiting for the drain's time. The LCM subscriptions hold
        # only this list (no reference back to the bus: no cycle through the C++ DrakeLcm).
        self._pending: list[tuple[str, bytes]] = []
        self._handlers: dict[str, object] = {}
        self._flushed_at = self.now

    # -- what the controller uses ------------------------------------------------------
    def clock(self) -> float:
        """The time of the last drain (s of the bus's clock)."""
        return self.now

    def subscribe(self, channel: str, handler) -> None:
        """``handler(data)`` for each message on ``channel``, called from :meth:`drain`."""
        if channel in self._handlers:
            raise ValueError(f"channel {channel} is already subscribed on this bus")
        self._handlers[channel] = handler
        pending = self._pending
        self.lcm.Subscribe(channel, lambda data, c=channel: pending.append((c, bytes(data))))

    def drain(self, timeout_ms: int = 0) -> int:
        """Handle the waiting messages (``timeout_ms`` > 0: wait that long for the first), stamp
        them with one clock reading, hand them to their handlers; returns how many."""
        drain(self.lcm, timeout_ms)
        self.now = self._source()
        self.stop_requested = bool(self._stop is not None and self._stop.requested)
        pending = list(self._pending)
        self._pending.clear()
        if self.recorder is not None:
            self.recorder.write(DRAIN_CHANNEL, drain_marker(self.now, self.stop_requested, len(pending)), self.now)
            for channel, data in pending:
                self.recorder.write(channel, data, self.now)
            if self.now - self._flushed_at >= FLUSH_EVERY_S:
                self.recorder.flush()
                self._flushed_at = self.now
        for channel, data in pending:
            self._handlers[channel](data)
        return len(pending)

    def collect(self, timeout_ms: int = 0) -> None:
        """Take the waiting messages off the socket (``timeout_ms`` > 0: wait that long for the
        first) and keep them for the next :meth:`drain`, which stamps and hands them over. Called
        in a tick's idle time: DrakeLcm on udpm keeps one waiting message per channel and drops
        the later ones, so a status that arrives mid-period must be taken before the next comes."""
        drain(self.lcm, timeout_ms)

    def publish(self, channel: str, data: bytes) -> float:
        """Send ``data`` on ``channel``; returns the send time (the live clock, s)."""
        self.lcm.Publish(channel, data)
        sent = self._source()
        if self.recorder is not None:
            self.recorder.write(channel, data, sent)
        return sent

    def pump(self) -> None:
        """One control period of waiting outside the simulation: the lockstep peer advances a
        period, or the bus is polled for up to a period."""
        if self.peer is not None:
            self.peer.advance_to(self.peer.time() + self.period)
            self.drain()
        else:
            self.drain(max(1, int(round(self.period * 1e3))))

    # -- the run around it -------------------------------------------------------------
    def watch(self, stop) -> None:
        """Sample ``stop.requested`` (a StopRequest) at every drain (``stop_requested``)."""
        self._stop = stop

    def begin_record(self, info: dict) -> None:
        """The record's first event: ``info`` (JSON-safe) with the bus's kind and the format."""
        if self.recorder is not None:
            payload = {"format": RECORD_FORMAT, "clock": self.kind, **info}
            self.recorder.write(RUN_CHANNEL, json.dumps(payload).encode(), self.now)

    def end_record(self) -> None:
        if self.recorder is not None:
            self.recorder.close()


__all__ = ["DRAIN_CHANNEL", "MessageBus", "RUN_CHANNEL", "drain_marker", "read_drain_marker"]
