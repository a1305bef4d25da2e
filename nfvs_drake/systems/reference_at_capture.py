"""ReferenceAtCapture: a reference signal at the capture time of each camera frame."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class ReferenceAtCapture(LeafSystem):
    """Holds, for each camera frame, the value the input had when the frame was captured.

    A real camera's frame reaches the controller some tens of ms after it was captured. The
    controller must compare its features with the desired pose Υ_d at the *capture* time,
    as FrameSampleHold does for a simulated camera (where the frame is measured at its own
    time): Υ_d(t) is up to the frame's age ahead, a spurious error of about Υ̇_d × age.

    Every ``period_s`` the input ``u`` is recorded (a ring of ``history_s``); when the input
    ``frame_stamp`` changes (a new frame latched, stamped by the camera's clock), the output
    becomes u interpolated at t − ``capture_age`` (the frame's age when it was latched, s;
    clipped to [0, history]) and is held until the next frame.

    Ports: inputs ``u`` (n), ``frame_stamp`` (1, s, < 0: none yet), ``capture_age`` (1, s);
    output ``y`` (n).
    State: discrete ``times`` (m, s), ``values`` (m·n, the ring), ``next`` (1: write index),
    ``held`` (n), ``stamp`` (1: the frame held), ``samples`` (1).
    """

    def __init__(self, size: int, period_s: float, history_s: float = 0.5):
        super().__init__()
        self.n, self.period = int(size), float(period_s)
        self.m = max(2, int(np.ceil(history_s / period_s)) + 1)
        self._u = self.DeclareVectorInputPort("u", self.n)
        self._stamp = self.DeclareVectorInputPort("frame_stamp", 1)
        self._age = self.DeclareVectorInputPort("capture_age", 1)
        self._initial = {"times": np.full(self.m, -np.inf), "values": np.zeros(self.m * self.n), "next": [0.0],
                         "held": np.zeros(self.n), "stamp": [-1.0], "samples": [0.0]}
        self._groups = {name: self.DeclareDiscreteState(BasicVector(np.asarray(v, dtype=float)))
                        for name, v in self._initial.items()}
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)
        self.DeclareVectorOutputPort("y", self.n, self._calc, prerequisites_of_calc={self.xd_ticket(), self._u.ticket()})

    def _value(self, context, name):
        return context.get_discrete_state(self._groups[name]).value()

    def _calc(self, context, output):
        if self._value(context, "samples")[0] == 0:  # before the first frame: the input itself
            output.SetFromVector(self._u.Eval(context))
        else:
            output.SetFromVector(self._value(context, "held"))

    def value_at(self, times, values, t: float) -> np.ndarray:
        """The recorded signal at time ``t`` (linear interpolation; the ends outside)."""
        order = np.argsort(times)
        ts, vs = times[order], values.reshape(self.m, self.n)[order]
        known = np.isfinite(ts)
        ts, vs = ts[known], vs[known]
        if len(ts) == 0:
            return None
        return np.array([np.interp(t, ts, vs[:, k]) for k in range(self.n)])

    def _update(self, context, discrete_state):
        self.record(self.writable_state(discrete_state, self._groups), context.get_time(), self._u.Eval(context),
                    self._stamp.Eval(context)[0], lambda: self._age.Eval(context)[0])

    @staticmethod
    def writable_state(discrete_state, groups: dict) -> dict:
        """The update's own discrete state by group name: writable views (Drake hands a discrete
        update the current values, so a group written in place changes only where written)."""
        return {name: discrete_state.get_mutable_value(index) for name, index in groups.items()}

    def record(self, state: dict, t: float, u, stamp: float, age) -> None:
        """The periodic update at ``t`` on ``state`` (writable arrays by group name, holding the
        current values): the input ``u`` into the ring and, when ``stamp`` (the
        ``frame_stamp``) is a new frame's, u at its capture time t − ``age()`` (the
        ``capture_age``, s, asked only then) — in place (the hardware servo,
        :class:`~nfvs_drake.systems.fused_servo_controller.FusedServoController`, calls it too)."""
        times, values = state["times"], state["values"]
        i = int(state["next"][0])
        times[i], values[i * self.n:(i + 1) * self.n] = t, u
        state["next"][0] = (i + 1) % self.m
        if stamp >= 0 and stamp != state["stamp"][0]:
            age = float(np.clip(age(), 0.0, (self.m - 1) * self.period))
            state["held"][:] = self.value_at(times, values, t - age)
            state["stamp"][0] = stamp
            state["samples"][0] += 1

    def initial_state(self) -> dict:
        """The state by group name before the first update (copies)."""
        return {name: np.array(value, dtype=float) for name, value in self._initial.items()}

__all__ = ["ReferenceAtCapture"]
