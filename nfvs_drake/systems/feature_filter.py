"""FeatureKalmanFilter: a Kalman filter on the measured features p̄ (8, px), driven by the
commanded camera twist — the measurement filter between the camera and the servo controller.

Model, per frame (period T = 1/f_c): the target is static, so the features move with the
camera, ṗ̄ = A_p L(m, Z) [v_c; ω_c] with L the point interaction matrix (Chaumette &
Hutchinson 2006; the IBVS baseline's, :func:`~nfvs_drake.core.baseline_laws.interaction_matrix`)
at the normalised coordinates m = A⁻¹ p̄ and A_p = diag(f k_u, f k_v). Prediction (trapezoid
over the frame, with the twist commanded at the last and at this frame):
p̂⁻ = p̂ + T/2 (L w_{k−1} + L w_k) A_p, P⁻ = P + q T. Correction with the frame's
measurement z (noise variance r²): K = P⁻ / (P⁻ + r²), p̂ = p̂⁻ + K (z − p̂⁻), P = (1 − K) P⁻.
P is the same for all 8 coordinates (isotropic noise), so the filter is 8 scalar filters
sharing one gain. The depths Z_i come from the features themselves and the target's known
metric geometry (a printed board's, or ``target.points``): the plane-to-image homography
A⁻¹ G_T = λ [r1 r2 t] gives the pose of the target plane. This is the one place that uses
the target's size; the controller still adapts ẑ1* (eq. 42) without it.

An invalid frame (``valid`` 0) is not corrected: the filter predicts only. The update runs
``delay_s`` after each frame time, so that it reads the frame taken at t_k (the camera's
hold updates at t_k itself).

Ports: inputs ``features`` (8, px), ``valid`` (1), ``camera_twist`` (6: v_c m/s, ω_c rad/s);
outputs ``features`` (8, px: the estimate p̂; before the first update, the input) and
``valid`` (1: the latest frame's).
State: discrete groups ``estimate`` (8, px), ``variance`` (1, px²), ``twist`` (6: w_{k−1})
and ``updates`` (1).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ..core.baseline_laws import interaction_matrix
from ..core.corner_homography import weighted_dlt
from ..core.kernels import feature_rate_kernel
from ..core.kernels.lapack_routines import checked_addresses
from ..core.kernels.status_codes import OK


def plane_depths(A, target_xy, features) -> np.ndarray:
    """Depths Z_i (4, m) of the target points from their pixels and metric plane coordinates."""
    G = weighted_dlt(np.asarray(target_xy, dtype=float), np.asarray(features, dtype=float).reshape(4, 2), np.ones(4))
    H = np.linalg.solve(A, G)  # λ [r1 r2 t]
    lam = 2.0 / (np.linalg.norm(H[:, 0]) + np.linalg.norm(H[:, 1]))
    q = np.column_stack([target_xy, np.ones(len(target_xy))]) @ (lam * H).T
    return np.abs(q[:, 2])


class FeatureKalmanFilter(LeafSystem):
    """The filter of the module docstring. ``A``: the intrinsics the controller uses (3×3,
    px); ``target_xy`` (4, 2, m): the target points in their plane; ``frame_rate_hz``;
    ``process_noise_px2_per_s`` (q) and ``measurement_noise_px`` (r)."""

    def __init__(self, A, target_xy, frame_rate_hz: float, process_noise_px2_per_s: float, measurement_noise_px: float,
                 delay_s: float = 1e-4):
        super().__init__()
        if not (frame_rate_hz > 0 and process_noise_px2_per_s > 0 and measurement_noise_px > 0):
            raise ValueError("FeatureKalmanFilter: frame rate, process noise and measurement noise must be positive")
        self.A = np.asarray(A, dtype=float)
        self.A_inv = np.linalg.inv(self.A)
        self.target_xy = np.asarray(target_xy, dtype=float)[:, :2]
        self.period = 1.0 / float(frame_rate_hz)
        self.q, self.r2 = float(process_noise_px2_per_s), float(measurement_noise_px) ** 2
        self._compiled = self._compiled_rate()
        self._z = self.DeclareVectorInputPort("features", 8)
        self._valid = self.DeclareVectorInputPort("valid", 1)
        self._twist = self.DeclareVectorInputPort("camera_twist", 6)
        self._estimate = self.DeclareDiscreteState(BasicVector(np.zeros(8)))
        self._variance = self.DeclareDiscreteState(BasicVector([0.0]))
        self._last_twist = self.DeclareDiscreteState(BasicVector(np.zeros(6)))
        self._updates = self.DeclareDiscreteState(BasicVector([0.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, float(delay_s), self._update)
        self.DeclareVectorOutputPort("features", 8, self._calc, prerequisites_of_calc={self.xd_ticket(),
                                                                                       self._z.ticket()})
        self.DeclareVectorOutputPort("valid", 1, lambda c, o: o.SetFromVector(self._valid.Eval(c)),
                                     prerequisites_of_calc={self._valid.ticket()})

    def _compiled_rate(self):
        """The compiled feature_rate's arguments (core/kernels/feature_rate_kernel.py: numpy's own
        LAPACK and BLAS, the same rates bit for bit) where this process's checks say so, else None."""
        routines = feature_rate_kernel.routine_addresses(checked_addresses())
        if routines is None or self.target_xy.shape != (4, 2):
            return None
        args = (*routines, np.ascontiguousarray(self.A), np.ascontiguousarray(self.A_inv),
                np.ascontiguousarray(self.target_xy))
        rng = np.random.default_rng(20261221)  # checked against the reference on a few views of this target
        scale = 0.5 * self.A[0, 0] / max(np.ptp(self.target_xy[:, 0]), 1e-9)
        for _ in range(20):
            R = rng.normal(0.0, 0.3, (2, 2)) + np.eye(2)
            features = ((self.target_xy @ R.T) * scale * rng.uniform(0.3, 1.0) + rng.uniform(100, 400, 2)).reshape(8)
            twist = rng.normal(0.0, 0.1, 6)
            status, rate = feature_rate_kernel.feature_rate(*args, features, twist)
            if status != OK or not np.array_equal(rate, self._feature_rate_reference(features, twist)):
                return None
        return args

    def feature_rate(self, features, twist) -> np.ndarray:
        """ṗ̄ (8, px/s) of the features under the camera twist (module docstring): compiled where
        :meth:`_compiled_rate` holds, else the reference (the same numbers)."""
        if self._compiled is not None:
            status, rate = feature_rate_kernel.feature_rate(*self._compiled,
                                                            np.ascontiguousarray(features, dtype=float).reshape(8),
                                                            np.ascontiguousarray(twist, dtype=float).reshape(6))
            if status == OK:
                return rate
        return self._feature_rate_reference(features, twist)

    def _feature_rate_reference(self, features, twist) -> np.ndarray:
        p = np.asarray(features, dtype=float).reshape(4, 2)
        m = np.column_stack([p, np.ones(4)]) @ self.A_inv.T
        Z = plane_depths(self.A, self.target_xy, p)
        L = interaction_matrix(m[:, :2], Z)
        rate = L @ np.asarray(twist, dtype=float)
        return rate * np.tile([self.A[0, 0], self.A[1, 1]], 4)

    def _calc(self, context, output):
        if context.get_discrete_state(self._updates).value()[0] == 0:
            output.SetFromVector(self._z.Eval(context))
        else:
            output.SetFromVector(context.get_discrete_state(self._estimate).value())

    def step(self, estimate, variance, last_twist, twist, z, valid):
        """One frame: (estimate, variance) after predicting with the twists and correcting with z."""
        # ṗ̄ is linear in the twist: one interaction matrix (and one depth fit) for both ends
        predicted = estimate + 0.5 * self.period * self.feature_rate(estimate, np.add(last_twist, twist))
        p_minus = variance + self.q * self.period
        if not valid:
            return predicted, p_minus
        gain = p_minus / (p_minus + self.r2)
        return predicted + gain * (z - predicted), (1.0 - gain) * p_minus

    def updated(self, updates: float, estimate, variance: float, last_twist, twist, z, valid: bool):
        """(estimate, variance) after the update of frame ``z`` (8, px) with the filter's state
        (``updates`` so far, its estimate, variance and last twist) and the twist commanded now:
        the first update takes the frame itself with variance r², the next ones :meth:`step`
        (the fused loops call this too)."""
        if updates == 0:
            return np.array(z, dtype=float), self.r2
        return self.step(estimate, variance, last_twist, twist, z, valid)

    def _update(self, context, discrete_state):
        n = context.get_discrete_state(self._updates).value()[0]
        z = self._z.Eval(context)
        valid = self._valid.Eval(context)[0] > 0.5
        twist = self._twist.Eval(context)
        estimate, variance = self.updated(n, context.get_discrete_state(self._estimate).value(),
                                          context.get_discrete_state(self._variance).value()[0],
                                          context.get_discrete_state(self._last_twist).value(), twist, z, valid)
        discrete_state.get_mutable_vector(self._estimate).SetFromVector(estimate)
        discrete_state.get_mutable_vector(self._variance).SetFromVector([variance])
        discrete_state.get_mutable_vector(self._last_twist).SetFromVector(twist)
        discrete_state.get_mutable_vector(self._updates).SetFromVector([n + 1])


__all__ = ["FeatureKalmanFilter", "plane_depths"]
