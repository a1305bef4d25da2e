"""LcmInbox: the newest checked LCM status and image, latched once per control period."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from drake import lcmt_image_array
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.lcm import _Serializer_

from .lcm_messages import CheckedChannel, check_image_array, check_status

# Rows of the ``link`` output.
LINK_FIELDS = ("latched_at", "status_utime_s", "status_received_at", "status_count", "image_utime_s",
               "image_received_at", "image_count", "first_status_at")
LINK = {name: i for i, name in enumerate(LINK_FIELDS)}
NUM_JOINTS = 7
STALL_PERIODS = 2.0  # a latch more than this many periods after the bus's last drain: this process was paused


class Pause(NamedTuple):
    """A latch that came more than ``STALL_PERIODS`` periods after the bus's previous drain:
    ``at_s`` the late latch's time (s of the run, the diagram's time), ``gap_s`` the pause (s
    of the bus's clock), ``looked_again`` whether no status was waiting, so that the latch gave
    the robot ``look_again_s`` to answer."""

    at_s: float
    gap_s: float
    looked_again: bool


class LcmInbox(LeafSystem):
    """Drains the bus every ``period_s`` (every waiting message) and latches the newest
    accepted ``lcmt_iiwa_status`` (channel ``status_channel``) and ``lcmt_image_array``
    (``image_channel``) that :class:`~nfvs_drake.systems.lcm_messages.CheckedChannel`
    accepted; every other message is counted and dropped.

    ``bus`` is the run's :class:`~nfvs_drake.systems.message_bus.MessageBus` (or a replay's):
    its drain stamps the messages with one clock reading — ``time.monotonic`` against a
    robot at real time, the robot simulator's time in lockstep — and that reading is the
    latch time. A status is decoded once, when it arrives (the check decodes it); its joint
    values are copied into the state at the latch. A latch more than ``STALL_PERIODS`` periods
    after the bus's previous drain (this process was paused) that finds no new status waiting first
    waits up to ``look_again_s`` (the station passes the status watchdog's limit, 15 ms by
    default; default one period) for one, so that the watchdog does not read a pause of the
    whole machine as the robot's silence: the robot too gets the watchdog's time, counted while
    this process runs; a robot that is really silent is still caught, that much later
    (:attr:`stalls` lists every pause, as :class:`Pause`, whether a status was waiting or not).

    Ports:
      outputs ``iiwa_state`` (14: q rad, q̇ rad/s — the status's ``joint_position_measured``
      and ``joint_velocity_estimated``, as Drake's IiwaStatusReceiver gives them; zeros before
      the first), ``position_measured`` (7, rad), ``torque_commanded`` (7, N·m: the driver's
      ``joint_torque_commanded``), ``image_array`` (lcmt_image_array, for
      LcmImageArrayToImages), ``frame_stamp`` (1, s: the latched image's header utime, −1
      before the first), ``capture_age`` (1, s: that image's age at the latch on the robot's
      clock — the newest status's utime plus its age — minus its utime; 0 before both) and
      ``link`` (8, s / counts: ``LINK_FIELDS`` — the clock at the latch, the status utime and
      arrival time, accepted statuses, the image utime and arrival time, accepted images,
      the first status's arrival; −1 where none yet).
    State: discrete ``iiwa_state`` (14), ``torque_commanded`` (7) and ``link`` (8), the abstract
    image message, all updated by the periodic unrestricted update; ``position_measured``,
    ``frame_stamp`` and ``capture_age`` are computed from them.
    """

    def __init__(self, bus, status_channel: str, image_channel: str, width: int, height: int, max_image_bytes: int,
                 period_s: float, on_status=None, look_again_s: float | None = None):
        super().__init__()
        self.bus, self.clock, self.period = bus, bus.clock, float(period_s)
        self.stalls: list[Pause] = []  # the latches that came late: this process was paused (see _latch)
        self.look_again_s = float(period_s if look_again_s is None else look_again_s)
        self.status = CheckedChannel(bus, status_channel, check_status, lambda m: m.utime, on_status)
        self.images = CheckedChannel(bus, image_channel,
                                     lambda b: check_image_array(b, width, height, max_image_bytes),
                                     lambda m: m.header.utime)
        self._image_serializer = _Serializer_[lcmt_image_array]()
        self._image_index = self.DeclareAbstractState(self._image_serializer.CreateDefaultValue())
        n = NUM_JOINTS
        self._groups = {name: self.DeclareDiscreteState(BasicVector(np.asarray(value, dtype=float)))
                        for name, value in [("iiwa_state", np.zeros(2 * n)), ("torque_commanded", np.zeros(n))]}
        initial = np.full(len(LINK_FIELDS), -1.0)
        initial[[LINK["status_count"], LINK["image_count"]]] = 0.0
        self._link_index = self.DeclareDiscreteState(BasicVector(initial))
        self.DeclarePeriodicUnrestrictedUpdateEvent(self.period, 0.0, self._latch)
        for name, index in self._groups.items():
            self.DeclareStateOutputPort(name, index)
        self.DeclareStateOutputPort("image_array", self._image_index)
        self.DeclareStateOutputPort("link", self._link_index)
        xd = {self.xd_ticket()}
        self.DeclareVectorOutputPort("position_measured", n, lambda c, o: o.SetFromVector(
            c.get_discrete_state(self._groups["iiwa_state"]).value()[:n]), prerequisites_of_calc=xd)
        self.DeclareVectorOutputPort("frame_stamp", 1, self._calc_stamp, prerequisites_of_calc=xd)
        self.DeclareVectorOutputPort("capture_age", 1, self._calc_age, prerequisites_of_calc=xd)

    def _calc_stamp(self, context, output):
        output.SetFromVector([context.get_discrete_state(self._link_index).value()[LINK["image_utime_s"]]])

    def _calc_age(self, context, output):
        # the image's age at the latch on the robot's clock: the newest status's utime plus its age
        link = context.get_discrete_state(self._link_index).value()
        robot_now = link[LINK["status_utime_s"]] + link[LINK["latched_at"]] - link[LINK["status_received_at"]]
        known = link[LINK["image_count"]] > 0 and link[LINK["status_count"]] > 0
        output.SetFromVector([robot_now - link[LINK["image_utime_s"]] if known else 0.0])

    def latch(self, context) -> None:
        """Latch the newest accepted messages into ``context`` now (before the simulator's
        initialisation, so the planner's first image is the camera's)."""
        self._write(context.get_mutable_state(), self.clock())

    def counts(self) -> dict:
        """Accepted and rejected messages per channel."""
        return {self.status.channel: self.status.counts(), self.images.channel: self.images.counts()}

    def _latch(self, context, state):
        previous, count = self.clock(), self.status.accepted  # the bus's last drain, whoever drained it
        self.bus.drain()
        gap = self.clock() - previous
        if gap > STALL_PERIODS * self.period:  # this process was paused
            waited = self.status.accepted == count
            if waited:
                self._look_again()
            self.stalls.append(Pause(at_s=context.get_time(), gap_s=gap, looked_again=waited))
        self._write(state, self.clock())

    def _look_again(self) -> None:
        # This process was paused (the host's doing: both processes of a rehearsal stall together
        # on the 2-core VM, 20-80 ms). The robot, paused too, answers only 10-16 ms after it resumes
        # (measured), and the watchdogs would read the pause as its silence: give it look_again_s
        # (the status watchdog's own limit) of this process's time to answer before they read the
        # ages. Every wait is a drain of the bus (recorded, replayed).
        start, count, window = self.clock(), self.status.accepted, self.look_again_s
        while self.status.accepted == count and self.clock() - start < window:
            self.bus.drain(max(1, int(round(1e3 * (window - (self.clock() - start))))))

    def _write(self, state, now: float) -> None:
        link = state.get_mutable_discrete_state(self._link_index).get_mutable_value()
        link[LINK["latched_at"]] = now
        if self.status.first_received_at is not None:
            link[LINK["first_status_at"]] = self.status.first_received_at
        status = self.status.latest
        if status is not None and status.count != link[LINK["status_count"]]:
            m = status.message
            group = state.get_mutable_discrete_state
            group(self._groups["iiwa_state"]).set_value(
                np.concatenate([m.joint_position_measured, m.joint_velocity_estimated]))
            group(self._groups["torque_commanded"]).set_value(np.asarray(m.joint_torque_commanded, dtype=float))
            link[LINK["status_utime_s"]] = status.utime * 1e-6
            link[LINK["status_received_at"]] = status.received_at
            link[LINK["status_count"]] = status.count
        image = self.images.latest
        if image is not None and image.count != link[LINK["image_count"]]:
            self._image_serializer.Deserialize(image.data,
                                               state.get_mutable_abstract_state().get_mutable_value(self._image_index))
            link[LINK["image_utime_s"]] = image.utime * 1e-6
            link[LINK["image_received_at"]] = image.received_at
            link[LINK["image_count"]] = image.count


__all__ = ["LINK", "LINK_FIELDS", "LcmInbox", "NUM_JOINTS", "Pause"]
