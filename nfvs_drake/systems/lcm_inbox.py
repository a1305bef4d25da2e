"""LcmInbox: the newest checked LCM status and image, latched once per control period."""

from __future__ import annotations

import numpy as np
from drake import lcmt_iiwa_status, lcmt_image_array
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.lcm import _Serializer_

from .lcm_messages import CheckedChannel, check_image_array, check_status, drain

# Rows of the ``link`` output.
LINK_FIELDS = ("latched_at", "status_utime_s", "status_received_at", "status_count", "image_utime_s",
               "image_received_at", "image_count", "first_status_at")
LINK = {name: i for i, name in enumerate(LINK_FIELDS)}


class LcmInbox(LeafSystem):
    """Drains ``lcm`` every ``period_s`` (every waiting message) and latches the newest
    accepted ``lcmt_iiwa_status`` (channel ``status_channel``) and ``lcmt_image_array``
    (``image_channel``) that :class:`~nfvs_drake.systems.lcm_messages.CheckedChannel`
    accepted; every other message is counted and dropped.

    ``clock()`` gives the time (s) messages are stamped with on arrival: ``time.monotonic``
    against a robot at real time, the robot simulator's time in lockstep.

    Ports:
      outputs ``iiwa_status`` (Drake's C++ lcmt_iiwa_status, for IiwaStatusReceiver),
      ``image_array`` (lcmt_image_array, for LcmImageArrayToImages), ``frame_stamp`` (1, s:
      the latched image's header utime, −1 before the first), ``capture_age`` (1, s: that
      image's age at the latch on the robot's clock — the newest status's utime plus its age
      — minus its utime; 0 before both) and ``link`` (8, s / counts:
      ``LINK_FIELDS`` — the clock at the latch, the status utime and arrival time, accepted
      statuses, the image utime and arrival time, accepted images, the first status's arrival;
      −1 where none yet).
    State: abstract status and image messages, discrete ``link`` (8), all updated by the
    periodic unrestricted update.
    """

    def __init__(self, lcm, status_channel: str, image_channel: str, width: int, height: int, max_image_bytes: int,
                 clock, period_s: float, on_status=None):
        super().__init__()
        self.lcm, self.clock, self.period = lcm, clock, float(period_s)
        self.status = CheckedChannel(lcm, status_channel, check_status, lambda m: m.utime, clock, on_status)
        self.images = CheckedChannel(lcm, image_channel,
                                     lambda b: check_image_array(b, width, height, max_image_bytes),
                                     lambda m: m.header.utime, clock)
        self._status_serializer = _Serializer_[lcmt_iiwa_status]()
        self._image_serializer = _Serializer_[lcmt_image_array]()
        self._status_index = self.DeclareAbstractState(self._status_serializer.CreateDefaultValue())
        self._image_index = self.DeclareAbstractState(self._image_serializer.CreateDefaultValue())
        initial = np.full(len(LINK_FIELDS), -1.0)
        initial[[LINK["status_count"], LINK["image_count"]]] = 0.0
        self._link_index = self.DeclareDiscreteState(BasicVector(initial))
        self.DeclarePeriodicUnrestrictedUpdateEvent(self.period, 0.0, self._latch)
        self.DeclareStateOutputPort("iiwa_status", self._status_index)
        self.DeclareStateOutputPort("image_array", self._image_index)
        self.DeclareStateOutputPort("link", self._link_index)
        self.DeclareVectorOutputPort("frame_stamp", 1, self._calc_stamp, prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("capture_age", 1, self._calc_age, prerequisites_of_calc={self.xd_ticket()})

    def _calc_stamp(self, context, output):
        output.SetFromVector([context.get_discrete_state(self._link_index).value()[LINK["image_utime_s"]]])

    def _calc_age(self, context, output):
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
        drain(self.lcm)
        self._write(state, self.clock())

    def _write(self, state, now: float) -> None:
        link = state.get_mutable_discrete_state(self._link_index).get_mutable_value()
        link[LINK["latched_at"]] = now
        if self.status.first_received_at is not None:
            link[LINK["first_status_at"]] = self.status.first_received_at
        for channel, index, serializer, fields in (
                (self.status, self._status_index, self._status_serializer, ("status_utime_s", "status_received_at",
                                                                              "status_count")),
                (self.images, self._image_index, self._image_serializer, ("image_utime_s", "image_received_at",
                                                                            "image_count"))):
            latest = channel.latest
            if latest is None or latest.count == link[LINK[fields[2]]]:
                continue
            serializer.Deserialize(latest.data, state.get_mutable_abstract_state().get_mutable_value(index))
            link[LINK[fields[0]]] = latest.utime * 1e-6
            link[LINK[fields[1]]] = latest.received_at
            link[LINK[fields[2]]] = latest.count


__all__ = ["LINK", "LINK_FIELDS", "LcmInbox"]
