"""One frame's evidence about the plane normal n* (nfvs_drake.core.normal_estimation): its
valid decompositions as gnomonic coordinates about the prior, each with the covariance the
pixel noise gives it and the one the calibration's uncertainty gives it (finite differences
through the homography decomposition, eqs. 11–13 and App. A). Normals are unit vectors in
the goal frame F*; noise in px; coordinates dimensionless (tangent of the angle)."""

from __future__ import annotations

import math

import numpy as np

from .homography import visibility_margin
from .homography_estimator import HomographyEstimator
from .kernels import candidates_kernel
from .kernels.blas_products import products_match_numpy
from .kernels.status_codes import OK
from .normal_estimator_model import CHI2_2_P95, Candidate, NormalEstimatorSettings, gnomonic_basis


class FrameCandidates:
    """Gnomonic coordinates y = (e1·n, e2·n)/(e3·n) about the prior n_p = e3, and a frame's
    candidates (:meth:`candidates`), for ``estimator`` (the loop's HomographyEstimator)."""

    def __init__(self, estimator: HomographyEstimator, n_prior, settings: NormalEstimatorSettings):
        self.estimator = estimator
        self.settings = settings
        n = np.asarray(n_prior, dtype=float).reshape(3)
        self.n_prior = n / np.linalg.norm(n)
        self.basis = gnomonic_basis(self.n_prior)
        self._calibrated = self._calibration_estimators()
        # The compiled candidates (core/kernels/candidates_kernel) for the kernel's 4 points.
        estimators = [estimator] + [est for est, _, _ in self._calibrated]
        self._kernel_arguments = None
        if all(est.compiled for est in estimators):
            # goal_T, goal_x, goal_m, A, A_inv, n_prior_unit, cos_max: one row per estimator
            stacked = zip(*(est.kernel_arguments() + est.plausibility_bound() for est in estimators))
            self._kernel_arguments = tuple(np.ascontiguousarray(np.stack(c), dtype=float) for c in stacked) + (
                self.n_prior, np.ascontiguousarray(self.basis), float(settings.min_translation),
                float(settings.fd_step_px), np.array([sigma / step for _, step, sigma in self._calibrated], dtype=float))
        self._candidates_memo: tuple | None = None  # (frame, candidates) of the last candidates()
        # Exact features (a noise-free ideal camera, pixel_noise_px = 0): the decomposition is the
        # truth frame by frame, nothing is fused and every turn of the decided branch is real.
        self.exact = settings.pixel_noise_px == 0

    # --- coordinates -------------------------------------------------------------------------
    def to_y(self, n) -> np.ndarray:
        c = self.basis @ np.asarray(n, dtype=float)
        return c[:2] / c[2]

    def to_n(self, y) -> np.ndarray:
        v = y[0] * self.basis[0] + y[1] * self.basis[1] + self.basis[2]
        return v / np.linalg.norm(v)

    def angular_covariance(self, y, P) -> np.ndarray:
        """The 3 × 3 covariance of the unit normal n(y) for a covariance P of y (rad²)."""
        n = self.to_n(y)
        r = math.sqrt(1.0 + float(y @ y))
        J = (np.eye(3) - np.outer(n, n)) @ self.basis[:2].T / r
        return J @ P @ J.T

    def cone_deg(self, y, P, level: float = CHI2_2_P95) -> float:
        """Half-angle of the region's major axis at the χ²₂ ``level`` (default: 95 %), deg."""
        lam = float(np.max(np.linalg.eigvalsh(self.angular_covariance(y, P))))
        return math.degrees(math.sqrt(max(lam, 0.0) * level))

    def cone_above(self, y, P, bound_deg: float) -> bool:
        """``cone_deg(y, P) > bound_deg``, the same answer in fewer steps: the largest
        eigenvalue of J P Jᵀ is that of P JᵀJ, and JᵀJ = (I − u uᵀ)/r² with u = B₂ n (B₂ the
        basis' first two rows, orthonormal: u = y / r), a closed form for the 2 × 2; within 1e-6 of the
        bound (where the two roundings could differ) :meth:`cone_deg` decides."""
        P = np.asarray(P, dtype=float)
        r2 = 1.0 + float(y @ y)
        u0, u1 = y[0] / math.sqrt(r2), y[1] / math.sqrt(r2)  # B₂ n(y) = y / r
        g00, g01, g11 = (1.0 - u0 * u0) / r2, -u0 * u1 / r2, (1.0 - u1 * u1) / r2
        tr = P[0, 0] * g00 + P[0, 1] * g01 + P[1, 0] * g01 + P[1, 1] * g11
        det = (P[0, 0] * P[1, 1] - P[0, 1] * P[1, 0]) * (g00 * g11 - g01 * g01)
        lam = 0.5 * tr + math.sqrt(max(0.25 * tr * tr - det, 0.0))
        cone = math.degrees(math.sqrt(max(lam, 0.0) * CHI2_2_P95))
        if not math.isfinite(cone) or abs(cone - bound_deg) <= 1e-6 * max(abs(bound_deg), 1e-300):
            return self.cone_deg(y, P) > bound_deg
        return cone > bound_deg

    def too_wide(self, cands) -> bool:
        """``min(cone_deg(c.y, c.C) for c in cands) > max_frame_cone_deg``: every candidate's cone
        wider than the bound (:meth:`cone_above`), the min itself where a covariance is not finite."""
        bound = self.settings.max_frame_cone_deg
        if not all(np.all(np.isfinite(c.C)) for c in cands):
            return min(self.cone_deg(c.y, c.C) for c in cands) > bound
        return all(self.cone_above(c.y, c.C, bound) for c in cands)

    # --- one frame ---------------------------------------------------------------------------
    def candidates(self, p) -> list[Candidate]:
        """The frame's valid decompositions with their covariances (finite differences of y
        and of t/d* through the decomposition, σ = ``pixel_noise_px`` per coordinate). Treat
        the result as read-only: it is answered again for the same frame (the step's fusion
        and the branch test ask for the same), and by one compiled call
        (core/kernels/candidates_kernel) where the kernels serve the estimators and reproduce
        numpy's products on this machine (:func:`~.kernels.blas_products.products_match_numpy`)."""
        p = np.array(p, dtype=float).reshape(-1)
        key = p.tobytes()
        if self._candidates_memo is None or self._candidates_memo[0] != key:
            out = None
            if self._kernel_arguments is not None and p.size == 8 and products_match_numpy():
                out = self._compiled_candidates(p)
            self._candidates_memo = (key, self._reference_candidates(p) if out is None else out)
        return self._candidates_memo[1]

    def _compiled_candidates(self, p) -> list[Candidate] | None:
        """:meth:`_reference_candidates` of the 4-point frame ``p`` from the candidates kernel
        (None where it leaves the frame to the reference): the same y, differences and then the
        same numpy covariances, bit for bit."""
        status, count, ns, ys, margins, ts, grads, t_grads, cal = candidates_kernel.frame_candidates(
            *self._kernel_arguments, p)
        if status == candidates_kernel.EMPTY:
            return []
        if status != OK:
            return None
        return self._with_covariances([(ns[i].copy(), float(margins[i]), ts[i].copy()) for i in range(count)],
                                      [ys[i].copy() for i in range(count)], [grads[i].copy() for i in range(count)],
                                      [t_grads[i].copy() for i in range(count)], [cal[i].copy() for i in range(count)])

    def _reference_candidates(self, p) -> list[Candidate]:
        """:meth:`candidates` in numpy (every case: the kernel's and the others)."""
        batched = p.size == 8  # the kernel's 4 points: the decompositions as arrays, in one call each
        base = self._normals(p, branches=self.estimator.plausible_branches([p])[0] if batched else None)
        if not base:
            return []  # (most frames near the goal: t/d* too small to tell n*)
        h = self.settings.fd_step_px
        images = []
        for j in range(p.size):
            q = p.copy()
            q[j] += h
            images.append(q)
        branches = self.estimator.plausible_branches(images) if batched else [None] * len(images)
        grads = [np.zeros((2, p.size)) for _ in base]
        t_grads = [np.zeros((3, p.size)) for _ in base]
        ys = [self.to_y(n) for n, _, _ in base]
        for j in range(p.size):
            moved = self._normals(images[j], branches=branches[j])
            if len(moved) != len(base):
                return []  # at the edge of validity: the frame is not fused
            for i, (n, _, t) in enumerate(base):
                nearest = max(moved, key=lambda c: float(c[0] @ n))
                grads[i][:, j] = (self.to_y(nearest[0]) - ys[i]) / h
                t_grads[i][:, j] = (nearest[2] - t) / h
        # The calibration's effect: y's derivatives in fx, fy (relative) and u0, v0 (px), scaled
        # by their 1σ uncertainties.
        cal = [np.zeros((2, len(self._calibrated))) for _ in base]
        for j, (est, step, sigma) in enumerate(self._calibrated):
            moved = self._normals(p, est)
            if len(moved) != len(base):
                return []
            for i, (n, _, _) in enumerate(base):
                nearest = max(moved, key=lambda c: float(c[0] @ n))[0]
                cal[i][:, j] = (self.to_y(nearest) - ys[i]) * (sigma / step)
        return self._with_covariances(base, ys, grads, t_grads, cal)

    def _with_covariances(self, base, ys, grads, t_grads, cal) -> list[Candidate]:
        """The candidates of the normals ``base`` ((n, margin, t/d*) each) from their y, ∂y/∂p̄,
        ∂(t/d*)/∂p̄ and calibration columns: C = σ² J Jᵀ, C_cal = K Kᵀ, and tᵀC_t⁻¹t."""
        s2 = self.settings.pixel_noise_px ** 2
        out = []
        for (n, m, t), y, g, gt, k in zip(base, ys, grads, t_grads, cal):
            # How far the translation t/d* stands out of its own noise (χ²₃; 0 if singular).
            Ct = s2 * (gt @ gt.T)
            try:
                chi2_t = float(t @ np.linalg.solve(Ct, t))
            except np.linalg.LinAlgError:
                chi2_t = 0.0
            out.append(Candidate(n, y, s2 * (g @ g.T), m, k @ k.T, chi2_t if math.isfinite(chi2_t) else 0.0))
        return out

    def _calibration_estimators(self) -> list[tuple[HomographyEstimator, float, float]]:
        """(estimator with one intrinsic stepped, the step, that intrinsic's 1σ) for fx, fy
        (relative) and u0, v0 (px); none when the settings state no calibration uncertainty."""
        s, A = self.settings, self.estimator.A
        out = []
        for row, col, sigma in ((0, 0, s.focal_uncertainty), (1, 1, s.focal_uncertainty),
                                (0, 2, s.principal_point_uncertainty_px), (1, 2, s.principal_point_uncertainty_px)):
            if sigma == 0:
                continue
            step = 1e-4 if col < 2 else 1e-2
            Ap = np.array(A, dtype=float)
            Ap[row, col] = Ap[row, col] * (1.0 + step) if col < 2 else Ap[row, col] + step
            out.append((self.estimator.with_intrinsics(Ap), step, sigma))
        return out

    def _normals(self, p, est: HomographyEstimator | None = None,
                 branches=None) -> list[tuple[np.ndarray, float, np.ndarray]]:
        """(unit n*, visibility margin, t/d*) of the valid decompositions of ``p`` by ``est``
        (default: the loop's), unmemoised (the estimator's memo holds the step's images).
        ``branches``: the loop's estimator's :meth:`~HomographyEstimator.plausible_branches`
        entry for ``p`` when the caller decomposed it (the same solutions, as arrays)."""
        est = est or self.estimator
        if branches is not None:
            count, ns, ts, margins = branches
            solutions = [(ns[k], ts[k], float(margins[k]), None) for k in range(count)]
        else:
            try:
                d = est.plausible_decomposition(p)
            except ValueError:
                return []
            solutions = [(s.n_star, s.t, s.margin, s) for s in d.solutions]
        out = []
        m_cur = None
        for n_star, t, margin, s in solutions:
            n = np.asarray(n_star, dtype=float)
            if not np.all(np.isfinite(n)) or float(n @ self.n_prior) <= 0.05:
                continue
            if float(np.linalg.norm(t)) < self.settings.min_translation:
                return []  # n* is not determined by such a frame (and a calibration error fakes one)
            if s is None and not math.isfinite(margin):  # the solution object the margin needs
                return self._normals(p, est)
            if not math.isfinite(margin):
                if m_cur is None:
                    m_cur = np.column_stack([p.reshape(-1, 2), np.ones(p.size // 2)]) @ est.A_inv.T
                margin = visibility_margin(s, est.goal_normalized, m_cur)
            out.append((n / np.linalg.norm(n), float(margin), np.asarray(t, dtype=float).reshape(3)))
        return out


__all__ = ["FrameCandidates"]
