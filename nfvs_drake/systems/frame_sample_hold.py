"""FrameSampleHold: a vector signal sampled at the camera's frame times and held, optionally
through a per-frame measurement (the sampled ideal camera: noise, lens, AprilTag board)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ..vision.frame_measurement import frame_noise


def frame_value(u, k: int, measurement=None) -> np.ndarray:
    """Sample k of the input ``u``: ``measurement(u, k)``'s value when there is a measurement
    (what a FrameSampleHold holds from t_k on when the frame is valid, and outputs for
    k = 0 before its first sample)."""
    return frame_sample(u, k, measurement)[0]


def frame_sample(u, k: int, measurement=None) -> tuple[np.ndarray, bool]:
    """Frame k of the input ``u`` and whether it is valid: ``measurement(u, k)``, or ``u``
    itself (always valid) without a measurement — what a hold's periodic update takes."""
    return (u, True) if measurement is None else measurement(u, k)


class FrameSampleHold(LeafSystem):
    """Samples a vector signal at the camera's frame times k/f_c and holds it (zero-order
    hold synchronised with :class:`~nfvs_drake.systems.MarkerFeatureDetector`; same period,
    offset 0), passing frame k through ``measurement(u, k) → (value, valid)`` when given.

    Used for the planner's Υ_d: the controller then compares the features of frame k with
    the desired pose at the same instant t_k, instead of with Υ_d(t), which is up to one
    frame ahead — a spurious error of Υ̇_d (t − t_k) that the ideal camera does not have.
    With ``measurement`` (a :class:`~nfvs_drake.vision.frame_measurement.FrameMeasurement`)
    it is the sampled ideal camera: the analytic features p̄ (eq. 8) measured frame by frame
    — noise, lens, board fit —, which thus never enters the error-controlled integrator as
    continuous-time noise. An invalid frame (a board with too few tags seen) keeps the last
    valid value and sets ``valid`` to 0, as the marker detector does.
    Before the first sample (initialisation events at t = 0) the output is frame 0's value.

    Ports: input ``u`` (n); outputs ``y`` (n) and ``valid`` (1: 1 when the latest frame was valid).
    State: discrete groups ``held`` (n: the last valid frame's value), ``samples`` (1: samples
    taken) and ``valid`` (1).
    """

    def __init__(self, size: int, frame_rate_hz: float, measurement=None):
        super().__init__()
        if not frame_rate_hz > 0:
            raise ValueError("frame_rate_hz must be positive")
        self.n = int(size)
        self._measurement = measurement
        self._u = self.DeclareVectorInputPort("u", self.n)
        self._held = self.DeclareDiscreteState(BasicVector(np.zeros(self.n)))
        self._samples = self.DeclareDiscreteState(BasicVector([0.0]))
        self._valid = self.DeclareDiscreteState(BasicVector([1.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(1.0 / float(frame_rate_hz), 0.0, self._update)
        deps = {self.xd_ticket(), self._u.ticket()}
        self.DeclareVectorOutputPort("y", self.n, self._calc, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("valid", 1, self._calc_valid, prerequisites_of_calc=deps)

    def _calc(self, context, output):
        if context.get_discrete_state(self._samples).value()[0] == 0:
            output.SetFromVector(frame_value(self._u.Eval(context), 0, self._measurement))
        else:
            output.SetFromVector(context.get_discrete_state(self._held).value())

    def _calc_valid(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._valid).value())

    def _update(self, context, discrete_state):
        k = int(context.get_discrete_state(self._samples).value()[0])
        u = self._u.Eval(context)
        value, valid = frame_sample(u, k, self._measurement)
        if valid:
            discrete_state.get_mutable_vector(self._held).SetFromVector(value)
        discrete_state.get_mutable_vector(self._valid).SetFromVector([1.0 if valid else 0.0])
        discrete_state.get_mutable_vector(self._samples).SetFromVector([k + 1])


__all__ = ["FrameSampleHold", "frame_noise", "frame_sample", "frame_value"]
