"""The plane normal n* as the constant of the scene it is: a sequential estimator that fuses
the decompositions of successive frames (numpy; a frame's candidates, its decompositions and
their finite differences, in one compiled call: core/kernels/candidates_kernel).

The paper assumes n* — the target plane's normal in the goal frame F* — known (footnote 2
picks the decomposition branch whose n* is nearest to it). A homography has two physically
valid decompositions; each explains a single image exactly. Over frames they differ: the
true candidate stays put apart from noise, the false one moves with the camera's motion.

**Model.** Normals are written in gnomonic coordinates y ∈ R² about the prior n_p
(core/frame_candidates). Each frame k gives each valid candidate's y_k with two covariances:
the pixel noise's, C_k = σ² J_k J_kᵀ (J_k = ∂y/∂p̄, 2 × 8, by finite differences through the
decomposition; σ the pixel noise per coordinate, px), and the calibration's, K_k (∂y/∂(fx,
fy, u0, v0) scaled by their stated 1σ). ‖J_k‖ grows like 1/‖x_f/d*‖: a frame's information
grows with its translation relative to the noise, and a pure rotation (t → 0) carries none
(frames with ‖x_f/d*‖ < ``min_translation``, a translation that does not stand out of its
own noise — tᵀC_t⁻¹t ≤ χ²₃ 99.9 %, C_t the pixel noise's covariance of t/d* — or a 95 % cone
wider than ``max_frame_cone_deg`` are not fused). Two hypotheses, one per **track**: "the normal is the constant that track's
candidates scatter about". Each track is an information filter (Λ, η) started from the prior
(Λ₀ = I/σ_p², η₀ = 0; σ_p from the prior's 95 % cone ``prior_cone_deg``), so the prior is
the estimate's starting point with a stated confidence. A frame's two candidates go to the
two tracks by the least total Mahalanobis cost (ties: the nearest to the track in use goes
to it); a candidate beyond the χ²₂ 99.9 % gate of its track is not fused.

**Sequential test.** For each track the predictive log-likelihood of its new candidate,
ℓ = νᵀS⁻¹ν + ln det S (ν = y_k − m, S = C_k + Λ⁻¹ + 2K_k: the calibration's bias differs
between this view and those the track averages), is the Gaussian evidence for "this track
is constant". The evidence against the track in use is a CUSUM,
E ← max(0, E + ℓ_use − ℓ_other − δ); the tracks swap roles when E > τ and the other track is
**consistent** (the sum of its normalised innovations below the χ² 99.9 % quantile of its
count: an intrinsics error makes a fictitious normal drift frame after frame). The allowance
δ per frame makes E drift down whenever both hypotheses explain frames equally well (a
camera that does not move: nothing is learnt); τ bounds false swaps. A lone valid candidate
that belongs to the other track adds τ/2 to E.

**Estimate and re-plans** (systems/branch_tracking). The estimate is the in-use track's mean
m = Λ⁻¹η with covariance Λ⁻¹; its cone is the half-angle of the ellipse's major axis. The
controller's branch is the decomposition nearest to the plan's normal, frame by frame, as
the paper does; a turn of it (> 5°) re-plans only when it is beyond noise — the new normal
is an outlier of the in-use track (:meth:`NormalEstimator.outlier`) — or when the tracks
swapped on evidence. With exact features (a noise-free ideal camera) every turn is real and
the estimator is not run. Re-planning with the estimate within a branch
(``replan_within_branch``) is off by default: with an intrinsics error a pure rotation
decomposes into a fictitious normal that drifts slowly and looks precise (task 1 with a 3 %
focal error re-planned 29° away and timed out), while a small n* error does not keep the
plan from the goal (Π(Υ*) is the goal image for any n*). Near the goal frames carry no
weight, so nothing moves.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .frame_candidates import FrameCandidates
from .homography_estimator import HomographyEstimator
from .normal_estimator_model import (
    CALIB_C,
    CHI2_2_P95,
    CHI2_2_P999,
    CHI2_3_P999,
    EVIDENCE,
    FRAMES,
    FUSED,
    LAST,
    LAST_C,
    NIS_COUNT,
    NIS_SUM,
    SEEN,
    STATE_SIZE,
    T_LAST,
    USE,
    VALIDITY_MARGIN,
    Candidate,
    NormalEstimatorSettings,
    NormalStep,
    chi2_quantile,
    inverse2,
    quad_logdet,
    set_track_info,
    track_info,
)


class NormalEstimator(FrameCandidates):
    """The sequential n* estimator of the module docstring, on values: the state is a plain
    vector (:data:`STATE_SIZE`) that the controller (or the fused loop) keeps as discrete
    state; every method is a pure function of its arguments."""

    def __init__(self, estimator: HomographyEstimator, n_prior, settings: NormalEstimatorSettings):
        super().__init__(estimator, n_prior, settings)
        self.sigma_prior = math.radians(settings.prior_cone_deg) / math.sqrt(CHI2_2_P95)
        self._memo: tuple | None = None
        self._estimate_memo: tuple | None = None

    def initial_state(self) -> np.ndarray:
        x = np.zeros(STATE_SIZE)
        w = 1.0 / self.sigma_prior ** 2
        for k in (0, 1):
            set_track_info(x, k, np.eye(2) * w, np.zeros(2))
        x[T_LAST] = 0.0  # (read only once a frame has been seen: SEEN > 0)
        return x

    def estimate(self, state, track: int | None = None):
        """(unit normal, covariance of y (2 × 2), 95 % cone in deg) of a track (default: in use).
        Read-only; answered from the last call for the same state and track (every integrator
        step's decision asks, and the state changes only with a fused frame)."""
        memo = self._mean_memo(state, track)
        memo[3] = self.cone_deg(memo[2], memo[1]) if memo[3] is None else memo[3]
        return memo[0], memo[1], memo[3]

    def mean(self, state, track: int | None = None):
        """:meth:`estimate` without the cone (a decision needs it only for a re-plan's record)."""
        return tuple(self._mean_memo(state, track)[:2])

    def _mean_memo(self, state, track) -> list:
        """[n, P, y, cone (None until asked)] of the track (the last call's for the same ones)."""
        k = int(state[USE]) if track is None else track
        key = (np.asarray(state, dtype=float).tobytes(), k)
        if self._estimate_memo is None or self._estimate_memo[0] != key:
            L, eta = track_info(state, k)
            P = inverse2(L)
            y = P @ eta
            self._estimate_memo = (key, [self.to_n(y), P, y, None])
        return self._estimate_memo[1]

    def step(self, state, p, t: float) -> NormalStep:
        """Fuse frame ``p`` (8, px) seen at ``t`` (s) into ``state``: a new frame (different
        pixels, at least ``frame_interval_s`` after the last one) is fused, anything else
        leaves the state as it is. Memoised on its arguments (the modular loop's two
        step-start events and a Context's cache ask for the same)."""
        state = np.array(state, dtype=float)  # a copy: the memo outlives the caller's Context
        p = np.array(p, dtype=float).reshape(-1)
        key = (state.tobytes(), p.tobytes(), float(t))
        if self._memo is not None and self._memo[0] == key:
            return self._memo[1]
        result = self._step(state, p, float(t))
        self._memo = (key, result)
        return result

    def _step(self, state, p, t) -> NormalStep:
        seen = state[SEEN] > 0
        if seen and (np.array_equal(p, state[LAST]) or t - state[T_LAST] < self.settings.frame_interval_s - 1e-9):
            return NormalStep(state, None, math.nan)
        x = state.copy()
        x[LAST], x[T_LAST], x[SEEN] = p, t, state[SEEN] + 1
        cands = self.candidates(p)
        # The frame is fused when its best-determined candidate is (both candidates come from one
        # homography: the other one, less determined, is fused with its own, smaller weight).
        if not cands or self.too_wide(cands):
            return NormalStep(x, None, math.nan)
        if max(c.translation_chi2 for c in cands) <= CHI2_3_P999:
            return NormalStep(x, None, math.nan)  # no translation beyond the noise: a rotation, n* undetermined
        use = int(x[USE])
        other = 1 - use
        tracks = [track_info(x, k) for k in (0, 1)]
        pred = []
        for L, eta in tracks:
            P = inverse2(L)
            pred.append((P @ eta, P))

        s = self.settings
        gate = s.outlier_chi2

        def ell(c, k):  # the predictive −2 ln likelihood, its quadratic part trimmed at the gate
            m, P = pred[k]
            q, logdet = quad_logdet(c.y - m, self.innovation_covariance(c, P))
            return min(q, gate) + logdet

        def weighted(c, k):
            """``c`` with the covariance its track's previous candidate had: a weight computed
            from this frame's own noisy pixels correlates with its error (a noise draw that
            inflates the apparent translation also makes the normal look precise) and biases
            the weighted mean; the previous frame's, from independent noise at nearly the same
            pose, does not."""
            prev = x[LAST_C[k]].copy()
            x[LAST_C[k]] = [c.C[0, 0], 0.5 * (c.C[0, 1] + c.C[1, 0]), c.C[1, 1]]
            K = c.C_calibration
            x[CALIB_C[k]] = [K[0, 0], 0.5 * (K[0, 1] + K[1, 0]), K[1, 1]]
            if x[FUSED[k]] == 0 or not prev[0] > 0:
                return c
            return dataclasses.replace(c, C=np.array([[prev[0], prev[1]], [prev[1], prev[2]]]))

        def fuse_if_inlier(k, c):  # beyond the gate of a track's own data: not fused (heavy-tailed noise)
            m, P = pred[k]
            q = quad_logdet(c.y - m, self.innovation_covariance(c, P))[0]
            x[NIS_SUM[k]] += min(q, gate)  # the track's consistency (see consistent())
            x[NIS_COUNT[k]] += 1
            if x[FUSED[k]] == 0 or q <= gate:
                self._fuse(x, k, c)
                x[FUSED[k]] += 1

        event = None
        if len(cands) >= 2:
            a, b = cands[0], cands[1]
            same = ell(a, use) + ell(b, other)
            swap = ell(b, use) + ell(a, other)
            if abs(same - swap) <= 1e-9 * (1.0 + abs(same)):  # tie (identical tracks): nearest to the track in use
                m_use = pred[use][0]
                first_in_use = float(np.sum((a.y - m_use) ** 2)) <= float(np.sum((b.y - m_use) ** 2))
            else:
                first_in_use = same < swap
            c_use, c_other = (a, b) if first_in_use else (b, a)
            c_use, c_other = weighted(c_use, use), weighted(c_other, other)
            inc = ell(c_use, use) - ell(c_other, other)
            if not math.isfinite(inc):
                return NormalStep(x, None, math.nan)
            x[EVIDENCE] = max(0.0, x[EVIDENCE] + inc - s.evidence_allowance)
            fuse_if_inlier(use, c_use)
            fuse_if_inlier(other, c_other)
            x[FRAMES] += 1
            if c_use.margin <= VALIDITY_MARGIN < c_other.margin:
                event = "invalid"
            elif x[EVIDENCE] > s.evidence_threshold and self.consistent(x, other):
                event = "evidence"
        else:  # one valid decomposition: the other one is not physical in this frame
            c = cands[0]
            # It belongs to the track in use unless it is an outlier there and not in the other.
            q_use, q_other = (quad_logdet(c.y - pred[k][0], self.innovation_covariance(c, pred[k][1]))[0] for k in (use, other))
            k = other if (q_use > gate and q_other <= gate) else use
            c = weighted(c, k)
            fuse_if_inlier(k, c)
            x[FRAMES] += 1
            inc = math.nan
            if k == other:
                x[EVIDENCE] += 0.5 * s.evidence_threshold
                if x[EVIDENCE] > s.evidence_threshold and self.consistent(x, other):
                    event = "evidence"
        if event is not None:
            x[USE], x[EVIDENCE] = other, 0.0
        return NormalStep(x, event, inc)

    def outlier(self, state, c: Candidate, level: float = CHI2_2_P999) -> bool:
        """Whether candidate ``c`` is beyond the χ²₂ ``level`` of the in-use track's prediction."""
        L, eta = track_info(np.asarray(state, dtype=float), int(state[USE]))
        P = inverse2(L)
        return quad_logdet(c.y - P @ eta, self.innovation_covariance(c, P))[0] > level

    def adopt(self, state, n) -> np.ndarray:
        """``state`` with the track whose mean is nearest to ``n`` in use (its evidence reset):
        the controller followed the branch of normal ``n`` because the other one stopped being
        a valid decomposition."""
        x = np.array(state, dtype=float)
        y = self.to_y(n)
        dist = []
        for k in (0, 1):
            L, eta = track_info(x, k)
            dist.append(float(np.sum((inverse2(L) @ eta - y) ** 2)))
        k = int(np.argmin(dist))
        if k != int(x[USE]):
            x[USE], x[EVIDENCE] = k, 0.0
        return x

    @staticmethod
    def innovation_covariance(c: Candidate, P) -> np.ndarray:
        """S of a candidate against a track of covariance P: the frame's noise, the track's,
        and twice the calibration's (its bias differs between the frame and the views the track
        averages, by at most about its own size each)."""
        return c.C + P + 2.0 * c.C_calibration

    @staticmethod
    def consistent(state, track: int) -> bool:
        """Whether the track's candidates scatter as a constant normal's would: the sum of their
        normalised innovations νᵀS⁻¹ν (χ² with 2 dof each under that hypothesis) is below the
        χ²'s 0.999 quantile. An intrinsics error makes the decomposed normals drift frame after
        frame while each looks precise: such a track is not consistent, and neither a swap to it
        nor a re-plan with it happens."""
        n = int(state[NIS_COUNT[track]])
        return n == 0 or float(state[NIS_SUM[track]]) <= chi2_quantile(2 * n)

    def replan_reason(self, state, plan_normal) -> str | None:
        """``"estimate"`` when the in-use estimate has moved away from the plan's normal by more
        than its own uncertainty allows: the plan's normal lies outside the estimate's χ²₂
        region of level ``replan_chi2`` and more than ``min_replan_deg`` from it, and the track
        is :meth:`consistent`; else None."""
        k = int(state[USE])
        if not self.settings.replan_within_branch or state[FUSED[k]] < self.settings.min_replan_frames or not self.consistent(state, k):
            return None
        n_hat, P, _ = self.estimate(state)
        plan = np.asarray(plan_normal, dtype=float)
        if not (np.all(np.isfinite(plan)) and float(self.basis[2] @ plan) > 0):
            return None
        if math.degrees(math.acos(min(1.0, abs(float(n_hat @ plan) / np.linalg.norm(plan))))) <= \
                self.settings.min_replan_deg:
            return None
        c = state[CALIB_C[k]]
        S = P + np.array([[c[0], c[1]], [c[1], c[2]]])  # the fused noise and the calibration's common bias
        q, _ = quad_logdet(self.to_y(plan) - self.to_y(n_hat), S)
        return "estimate" if q > self.settings.replan_chi2 else None

    @staticmethod
    def _fuse(x, k, c: Candidate):
        L, eta = track_info(x, k)
        W = inverse2(c.C)
        set_track_info(x, k, L + W, eta + W @ c.y)


__all__ = ["NormalEstimator"]
