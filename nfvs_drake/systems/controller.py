"""AdaptiveHomographyController: the tracking controller of section 4 (eqs. 36–42)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ..core.camera_model import check_intrinsics
from ..core.homography import HomographyEstimator
from ..core.time_scaling import saturate_twist
from ..core.tracking_law import TrackingGains, tracking_law
from .cached_value import declare_object_cache


class AdaptiveHomographyController(LeafSystem):
    """Camera twist (v_c, ω_c) from pixels and the planner's Υ_d, Υ̇_d (eqs. 40–41).

    The only measurement is the 8-vector of pixel features; R, α_1 and γ come from the
    homography between the current and goal images (eq. 10) decomposed with the prior n*.
    No ground-truth pose enters this system.

    Ports:
      inputs ``features`` (8, px), ``upsilon_d`` (6), ``upsilon_d_dot`` (6).
      outputs ``camera_twist`` (6: v_c m/s then ω_c rad/s, camera frame — the paper's
      order, not Drake's [ω; v]), ``e_v`` (3, eq. 37), ``e_omega`` (3, rad, eq. 36),
      ``upsilon`` (6, eq. 11), ``alpha1`` (1, eq. 5), ``gamma`` (1, d/d*, eq. 55),
      ``z1_hat`` (1, m), ``saturation`` (1, factor applied to the twist, 1 = none).
    State: continuous ẑ1* (1, m), updated by eq. (42).

    Optional ``v_max_mps`` / ``omega_max_radps`` saturate the commanded twist as a whole
    vector (direction kept) so a large tracking error cannot exceed a robot's limits; the
    adaptation (42) uses the unsaturated law, for which V̇2 ≤ 0 holds.
    """

    def __init__(self, A, goal_features, n_star_prior, gains: TrackingGains, z1_hat_initial_m: float,
                 v_max_mps: float | None = None, omega_max_radps: float | None = None):
        super().__init__()
        if not z1_hat_initial_m > 0:
            raise ValueError(f"the initial depth estimate ẑ1*(0) must be positive (m), got {z1_hat_initial_m}")
        self.A = check_intrinsics(A)
        self.goal_features = np.asarray(goal_features, dtype=float).reshape(8)
        self.n_star_prior = np.asarray(n_star_prior, dtype=float).reshape(3)
        self.gains = gains
        self._estimator = HomographyEstimator(self.goal_features.reshape(4, 2), self.A, self.n_star_prior)
        self.v_max, self.omega_max = v_max_mps, omega_max_radps
        self._features = self.DeclareVectorInputPort("features", 8)
        self._yd = self.DeclareVectorInputPort("upsilon_d", 6)
        self._yd_dot = self.DeclareVectorInputPort("upsilon_d_dot", 6)
        self.z1_hat_initial_m = float(z1_hat_initial_m)
        self.DeclareContinuousState(BasicVector([self.z1_hat_initial_m]))
        deps = {self.all_input_ports_ticket(), self.xc_ticket()}
        self._law = declare_object_cache(self, "tracking law", self._compute, deps)

        def out(name, size, fn, prereq=deps):
            self.DeclareVectorOutputPort(name, size, lambda c, o: o.SetFromVector(np.atleast_1d(fn(self._law.Eval(c)))),
                                         prerequisites_of_calc=prereq)

        out("camera_twist", 6, lambda r: r["twist"])
        out("e_v", 3, lambda r: r["law"].e_v)
        out("e_omega", 3, lambda r: r["law"].e_omega)
        out("upsilon", 6, lambda r: r["law"].upsilon)
        out("alpha1", 1, lambda r: r["law"].alpha1)
        out("gamma", 1, lambda r: r["law"].gamma)
        out("saturation", 1, lambda r: r["saturation"])
        self.DeclareVectorOutputPort("z1_hat", 1, lambda c, o: o.SetFromVector(c.get_continuous_state_vector().CopyToVector()),
                                     prerequisites_of_calc={self.xc_ticket()})

    def _compute(self, context):
        z1_hat = float(context.get_continuous_state_vector()[0])
        law = tracking_law(self._estimator, self._features.Eval(context), self._yd.Eval(context),
                           self._yd_dot.Eval(context), z1_hat, self.gains)
        v, w, s = saturate_twist(law.v_c, law.omega_c, self.v_max, self.omega_max)
        return {"law": law, "twist": np.concatenate([v, w]), "saturation": s}

    def DoCalcTimeDerivatives(self, context, derivatives):
        derivatives.get_mutable_vector().SetFromVector([self._law.Eval(context)["law"].z1_hat_dot])
