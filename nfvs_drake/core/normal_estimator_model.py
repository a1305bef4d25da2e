"""The n* estimator's model (nfvs_drake.core.normal_estimation): its settings, the layout of
its state vector, one frame's candidates and the small 2 × 2 algebra of gnomonic
coordinates. Units: normals are unit vectors in the goal frame F*, cones in deg, pixel noise
in px."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

CHI2_2_P95 = 5.991464547107979  # χ²₂ 95 % quantile
CHI2_2_P999 = 13.815510557964274  # χ²₂ 99.9 % quantile
CHI2_3_P999 = 16.26623619623813  # χ²₃ 99.9 % quantile
# A candidate whose visibility margin (normalised coordinates) is at most this is about to stop
# being a valid decomposition (the controller's BRANCH_MARGIN).
VALIDITY_MARGIN = 1e-3

# Rows of the estimator's state vector (a Drake discrete state group).
TRACKS = (slice(0, 5), slice(5, 10))  # per track: Λ (xx, xy, yy), η (x, y)
USE, EVIDENCE, FRAMES, T_LAST, SEEN = 10, 11, 12, 13, 14  # in-use track, E, frames fused, last time, frames seen
LAST = slice(15, 23)  # the last frame considered (8, px)
FUSED = (23, 24)  # candidates fused per track
LAST_C = (slice(25, 28), slice(28, 31))  # per track: the covariance of its last candidate (xx, xy, yy)
NIS_SUM, NIS_COUNT = (31, 32), (33, 34)  # per track: Σ νᵀS⁻¹ν of the candidates it was given, and their number
CALIB_C = (slice(35, 38), slice(38, 41))  # per track: its last candidate's covariance from the calibration (xx, xy, yy)
STATE_SIZE = 41


@dataclasses.dataclass(frozen=True)
class NormalEstimatorSettings:
    """The estimator's parameters (scenario section ``normal_estimator``)."""

    pixel_noise_px: float = 0.2  # σ of each measured feature coordinate, px (0: exact features)
    prior_cone_deg: float = 30.0  # the prior's 95 % cone, deg
    frame_interval_s: float = 0.0  # fuse at most one frame per this interval (continuous camera), s
    evidence_allowance: float = 2.0  # δ per fused frame
    evidence_threshold: float = 20.0  # τ
    max_frame_cone_deg: float = 45.0
    outlier_chi2: float = CHI2_2_P999  # a candidate farther than this from its track is not fused
    fd_step_px: float = 1e-3
    # Frames with ‖x_f/d*‖ below this are not fused: a pure rotation determines no n*, and an
    # intrinsics error shows a fictitious small translation whose "normal" looks precise.
    min_translation: float = 0.02
    # A re-plan within a branch: the plan's normal outside the estimate's χ²₂ region of this level
    # (18.42: probability 1e-4) and more than min_replan_deg from it.
    replan_chi2: float = 18.420680743952367
    min_replan_deg: float = 2.0
    # Whether the estimate re-plans within its branch at all (off by default: with an intrinsics
    # error a pure rotation decomposes into a fictitious normal that drifts slowly and looks
    # precise; re-planning with it made task 1 with a 3 % focal error time out).
    replan_within_branch: bool = False
    # The calibration's own uncertainty (1σ): relative focal lengths and principal point, px. Its
    # effect on a decomposed normal is a bias common to successive frames, which fusing does not
    # average away: it is added to the estimate's covariance for the re-plan test.
    focal_uncertainty: float = 0.02
    principal_point_uncertainty_px: float = 2.0
    # A re-plan within a branch needs at least this many frames fused into the track (one frame
    # cannot show that its normal is constant).
    min_replan_frames: int = 3

    def __post_init__(self):
        if not (math.isfinite(self.pixel_noise_px) and self.pixel_noise_px >= 0):
            raise ValueError(f"normal_estimator.pixel_noise_px must be zero (exact features) or positive, "
                             f"got {self.pixel_noise_px}")
        for name in ("prior_cone_deg", "evidence_threshold", "max_frame_cone_deg",
                     "outlier_chi2", "fd_step_px", "replan_chi2"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"normal_estimator.{name} must be a positive number, got {v}")
        for name in ("frame_interval_s", "evidence_allowance", "min_translation", "min_replan_deg",
                     "focal_uncertainty", "principal_point_uncertainty_px", "min_replan_frames"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"normal_estimator.{name} must be zero or positive, got {v}")


@dataclasses.dataclass(frozen=True)
class Candidate:
    """One valid decomposition of a frame: unit normal n (goal frame), gnomonic y (2), its
    covariance C (2 × 2) and visibility margin."""

    n: np.ndarray
    y: np.ndarray
    C: np.ndarray
    margin: float
    C_calibration: np.ndarray  # (2 × 2) of y from the calibration's uncertainty
    translation_chi2: float = math.inf  # tᵀC_t⁻¹t: the translation t/d* against its own pixel noise (χ²₃)


@dataclasses.dataclass(frozen=True)
class NormalStep:
    """What :meth:`NormalEstimator.step` did with one frame: the new state, the event
    (None, ``"evidence"`` or ``"invalid"``: the tracks swapped) and the frame's evidence
    increment ℓ_use − ℓ_other (NaN when nothing was fused)."""

    state: np.ndarray
    event: str | None
    increment: float


def gnomonic_basis(n_p: np.ndarray) -> np.ndarray:
    """Rows e1, e2, e3 = n_p of an orthonormal basis."""
    e3 = n_p / np.linalg.norm(n_p)
    a = np.array([1.0, 0.0, 0.0]) if abs(e3[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = a - (a @ e3) * e3
    e1 /= np.linalg.norm(e1)
    return np.array([e1, np.cross(e3, e1), e3])


def track_info(state, k):
    s = state[TRACKS[k]]
    return np.array([[s[0], s[1]], [s[1], s[2]]]), s[3:5]


def set_track_info(state, k, L, eta):
    state[TRACKS[k]] = [L[0, 0], 0.5 * (L[0, 1] + L[1, 0]), L[1, 1], eta[0], eta[1]]


def quad_logdet(nu, S):
    """(νᵀS⁻¹ν, ln det S) for a 2 × 2 S."""
    det = S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]
    if not det > 0:
        return math.inf, math.inf
    q = (S[1, 1] * nu[0] ** 2 - (S[0, 1] + S[1, 0]) * nu[0] * nu[1] + S[0, 0] * nu[1] ** 2) / det
    return float(q), float(math.log(det))


def inverse2(M):
    det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    return np.array([[M[1, 1], -M[0, 1]], [-M[1, 0], M[0, 0]]]) / det


def chi2_quantile(dof: int, z: float = 3.090232306167813) -> float:
    """The χ² quantile of ``dof`` degrees of freedom at the standard normal quantile ``z``
    (default: 0.999), by the Wilson–Hilferty cube approximation (relative error < 1e-2 from
    2 dof on)."""
    k = float(dof)
    a = 2.0 / (9.0 * k)
    return k * (1.0 - a + z * math.sqrt(a)) ** 3


__all__ = ["CALIB_C", "CHI2_2_P95", "CHI2_2_P999", "CHI2_3_P999", "EVIDENCE", "FRAMES", "NIS_COUNT", "NIS_SUM", "STATE_SIZE", "Candidate",
           "NormalEstimatorSettings", "NormalStep", "chi2_quantile",
           "gnomonic_basis", "inverse2", "quad_logdet", "set_track_info", "track_info"]
