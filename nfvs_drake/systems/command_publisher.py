"""CommandPublisher: sends the iiwa command each control period — only when armed and allowed."""

from __future__ import annotations

import dataclasses
import struct
import time

import numpy as np
from drake import lcmt_iiwa_command
from pydrake.systems.framework import LeafSystem


@dataclasses.dataclass
class CommandRecord:
    """What was sent (or, not armed, would have been): clock times, s, and the positions."""

    published_at: list[float] = dataclasses.field(default_factory=list)  # the loop's commands
    positions: list[tuple] = dataclasses.field(default_factory=list)
    hold_at: list[float] = dataclasses.field(default_factory=list)  # hold commands sent after the loop ended
    hold_positions: list[tuple] = dataclasses.field(default_factory=list)
    withheld: int = 0  # commands computed but not sent (not armed)


# An lcmt_iiwa_command of 7 positions and no torques, as its generated encode() writes it: the
# type's fingerprint, utime (int64), num_joints (int32), the positions (7 doubles), num_torques
# (int32), all big-endian — one precompiled pack instead of the generated code's five.
_POSITION_COMMAND = struct.Struct(">8sqi7di")
_FINGERPRINT = lcmt_iiwa_command._get_packed_fingerprint()


def position_command(utime: int, q) -> bytes:
    """The encoded ``lcmt_iiwa_command`` of a position-only command (no torques) at ``q``
    (7, rad), as Drake's ``IiwaCommandSender(7, kPositionOnly)`` writes it: the bytes of
    ``lcmt_iiwa_command.encode()`` (tests/systems check them against it)."""
    return _POSITION_COMMAND.pack(_FINGERPRINT, int(utime), 7, *map(float, q), 0)


class CommandPublisher(LeafSystem):
    """A periodic publish event every ``period_s`` encodes the ``position`` input (7, rad: the
    commander's command, computed in the previous period, since a publish event at t runs
    before the updates at t) as an ``lcmt_iiwa_command`` stamped with the event's time
    (utime = ⌊t · 10⁶⌋ µs, exactly as Drake's IiwaCommandSender) and sends it on ``channel``
    over ``bus`` when the ``publish`` input is 1 and the publisher is ``armed``; disarmed, it
    counts the commands it withholds. :meth:`publish_hold` sends a hold command (a given
    position) outside the simulation — after the loop ended, or on SIGINT/SIGTERM. Each send
    is recorded with the bus's send time (:attr:`record`) and passed to
    ``on_publish(time, positions)``.

    Ports: inputs ``position`` (7, rad), ``publish`` (1).
    """

    def __init__(self, bus, channel: str, period_s: float, *, armed: bool, on_publish=None):
        super().__init__()
        self.wall_origin: float | None = None  # set_pacing(): send each command at wall time origin + t
        self.on_idle = None
        self.bus, self.channel, self.armed, self.on_publish = bus, channel, bool(armed), on_publish
        self._position = self.DeclareVectorInputPort("position", 7)
        self._publish = self.DeclareVectorInputPort("publish", 1)
        self.record = CommandRecord()
        self.DeclarePeriodicPublishEvent(period_s, 0.0, self._on_period)

    def set_pacing(self, wall_origin: float | None, on_idle=None) -> None:
        """Real time: hold each command until ``time.monotonic()`` reaches ``wall_origin`` + its
        simulated time, so commands leave at the control period's wall ticks rather than when
        the computation of the period happens to finish (Drake's real-time pacing only keeps
        the simulation from running ahead on average). None: send at once (lockstep).
        ``on_idle(idle_s)`` is called first with the idle time left before the tick (the
        loop's garbage collection runs there, outside the tick's computation); the rest of the
        wait takes arriving messages off the socket (``bus.collect``) rather than sleeping."""
        self.wall_origin, self.on_idle = wall_origin, on_idle

    def _on_period(self, context):
        if self.wall_origin is not None:
            tick = self.wall_origin + context.get_time()
            if self.on_idle is not None:
                self.on_idle(tick - time.monotonic())
            wait = tick - time.monotonic()
            while wait > 1e-3:  # whole ms: poll the socket (returns at the first message)
                self.bus.collect(int(wait * 1e3))
                wait = tick - time.monotonic()
            if wait > 0:
                time.sleep(wait)
        if self._publish.Eval(context)[0] < 0.5:
            return
        if not self.armed:
            self.record.withheld += 1
            return
        q = tuple(self._position.Eval(context).tolist())  # Python floats, the same values
        self._send(position_command(int(context.get_time() * 1e6), q), q)

    def publish_hold(self, q, utime: int) -> bool:
        """Send a position-hold command at ``q`` (7, rad); False when not armed (nothing sent)."""
        if not self.armed:
            return False
        q = tuple(float(v) for v in np.asarray(q, dtype=float).reshape(7))
        self._send(position_command(utime, q), q, hold=True)
        return True

    def _send(self, data: bytes, positions: tuple, hold: bool = False) -> None:
        now = self.bus.publish(self.channel, data)
        (self.record.hold_at if hold else self.record.published_at).append(now)
        (self.record.hold_positions if hold else self.record.positions).append(positions)
        if self.on_publish is not None and not hold:
            self.on_publish(now, positions)


__all__ = ["CommandPublisher", "CommandRecord", "position_command"]
