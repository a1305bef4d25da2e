"""FrameSampleHold: a vector signal sampled at the camera's frame times and held, optionally
with per-frame measurement noise (the sampled ideal camera)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


def frame_noise(seed: int, frame: int, sigma_px: float) -> np.ndarray:
    """The pixel noise (8, px) of frame ``frame``: zero-mean Gaussian with standard deviation
    ``sigma_px`` from the generator seeded by (``seed``, ``frame``) — a pure function of the
    frame, so a run's noise does not depend on how often or in which process it is drawn."""
    if sigma_px == 0.0:
        return np.zeros(8)
    return sigma_px * np.random.default_rng([int(seed), int(frame)]).standard_normal(8)


def frame_value(u, k: int, noise=None) -> np.ndarray:
    """Sample k of the input ``u``: ``u`` plus ``noise(k)`` when there is a noise (what a
    FrameSampleHold holds from t_k on, and outputs for k = 0 before its first sample)."""
    return u if noise is None else u + noise(k)


class FrameSampleHold(LeafSystem):
    """Samples a vector signal at the camera's frame times k/f_c and holds it (zero-order
    hold synchronised with :class:`~nfvs_drake.systems.MarkerFeatureDetector`; same period,
    offset 0), adding ``noise(k)`` to frame k when given.

    Used for the planner's Υ_d: the controller then compares the features of frame k with
    the desired pose at the same instant t_k, instead of with Υ_d(t), which is up to one
    frame ahead — a spurious error of Υ̇_d (t − t_k) that the ideal camera does not have.
    With ``noise`` (e.g. :func:`frame_noise`) it is the sampled ideal camera: the analytic
    features p̄ (eq. 8) measured frame by frame with pixel noise, which thus never enters
    the error-controlled integrator as continuous-time noise.
    Before the first sample (initialisation events at t = 0) the output is frame 0's value:
    the input, plus ``noise(0)``.

    Ports: input ``u`` (n); output ``y`` (n).
    State: discrete groups ``held`` (n: u(t_k) + noise(k)) and ``samples`` (1: samples taken).
    """

    def __init__(self, size: int, frame_rate_hz: float, noise=None):
        super().__init__()
        if not frame_rate_hz > 0:
            raise ValueError("frame_rate_hz must be positive")
        self.n = int(size)
        self._noise = noise
        self._u = self.DeclareVectorInputPort("u", self.n)
        self._held = self.DeclareDiscreteState(BasicVector(np.zeros(self.n)))
        self._samples = self.DeclareDiscreteState(BasicVector([0.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(1.0 / float(frame_rate_hz), 0.0, self._update)
        self.DeclareVectorOutputPort("y", self.n, self._calc, prerequisites_of_calc={self.xd_ticket(),
                                                                                     self._u.ticket()})

    def _calc(self, context, output):
        if context.get_discrete_state(self._samples).value()[0] == 0:
            output.SetFromVector(frame_value(self._u.Eval(context), 0, self._noise))
        else:
            output.SetFromVector(context.get_discrete_state(self._held).value())

    def _update(self, context, discrete_state):
        k = int(context.get_discrete_state(self._samples).value()[0])
        discrete_state.get_mutable_vector(self._held).SetFromVector(frame_value(self._u.Eval(context), k, self._noise))
        discrete_state.get_mutable_vector(self._samples).SetFromVector([k + 1])


__all__ = ["FrameSampleHold", "frame_noise", "frame_value"]
