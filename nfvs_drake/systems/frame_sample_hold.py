"""FrameSampleHold: a vector signal sampled at the camera's frame times and held."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class FrameSampleHold(LeafSystem):
    """Samples a vector signal at the camera's frame times and holds it (zero-order hold
    synchronised with :class:`~nfvs_drake.systems.MarkerFeatureDetector`; same period,
    offset 0).

    Used for the planner's Υ_d: the controller then compares the features of frame k with
    the desired pose at the same instant t_k, instead of with Υ_d(t), which is up to one
    frame ahead — a spurious error of Υ̇_d (t − t_k) that the ideal camera does not have.
    Before the first sample the output passes the input through (initialisation events).

    Ports: input ``u`` (n); output ``y`` (n).
    State: discrete groups ``held`` (n: u(t_k)) and ``samples`` (1: samples taken).
    """

    def __init__(self, size: int, frame_rate_hz: float):
        super().__init__()
        if not frame_rate_hz > 0:
            raise ValueError("frame_rate_hz must be positive")
        self.n = int(size)
        self._u = self.DeclareVectorInputPort("u", self.n)
        self._held = self.DeclareDiscreteState(BasicVector(np.zeros(self.n)))
        self._samples = self.DeclareDiscreteState(BasicVector([0.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(1.0 / float(frame_rate_hz), 0.0, self._update)
        self.DeclareVectorOutputPort("y", self.n, self._calc, prerequisites_of_calc={self.xd_ticket(),
                                                                                     self._u.ticket()})

    def _calc(self, context, output):
        if context.get_discrete_state(self._samples).value()[0] == 0:
            output.SetFromVector(self._u.Eval(context))
        else:
            output.SetFromVector(context.get_discrete_state(self._held).value())

    def _update(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._held).SetFromVector(self._u.Eval(context))
        samples = context.get_discrete_state(self._samples).value()[0]
        discrete_state.get_mutable_vector(self._samples).SetFromVector([samples + 1])


__all__ = ["FrameSampleHold"]
