"""SampledFeatureCamera: the ideal camera's features measured frame by frame, with noise."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


def frame_noise(seed: int, frame: int, sigma_px: float) -> np.ndarray:
    """The noise (8, px) of frame ``frame``: zero-mean Gaussian with standard deviation
    ``sigma_px`` from the generator seeded by (``seed``, ``frame``) — a pure function of the
    frame, so a run's noise does not depend on how often or in which process it is drawn."""
    if sigma_px == 0.0:
        return np.zeros(8)
    return sigma_px * np.random.default_rng([int(seed), int(frame)]).standard_normal(8)


class SampledFeatureCamera(LeafSystem):
    """Samples the analytic features p̄ (eq. 8) at the camera's frame times k/f_c, adds
    pixel noise and holds the result until the next frame (zero-order hold, offset 0 —
    the structure of the rendered camera, whose detector measures one image per frame).

    Noise thus enters as a sampled measurement, never as continuous-time noise inside the
    error-controlled integrator. Before the first frame's update (initialisation events at
    t = 0) the output is already frame 0's measurement.

    Ports: input ``true_features`` (8, px); output ``features`` (8, px).
    State: discrete groups ``held`` (8, px) and ``frames`` (1: frames taken).
    """

    def __init__(self, frame_rate_hz: float, sigma_px: float = 0.0, seed: int = 0):
        super().__init__()
        if not frame_rate_hz > 0:
            raise ValueError(f"frame_rate_hz must be positive, got {frame_rate_hz}")
        if not sigma_px >= 0:
            raise ValueError(f"the pixel noise σ must be >= 0 px, got {sigma_px}")
        self.frame_rate_hz, self.sigma_px, self.seed = float(frame_rate_hz), float(sigma_px), int(seed)
        self._u = self.DeclareVectorInputPort("true_features", 8)
        self._held = self.DeclareDiscreteState(BasicVector(np.zeros(8)))
        self._frames = self.DeclareDiscreteState(BasicVector([0.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(1.0 / self.frame_rate_hz, 0.0, self._update)
        self.DeclareVectorOutputPort("features", 8, self._calc,
                                     prerequisites_of_calc={self.xd_ticket(), self._u.ticket()})

    def _calc(self, context, output):
        if context.get_discrete_state(self._frames).value()[0] == 0:
            output.SetFromVector(self._u.Eval(context) + frame_noise(self.seed, 0, self.sigma_px))
        else:
            output.SetFromVector(context.get_discrete_state(self._held).value())

    def _update(self, context, discrete_state):
        k = int(context.get_discrete_state(self._frames).value()[0])
        discrete_state.get_mutable_vector(self._held).SetFromVector(
            self._u.Eval(context) + frame_noise(self.seed, k, self.sigma_px))
        discrete_state.get_mutable_vector(self._frames).SetFromVector([k + 1])


__all__ = ["SampledFeatureCamera", "frame_noise"]
