"""Homography estimation against a fixed goal image (section 2): the estimate of one image
pair and the choice between the two physically valid decompositions (footnote 2).

The steps are those of :mod:`nfvs_drake.core.homography` (the reference); by default one
compiled call (:mod:`nfvs_drake.core.kernels.homography_kernel`) does them all, and the
reference runs only to word the error of degenerate input (``NFVS_DRAKE_KERNELS=numpy``
uses the reference throughout).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .camera_model import check_intrinsics, normalized_coordinates
from .homography import (
    HomographySolution,
    _dlt,
    _nearest_rotation_solution,
    _prepare,
    decompose_euclidean_homography,
    euclidean_homography,
)
from .kernels import homography_kernel, kernels_enabled, small_linalg
from .kernels.status_codes import OK


@dataclasses.dataclass(frozen=True)
class HomographyEstimate:
    """Everything the paper extracts from one image pair (section 2)."""

    G: np.ndarray  # projective homography (eq. 10), ‖G‖_F = 1
    H: np.ndarray  # Euclidean homography (eq. 5)
    alphas: np.ndarray  # depth ratios α_i = z_i*/z_i (eq. 5)
    R: np.ndarray  # rotation goal → current
    t: np.ndarray  # x_f / d*
    n_star: np.ndarray  # plane normal in the goal frame (prior when t = 0)
    gamma: float  # distance ratio d/d* (eq. 55) = det H
    solutions: tuple[HomographySolution, ...]  # all physically valid candidates


def select_solution(solutions, n_prior) -> HomographySolution:
    """Pick the solution whose n* is closest to ``n_prior`` (paper, footnote 2)."""
    n_prior = np.asarray(n_prior, dtype=float)
    if len(solutions) == 2:  # the usual case, without the general path's calls
        a, b = solutions  # max() semantics: the first unless the second is strictly nearer
        return b if float(b.n_star @ n_prior) > float(a.n_star @ n_prior) else a
    if not solutions:
        raise ValueError(
            "homography decomposition: no physically valid solution (points not in front of both "
            "cameras); check the correspondences and the camera intrinsics"
        )
    if len(solutions) == 1:  # one valid branch, or a pure rotation (n* undetermined: NaN)
        s = solutions[0]
        if not any(x != x for x in np.asarray(s.n_star, dtype=float).tolist()):
            return s
        return HomographySolution(R=s.R, t=s.t, n_star=n_prior / np.linalg.norm(n_prior))
    return max(solutions, key=lambda s: float(s.n_star @ n_prior))


# A branch whose plane normal n* lies farther than this from the prior normal is not
# physically plausible: it is the signature of a calibration error. An aspect-ratio error
# makes H = A_est⁻¹ A R A⁻¹ A_est non-rigid, and its decomposition then shows a fictitious
# translation whose normal lies almost in the image plane (82° from the optical axis for
# task 1 with ±1 % focal errors). A target the goal camera sees and detects is seen at well
# under 70° from its normal.
PLAUSIBLE_NORMAL_DEG = 70.0


class HomographyEstimator:
    """Homography estimation against a fixed goal image (the goal-side work done once).

    ``estimate(pixels)`` returns the :class:`HomographyEstimate` of
    :func:`homography_from_pixels` for the current pixels. Branches whose n* is more than
    ``max_normal_deviation_deg`` from ``n_prior`` are discarded (:data:`PLAUSIBLE_NORMAL_DEG`);
    when none is left the image is answered as a rotation (t = 0, n* undetermined), as
    :func:`~nfvs_drake.core.homography.decompose_euclidean_homography` does when no branch is
    valid.
    """

    def __init__(self, goal_pixels, A, n_prior, max_normal_deviation_deg: float = PLAUSIBLE_NORMAL_DEG):
        self.A = check_intrinsics(A)
        n_prior = np.asarray(n_prior, dtype=float).reshape(3)
        if not np.all(np.isfinite(n_prior)) or np.linalg.norm(n_prior) == 0.0:
            raise ValueError("homography: the prior normal n* must be a finite non-zero 3-vector")
        self.n_prior = n_prior
        self._n_prior_unit = n_prior / np.linalg.norm(n_prior)
        self._cos_max = float(np.cos(np.radians(max_normal_deviation_deg)))
        self._goal = _prepare("goal_pixels", goal_pixels)
        self.goal_normalized = np.ascontiguousarray(normalized_coordinates(self.A, self._goal[0]))  # C order
        self.A_inv = np.linalg.inv(self.A)
        self._recent: dict[bytes, Decomposition] = {}  # the last few images
        # (The kernels compile or load at the first call; the entry points — the CLI, run(),
        # campaign workers — warm them up first: nfvs_drake.core.kernels.warm_up.)
        self._compiled = kernels_enabled() and self._goal[0].shape == (4, 2)

    def with_intrinsics(self, A) -> HomographyEstimator:
        """The same estimator (goal image, prior, plausibility bound) for other intrinsics ``A``
        (3 × 3): the n* estimator's sensitivity of a decomposition to the calibration."""
        return HomographyEstimator(self._goal[0], A, self.n_prior, math.degrees(math.acos(self._cos_max)))

    @property
    def compiled(self) -> bool:
        """Whether the compiled kernels serve this estimator (and the tracking law using it)."""
        return self._compiled

    def kernel_arguments(self) -> tuple:
        """The goal image and calibration as the decomposition kernel takes them (Hartley's T
        and points of the goal image, its normalised coordinates, A, A⁻¹)."""
        return self._goal[1], self._goal[2], self.goal_normalized, self.A, self.A_inv

    def plausibility_bound(self) -> tuple:
        """(the unit prior normal, cos of the largest deviation a plausible n* may have): the
        bound of :meth:`_plausible`, for a kernel that decomposes and filters in one call."""
        return self._n_prior_unit, self._cos_max

    def _plausible_rows(self, count: int, ns) -> list[int]:
        """The rows k < ``count`` of the normals ``ns`` within the plausibility bound."""
        return [k for k in range(count) if float(ns[k] @ self._n_prior_unit) >= self._cos_max]

    def estimate(self, pixels, n_prior=None) -> HomographyEstimate:
        """The estimate for ``pixels``, with the branch whose n* is nearest to ``n_prior``
        (default: the estimator's prior). The decompositions of the last few images are
        reused (held camera frames, integrator stages, events). Treat the result as read-only."""
        d = self.decomposition(pixels)
        sols = d.solutions
        best = select_solution(sols, self.n_prior if n_prior is None else n_prior)
        return HomographyEstimate(G=d.G, H=d.H, alphas=d.alphas, R=best.R, t=best.t, n_star=best.n_star,
                                  gamma=d.gamma, solutions=sols)

    def decomposition(self, pixels) -> Decomposition:
        """The :class:`Decomposition` of ``pixels``, memoised over the last few images. Read-only."""
        return self._memoised(pixels)

    def remember(self, pixels, kernel_result) -> Decomposition:
        """:meth:`decomposition` of ``pixels`` (8, px) where the caller has run the decomposition
        kernel on them itself: ``kernel_result`` is ``homography_kernel._decompose``'s tuple (status
        OK) for these pixels and this estimator's :meth:`kernel_arguments` — the same
        Decomposition, memoised alike (a compiled loop evaluation decomposes inside its own call)."""
        return self._memoised(pixels, kernel_result)

    def _memoised(self, pixels, kernel_result=None) -> Decomposition:
        key = np.asarray(pixels, dtype=float).tobytes()
        d = self._recent.get(key)
        if d is None:
            if len(self._recent) >= 4:  # a few images: integrator stages and events interleave
                self._recent.pop(next(iter(self._recent)))
            d = self._plausible(self._decompose(pixels) if kernel_result is None
                                else self._of_kernel(homography_kernel.HomographyDecomposition._make(kernel_result)))
            self._recent[key] = d
        return d

    def plausible_decomposition(self, pixels) -> Decomposition:
        """The :class:`Decomposition` of ``pixels`` without the memo (for images that are not
        the loop's own, e.g. the finite differences of the n* estimator)."""
        return self._plausible(self._decompose(pixels))

    def plausible_branches(self, images) -> list:
        """For each image of ``images`` (m, 8 or m, 4, 2, px), what :meth:`plausible_decomposition`
        gives as arrays — (count, ns (count, 3), ts (count, 3), margins (count)) of its
        plausible solutions, in their order — or None where that image needs the Python path
        (a case the kernel leaves to the reference, or no plausible branch: the caller then
        calls :meth:`plausible_decomposition` for it). One compiled call for all the images
        (the n* estimator's finite differences decompose 9 images a frame)."""
        P = np.ascontiguousarray(np.asarray(images, dtype=float).reshape(-1, 4, 2))
        if not self._compiled:
            return [None] * len(P)
        status, _, _, _, count, _, ts, ns, margins = homography_kernel.decompose_batch(*self.kernel_arguments(), P)
        out = []
        for i in range(len(P)):
            if status[i] != OK:
                out.append(None)
                continue
            keep = self._plausible_rows(count[i], ns[i])
            if not keep:
                out.append(None)  # answered as a rotation by _plausible
            elif len(keep) == count[i]:
                out.append((int(count[i]), ns[i], ts[i], margins[i]))
            else:
                idx = np.array(keep)
                out.append((len(keep), np.ascontiguousarray(ns[i][idx]), np.ascontiguousarray(ts[i][idx]),
                            np.ascontiguousarray(margins[i][idx])))
        return out

    def _plausible(self, d: Decomposition) -> Decomposition:
        """``d`` without the branches whose n* is implausibly far from the prior (see
        PLAUSIBLE_NORMAL_DEG); a rotation when none is left."""
        a = d.arrays
        if a is not None:
            keep = self._plausible_rows(a.count, a.ns)
            if len(keep) == a.count:
                return d
            if keep:
                idx = np.array(keep)
                Rs, ts, ns, margins = (np.ascontiguousarray(x[idx]) for x in (a.Rs, a.ts, a.ns, a.margins))
                return Decomposition(d.G, d.H, d.alphas, None, a._replace(count=len(keep), Rs=Rs, ts=ts, ns=ns,
                                                                          margins=margins))
            return Decomposition(d.G, d.H, d.alphas, [_nearest_rotation_solution(d.H)], None)
        sols = d.solutions
        kept = [s for s in sols if not np.all(np.isfinite(s.n_star)) or float(s.n_star @ self._n_prior_unit) >= self._cos_max]
        if len(kept) == len(sols):
            return d
        return Decomposition(d.G, d.H, d.alphas, kept or [_nearest_rotation_solution(d.H)], None)

    @staticmethod
    def _of_kernel(k) -> Decomposition:
        return Decomposition(k.G, k.H, k.alphas, None, k)  # the kernel's HomographyDecomposition (status OK)

    def _decompose(self, pixels) -> Decomposition:
        p = np.asarray(pixels, dtype=float)
        if self._compiled and p.size == 8:  # the kernel is for 4 points; anything else goes to the reference
            p = np.ascontiguousarray(p.reshape(4, 2))
            k = homography_kernel.decompose(*self.kernel_arguments(), p)
            if k.status == OK:
                return self._of_kernel(k)
            # Degenerate input (the reference raises with the words for it) or a case left to it.
        current = _prepare("pixels", pixels)
        G = _dlt(self._goal, current)
        m = np.column_stack([current[0], np.ones(len(current[0]))]) @ self.A_inv.T
        H, alphas = euclidean_homography(G, self.A, self.goal_normalized)
        return Decomposition(G, H, alphas, decompose_euclidean_homography(H, self.goal_normalized, m), None)


class Decomposition:
    """One image's homography G, H, α_i, γ = det H and its physically valid solutions —
    as the kernel's stacked result ``arrays`` (a
    :class:`~nfvs_drake.core.kernels.homography_kernel.HomographyDecomposition`: count, Rs, ts,
    ns, margins; None when the reference decomposed), and as :class:`HomographySolution`
    objects (``solutions``, made on first use)."""

    __slots__ = ("G", "H", "alphas", "gamma", "arrays", "_solutions")

    def __init__(self, G, H, alphas, solutions, arrays):
        self.G, self.H, self.alphas, self.arrays = G, H, alphas, arrays
        self.gamma = float(small_linalg.det3(H))
        self._solutions = None if solutions is None else tuple(solutions)

    @property
    def solutions(self) -> tuple[HomographySolution, ...]:
        if self._solutions is None:
            a = self.arrays
            self._solutions = tuple(HomographySolution(R=a.Rs[k], t=a.ts[k], n_star=a.ns[k], margin=float(a.margins[k]))
                                    for k in range(a.count))
        return self._solutions


def homography_from_pixels(pixels, goal_pixels, A, n_prior) -> HomographyEstimate:
    """Estimate G, H, α_i, R, x_f/d*, n* and γ from the two images of the 4 points.

    ``pixels``/``goal_pixels``: (4, 2) or (8,) in px; ``A``: intrinsics (eq. 9);
    ``n_prior``: best guess of n* (goal frame) used to pick between the two physically
    valid decompositions. Raises ``ValueError`` on degenerate input.
    """
    return HomographyEstimator(goal_pixels, A, n_prior).estimate(pixels)


__all__ = ["Decomposition", "HomographyEstimate", "HomographyEstimator", "homography_from_pixels", "select_solution"]
