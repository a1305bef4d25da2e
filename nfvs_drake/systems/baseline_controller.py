"""Baseline regulation controllers (IBVS, PBVS, 2.5D) with the ports of AdaptiveHomographyController.

Each is a drop-in replacement in the diagrams: the same inputs (``features`` px,
``upsilon_d``, ``upsilon_d_dot`` — the last two are ignored, these laws regulate to the goal
image directly; ``n_star``, the reference normal of the decomposition, defaults to the
prior when unconnected) and the same outputs. Besides ``camera_twist`` the outputs hold the common
yardstick of the paper, relative to the goal: ``e_v`` = p_e − p_e* (eq. 37 with Υ_d = Υ*),
``e_omega`` = Θ (eq. 36 with Θ_d = 0), ``upsilon``, ``alpha1``, ``gamma`` from the homography,
``saturation``, ``z1_hat`` (the fixed depth estimate the law uses, m) and ``branch_normal``
(n* of the decomposition used: the one nearest the prior, at every evaluation) and
``branch_switch_count`` (always 0: no branch is tracked). No state.
The laws and their sources are in :mod:`nfvs_drake.baseline_laws`.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from ..core.baseline_laws import hybrid_twist, ibvs_twist, pbvs_twist
from ..core.camera_model import check_intrinsics, normalized_coordinates
from ..core.homography_estimator import HomographyEstimator
from ..core.kernels import baseline_kernel
from ..core.kernels.lapack_routines import checked_addresses
from ..core.kernels.status_codes import OK
from ..core.normal_estimator_model import STATE_SIZE
from ..core.pose_image_map import PoseImageMap
from ..core.rotations import axis_angle_from_rotation, axis_angle_from_terms
from ..core.time_scaling import saturate_twist
from ..kinds import ControllerKind, IbvsDepth, IbvsInteraction, parse_kind
from .cached_value import declare_object_cache
from .log_record import LogRecord

# A baseline fuses no n* estimate: its n_star_estimator output is NaN (nfvs_drake.core.normal_estimation).
NO_ESTIMATOR = np.full(STATE_SIZE, np.nan)


class BaselineController(LeafSystem):
    """IBVS, PBVS or 2.5D (``kind``: a :class:`~nfvs_drake.kinds.ControllerKind` other than
    ``nf``, or its spelling) camera-twist regulation from pixels.

    ``gain`` λ (1/s); ``depth_m``: estimate of the goal depth z1* of point 1 (m), from which
    the goal depths of all points follow with the prior plane normal; ``interaction``
    (IBVS): ``current`` | ``desired`` | ``mean``; ``depth`` (IBVS): ``goal`` (Z = Z*),
    ``estimated`` (Z_i = Z_i*/α_i from the homography) or ``true`` (an extra input
    ``point_depths``, m — ground truth, for closed-form checks only). ``v_max_mps`` /
    ``omega_max_radps`` saturate the twist as a whole vector.
    """

    def __init__(self, kind, A, goal_features, n_star_prior, *, gain: float = 1.0, depth_m: float = 0.4,
                 interaction=IbvsInteraction.CURRENT, depth=IbvsDepth.ESTIMATED, v_max_mps=None,
                 omega_max_radps=None):
        super().__init__()
        kind = parse_kind(ControllerKind, kind, "baseline controller kind")
        if kind == ControllerKind.NF:
            raise ValueError("BaselineController: kind 'nf' is the paper's controller (AdaptiveHomographyController)")
        interaction = parse_kind(IbvsInteraction, interaction, "IBVS interaction")
        depth = parse_kind(IbvsDepth, depth, "IBVS depth")
        if not (gain > 0 and depth_m > 0):
            raise ValueError("baseline gain and depth estimate must be positive")
        self.kind, self.gain, self.depth_m = kind, float(gain), float(depth_m)
        self.interaction, self.depth = interaction, depth
        self.A = check_intrinsics(A)
        self.goal_features = np.asarray(goal_features, dtype=float).reshape(8)
        self.n_prior = np.asarray(n_star_prior, dtype=float) / np.linalg.norm(n_star_prior)
        self.v_max, self.omega_max = v_max_mps, omega_max_radps
        self._estimator = HomographyEstimator(self.goal_features.reshape(4, 2), self.A, self.n_prior)
        self.m_star = self._estimator.goal_normalized
        # Goal depths Z_i* = d*/(n*ᵀ m_i*) with d* from the estimate of Z_1*.
        d_star = self.depth_m * (self.n_prior @ self.m_star[0])
        self.Z_star = d_star / (self.m_star @ self.n_prior)
        self.d_star = d_star
        # The IBVS twist compiled (core/kernels/baseline_kernel.py: numpy's own LAPACK, the same
        # twist bit for bit) where this process's check says so; else the reference.
        self._ibvs_kernel = self._gesv = self._ddot = None
        ad = checked_addresses()
        if ad is not None:
            self._gesv, self._ddot = ad["dgesv"], ad["cblas_ddot"]
            if kind == ControllerKind.IBVS:
                self._ibvs_kernel = (ad["dgesdd"], ad["cblas_dgemm"], ad["cblas_dgemv"])
        self._xy_star, self._A_c = np.ascontiguousarray(self.m_star[:, :2]), np.ascontiguousarray(self.A, dtype=float)
        self._features = self.DeclareVectorInputPort("features", 8)
        self.DeclareVectorInputPort("upsilon_d", 6)
        self.DeclareVectorInputPort("upsilon_d_dot", 6)
        self._n_star = self.DeclareVectorInputPort("n_star", 3)
        self._depths = (self.DeclareVectorInputPort("point_depths", 4)
                        if (kind == ControllerKind.IBVS and depth == IbvsDepth.TRUE) else None)
        deps = {self.all_input_ports_ticket()}
        self._law = declare_object_cache(self, "baseline law", self._compute, deps)
        self._memo: tuple | None = None  # (image, n*) and the outputs of the last law_memoised()

        record = LogRecord(self)
        for name, size in [("camera_twist", 6), ("e_v", 3), ("e_omega", 3), ("upsilon", 6), ("alpha1", 1),
                           ("gamma", 1), ("saturation", 1), ("branch_normal", 3), ("branch_candidate", 3),
                           ("branch_switch_count", 1), ("z1_hat", 1), ("n_star_estimator", STATE_SIZE)]:
            record.output(name, size, lambda r, key=name: r[key], deps, source=self._law)
        record.declare(deps)

    @property
    def fusable(self) -> bool:
        """Whether the law is a function of the image and n* alone (not of the station's true
        point depths: IBVS with ``depth: true``) — what the fused free-flying loop needs."""
        return self._depths is None

    def _compute(self, context):
        n_star = self._n_star.Eval(context) if self._n_star.HasValue(context) else None
        return self.law(self._features.Eval(context), n_star,
                        self._depths.Eval(context) if self._depths is not None else None)

    def law_memoised(self, p, n_star) -> dict:
        """:meth:`law` of ``p`` and ``n_star`` (no true depths), answered from the last call for
        the same values (a pure function of them: a held frame is asked at every derivative
        evaluation of its frame period)."""
        key = (np.asarray(p, dtype=float).tobytes(), np.asarray(n_star, dtype=float).tobytes())
        if self._memo is None or self._memo[0] != key:
            self._memo = (key, self.law(p, n_star, None))
        return self._memo[1]

    def law(self, features, n_star, depths) -> dict:
        """The outputs (by port name) for the measured ``features`` (8, px), the planner's
        ``n_star`` (the decomposition branch nearest it; None: the prior) and, for IBVS with
        ``depth: true``, the true point ``depths`` (4, m)."""
        p = np.asarray(features, dtype=float).reshape(4, 2)
        est = self._estimator.estimate(p, n_star)
        m = self._normalized(p)
        if self.kind == ControllerKind.IBVS:
            if self.depth == IbvsDepth.TRUE:
                Z = depths
            elif self.depth == IbvsDepth.ESTIMATED:
                Z = self.Z_star / est.alphas
            else:
                Z = self.Z_star
            twist = self._ibvs_twist(m[:, :2], Z)
        elif self.kind == ControllerKind.PBVS:
            twist = pbvs_twist(est.R, est.t, self.d_star, self.gain)
        else:
            twist = hybrid_twist(m[0], self.m_star[0], est.alphas[0], est.R, self.Z_star[0], self.gain)
        v, w, s = saturate_twist(twist[:3], twist[3:], self.v_max, self.omega_max)
        theta = self._axis_angle(est.R)
        upsilon = PoseImageMap.upsilon_from(p.reshape(8), est.alphas[0], theta)
        e_v = upsilon[:3] - np.array([self.goal_features[0], self.goal_features[1], 0.0])
        return {"camera_twist": np.concatenate([v, w]), "e_v": e_v, "e_omega": theta, "upsilon": upsilon,
                "alpha1": est.alphas[0], "gamma": est.gamma, "saturation": s, "z1_hat": self.depth_m,
                "branch_normal": est.n_star, "branch_candidate": est.n_star, "branch_switch_count": 0.0,
                "n_star_estimator": NO_ESTIMATOR}

    def _axis_angle(self, R) -> np.ndarray:
        """Θ of the estimate's rotation (eqs. 17–18), as the reference
        (:func:`~nfvs_drake.core.rotations.axis_angle_from_rotation`) computes it: its checks,
        sin θ μ, its norm and cos θ compiled (``baseline_kernel.rotation_terms``), θ by numpy's
        arctan2, on the reference's two lower branches; its branch near π, and anything that is
        not clearly a rotation, by the reference."""
        if self._ddot is not None:
            ok, s_vec, s, c = baseline_kernel.rotation_terms(self._ddot, np.ascontiguousarray(R, dtype=float))
            if ok:
                below_pi = axis_angle_from_terms(s_vec, s, c)
                if below_pi is not None:
                    return below_pi
        return axis_angle_from_rotation(R)

    def _normalized(self, p) -> np.ndarray:
        """m_i = A⁻¹ p_i (eq. 8, (4, 3)): compiled (numpy's solve, the same bits) or the reference."""
        if self._gesv is not None:
            status, m = baseline_kernel.normalized_coordinates(self._gesv, self._A_c, np.ascontiguousarray(p, dtype=float))
            if status == OK:
                return m
        return normalized_coordinates(self.A, p)

    def _ibvs_twist(self, xy, Z) -> np.ndarray:
        """v_c = −λ L̂⁺ (s − s*) for the normalised points ``xy`` (4, 2) at depths ``Z`` (m): the
        one place IBVS chooses between the compiled kernel and the reference
        (:func:`~nfvs_drake.core.baseline_laws.ibvs_twist`, which also raises, with the words)."""
        Z = np.asarray(Z, dtype=float)
        if self._ibvs_kernel is not None and Z.shape == (len(xy),):
            status, twist = baseline_kernel.ibvs_twist(
                *self._ibvs_kernel, np.ascontiguousarray(xy, dtype=float), self._xy_star, np.ascontiguousarray(Z),
                self.Z_star, self.gain, baseline_kernel.INTERACTIONS.index(self.interaction.value))
            if status == OK:
                return twist
        return ibvs_twist(xy, self.m_star[:, :2], Z, self.Z_star, self.gain, self.interaction.value)


__all__ = ["BaselineController"]
