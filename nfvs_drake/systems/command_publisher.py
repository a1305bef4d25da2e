"""CommandPublisher: sends the iiwa command each control period — only when armed and allowed."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from drake import lcmt_iiwa_command
from pydrake.systems.framework import LeafSystem
from pydrake.systems.lcm import _Serializer_


@dataclasses.dataclass
class CommandRecord:
    """What was sent (or, not armed, would have been): clock times, s, and the positions."""

    published_at: list[float] = dataclasses.field(default_factory=list)  # the loop's commands
    positions: list[tuple] = dataclasses.field(default_factory=list)
    hold_at: list[float] = dataclasses.field(default_factory=list)  # hold commands sent after the loop ended
    hold_positions: list[tuple] = dataclasses.field(default_factory=list)
    withheld: int = 0  # commands computed but not sent (not armed)


class CommandPublisher(LeafSystem):
    """A periodic publish event every ``period_s`` serialises the ``lcmt_iiwa_command`` input
    (from Drake's IiwaCommandSender) — the command computed in the previous period, since a
    publish event at t runs before the updates at t — and publishes it on ``channel`` when the ``publish``
    input is 1 and the publisher is ``armed``; disarmed, it counts the commands it withholds.
    :meth:`publish_hold` sends a hold command (a given position) outside the simulation —
    after the loop ended, or on SIGINT/SIGTERM. Each send is recorded with ``clock()``
    (:attr:`record`) and passed to ``on_publish(time, positions)``.

    Ports: inputs ``lcmt_iiwa_command`` (abstract, C++ type), ``publish`` (1).
    """

    def __init__(self, lcm, channel: str, period_s: float, *, armed: bool, clock, on_publish=None):
        super().__init__()
        self.wall_origin: float | None = None  # set_pacing(): send each command at wall time origin + t
        self.on_idle = None
        self.lcm, self.channel, self.armed, self.clock, self.on_publish = lcm, channel, bool(armed), clock, on_publish
        self._serializer = _Serializer_[lcmt_iiwa_command]()
        self._command = self.DeclareAbstractInputPort("lcmt_iiwa_command", self._serializer.CreateDefaultValue())
        self._publish = self.DeclareVectorInputPort("publish", 1)
        self.record = CommandRecord()
        self.DeclarePeriodicPublishEvent(period_s, 0.0, self._on_period)

    def set_pacing(self, wall_origin: float | None, on_idle=None) -> None:
        """Real time: hold each command until ``time.monotonic()`` reaches ``wall_origin`` + its
        simulated time, so commands leave at the control period's wall ticks rather than when
        the computation of the period happens to finish (Drake's real-time pacing only keeps
        the simulation from running ahead on average). None: send at once (lockstep).
        ``on_idle(idle_s)`` is called first with the idle time left before the tick (the
        loop's garbage collection runs there, outside the tick's computation)."""
        self.wall_origin, self.on_idle = wall_origin, on_idle

    def _on_period(self, context):
        if self.wall_origin is not None:
            tick = self.wall_origin + context.get_time()
            if self.on_idle is not None:
                self.on_idle(tick - time.monotonic())
            wait = tick - time.monotonic()
            if wait > 0:
                time.sleep(wait)
        if self._publish.Eval(context)[0] < 0.5:
            return
        if not self.armed:
            self.record.withheld += 1
            return
        data = self._serializer.Serialize(self._command.EvalAbstract(context))
        self._send(bytes(data), tuple(lcmt_iiwa_command.decode(bytes(data)).joint_position))

    def publish_hold(self, q, utime: int) -> bool:
        """Send a position-hold command at ``q`` (7, rad); False when not armed (nothing sent)."""
        if not self.armed:
            return False
        msg = lcmt_iiwa_command()
        msg.utime, msg.num_joints = int(utime), 7
        msg.joint_position = [float(v) for v in np.asarray(q, dtype=float).reshape(7)]
        msg.num_torques, msg.joint_torque = 0, []
        self._send(msg.encode(), tuple(msg.joint_position), hold=True)
        return True

    def _send(self, data: bytes, positions: tuple, hold: bool = False) -> None:
        self.lcm.Publish(self.channel, data)
        now = self.clock()
        (self.record.hold_at if hold else self.record.published_at).append(now)
        (self.record.hold_positions if hold else self.record.positions).append(positions)
        if self.on_publish is not None and not hold:
            self.on_publish(now, positions)


__all__ = ["CommandPublisher", "CommandRecord"]
