"""NavigationFunctionPlanner: the image-space path planner of section 3 (eqs. 19–29)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, ContinuousStateIndex, EventStatus, LeafSystem

from ..core.camera_model import check_intrinsics
from ..core.homography_estimator import HomographyEstimator
from ..core.kernels import kernels_enabled, planner_kernel
from ..core.kernels.status_codes import OK
from ..core.navigation_function import NavigationFunction
from ..core.navigation_plan import PlannerEvaluation, plan_step
from ..core.pose_image_map import PoseImageMap
from ..core.time_scaling import SpeedLimits
from ..core.tracking_law import measured_pose
from .cached_value import declare_object_cache
from .log_record import LogRecord


class NavigationFunctionPlanner(LeafSystem):
    """Desired camera pose generator Υ̇_d = −s(Υ_d) K(Υ_d) L_Υdᵀ ∇φ (eq. 28).

    K(Υ_d) = k1 (L_ΥdᵀL_Υd)⁻¹, L_Υd from eqs. (24)–(25), ∇φ from Appendix C. The output
    p̄_d = Π(Υ_d) (eq. 19) satisfies the rigid-body constraints by construction, and
    V1 = φ(p̄_d) (eq. 31) is non-increasing: V̇1 = −s k1 (Lᵀ∇φ)ᵀ(LᵀL)⁻¹(Lᵀ∇φ) ≤ 0 (eq. 33).

    Time scaling (optional ``speed_limits``): s(Υ_d) = min(1, v_max/‖v_cd‖, ω_max/‖ω_cd‖)
    with (v_cd, ω_cd) the desired camera twist of eq. (B.3). Because s > 0 is a scalar
    factor, Υ̇_d keeps its direction: the solution of the scaled system is the unscaled
    solution re-parametrised in time (dτ/dt = s), so the image-space path is unchanged, V̇1
    is multiplied by s > 0 and stays ≤ 0, and Theorem 1's argument holds verbatim.
    (B.3) needs z_d1 = z1*/α_d1; the planner uses the bound ``speed_limits.z1_star_max_m``
    for z1*, which overestimates ‖v_cd‖ and so errs on the safe (slower) side.

    Arrival (optional ``phi_hold`` > 0): once φ(p̄_d) < phi_hold the planner holds Υ_d
    (Υ̇_d = 0). Near the goal eq. (28) is a stiff linear system (rate ≈ k1·K·(2/512)²) that
    would keep capping the integrator's step long after the path has arrived; φ scales with
    the squared image error (see ``Scenario.planner_phi_hold``). V̇1 = 0
    there, so V1 stays non-increasing; convergence becomes convergence to that sublevel set.

    Re-planning: inputs ``branch_normal`` (3) and ``branch_switch_count`` (1), optional, come
    from the controller. When the count grows (the controller's decision left the branch the
    path was planned with: that branch drifted past the other one or became physically
    invalid), a per-step update re-plans from the current image: Υ_d ← Υ measured with the
    new branch, n* ← its normal. Planner and controller then again share one n*, and
    V1 restarts from φ of the current image (eq. 28 holds again from there).

    Ports:
      input ``features`` (8, px): measured image, read at initialisation (p̄_d(0) = p̄(0)) and
      when re-planning; ``branch_normal``, ``branch_switch_count`` (optional, see above).
      outputs ``upsilon_d`` (6: px, px, 1, rad), ``upsilon_d_dot`` (6, per s),
      ``desired_features`` (8, px), ``navigation_function`` (1, φ = V1),
      ``time_scaling`` (1, s), ``desired_camera_twist`` (6: ω_cd in rad/s; v_cd in m/s with
      ``speed_limits`` — evaluated with their bound z1*_max — and without them in m/s per
      metre of z1*, i.e. v_cd / z1*, since eq. (B.3) needs the unknown z1*),
      ``n_star`` (3, the plane normal used by Π), ``gamma_d`` (1: d_d/d* of the desired
      camera, eq. 55 — it reaches 0 when the desired camera reaches the target plane),
      ``stall_measure`` (1: ‖L_Υdᵀ∇φ‖/(‖L_Υd‖‖∇φ‖), near 0 at a spurious critical point
      where ∇φ ∈ NS(L_Υdᵀ), Remark 2).
    State: continuous Υ_d (6); discrete ``switches_seen`` (1) and n* (3), the latter set at
    initialisation: the prior n* when
    Π(Υ(0)) computed with it reproduces the first image within 0.5 px (the image does not
    contradict it — then one noisy image is a worse estimate), else the normal decomposed
    from the first image's homography.
    """

    def __init__(self, A, goal_features, n_star_prior, navigation_function: NavigationFunction, k1: float,
                 speed_limits: SpeedLimits | None = None, phi_hold: float = 0.0):
        super().__init__()
        if not k1 > 0:
            raise ValueError(f"planner gain k1 must be positive, got {k1}")
        self.A = check_intrinsics(A)
        self.goal_features = np.asarray(goal_features, dtype=float).reshape(8)
        self.n_star_prior = np.asarray(n_star_prior, dtype=float).reshape(3)
        self.nav = navigation_function
        self.k1 = float(k1)
        self.speed_limits = speed_limits
        self.phi_hold = float(phi_hold)
        # The kernel restates NavigationFunction's φ; any other φ object runs the reference path.
        self._compiled = kernels_enabled() and isinstance(navigation_function, NavigationFunction)
        self._nav_parameters = navigation_function.kernel_parameters() if self._compiled else None
        self._maps: dict[tuple, PoseImageMap] = {}
        self._last_map: tuple | None = None
        self._memo: tuple | None = None  # (Υ_d, n*) and the evaluation of the last context
        # Measures Υ of the first image (prior n*) and of the image a re-plan starts from.
        self._estimator = HomographyEstimator(self.goal_features.reshape(4, 2), self.A,
                                              self.n_star_prior / np.linalg.norm(self.n_star_prior))
        self._features_in = self.DeclareVectorInputPort("features", 8)
        # Until the initialisation event reads the first image, Υ_d holds the goal pose Υ*.
        self.DeclareContinuousState(BasicVector(np.concatenate([self.goal_features[:2], np.zeros(4)])))
        self._n_index = self.DeclareDiscreteState(self.n_star_prior / np.linalg.norm(self.n_star_prior))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        # The controller's decomposition branch: when the data force it onto the other branch,
        # the path is re-planned from the current image with that branch's normal.
        self._branch_in = self.DeclareVectorInputPort("branch_normal", 3)
        self._switches_in = self.DeclareVectorInputPort("branch_switch_count", 1)
        self._seen_index = self.DeclareDiscreteState(BasicVector([0.0]))
        self.DeclarePerStepUnrestrictedUpdateEvent(self._follow_branch)
        state = {self.xc_ticket(), self.xd_ticket()}
        self._eval = declare_object_cache(self, "planner evaluation", self.evaluate_context, state)
        record = LogRecord(self)
        record.state_output("upsilon_d", 6, ContinuousStateIndex(0))  # Υ_d is the state itself
        for name, size, field in [
            ("upsilon_d_dot", 6, "upsilon_d_dot"),
            ("desired_features", 8, "features"), ("navigation_function", 1, "phi"), ("time_scaling", 1, "scale"),
            ("gamma_d", 1, "gamma_d"), ("stall_measure", 1, "stall"),
        ]:
            record.output(name, size, lambda e, field=field: getattr(e, field), state, source=self._eval)
        record.output("desired_camera_twist", 6, lambda e: np.concatenate([e.v_cd, e.omega_cd]), state,
                      source=self._eval)
        record.state_output("n_star", 3, self._n_index)
        record.declare(state)

    def record_of(self, plan: PlannerEvaluation, upsilon_d, n_star) -> np.ndarray:
        """``log_record`` for the evaluation ``plan`` at Υ_d ``upsilon_d`` with the plane normal
        ``n_star``, without a Context (the fused systems, which hold this system's state)."""
        states = {"upsilon_d": upsilon_d, "n_star": n_star}
        return self.log_record.fill([plan], lambda name, fn: states[name])

    def pose_image_map(self, n_star) -> PoseImageMap:
        n = np.asarray(n_star, dtype=float)
        exact = n.tobytes()
        if self._last_map is not None and self._last_map[0] == exact:
            return self._last_map[1]  # n* changes only at a re-plan
        key = tuple(np.round(n, 15))
        if key not in self._maps:
            self._maps[key] = PoseImageMap(self.A, self.goal_features, n_star)
        self._last_map = (exact, self._maps[key])
        return self._maps[key]

    # The prior n* is kept when it explains the first image within this many px (about the
    # detector's noise): one noisy image hardly constrains n* (docs/rendered.md gives a case).
    PRIOR_TOLERANCE_PX = 0.5

    def _initialize(self, context, state):
        upsilon, n_star = self.initial_plan(self._features_in.Eval(context))
        state.get_mutable_continuous_state().SetFromVector(upsilon)
        state.get_mutable_discrete_state(self._n_index).SetFromVector(n_star)

    def initial_plan(self, features) -> tuple[np.ndarray, np.ndarray]:
        """(Υ_d(0), n*) for the first image ``features`` (8, px): Υ measured from it, and the
        prior n* when Π(Υ(0)) computed with it reproduces the image within PRIOR_TOLERANCE_PX,
        else the normal decomposed from the image's homography."""
        prior = self.n_star_prior / np.linalg.norm(self.n_star_prior)
        upsilon, est = measured_pose(features, self._estimator)
        n_star = est.n_star
        try:
            residual = float(np.max(np.abs(self.pose_image_map(prior).features(upsilon) - features)))
        except ValueError:  # the prior puts the target behind the camera: it is wrong
            residual = np.inf
        if residual < self.PRIOR_TOLERANCE_PX:
            n_star = prior
        return upsilon, n_star

    def replanned_pose(self, features, n_branch) -> np.ndarray:
        """Υ_d of a re-plan: Υ measured from ``features`` with the branch of normal ``n_branch``."""
        return measured_pose(features, self._estimator, n_branch)[0]

    def _follow_branch(self, context, state):
        # DidNothing leaves the state (and every cache that depends on it) untouched.
        # (HasValue evaluates a connected port: the normal is asked for only when it is used.)
        if not self._switches_in.HasValue(context):
            return EventStatus.DidNothing()
        count = self._switches_in.Eval(context)[0]
        if count <= context.get_discrete_state(self._seen_index).value()[0] or not self._branch_in.HasValue(context):
            return EventStatus.DidNothing()
        n_branch = self._branch_in.Eval(context)
        state.get_mutable_continuous_state().SetFromVector(self.replanned_pose(self._features_in.Eval(context), n_branch))
        state.get_mutable_discrete_state(self._n_index).SetFromVector(n_branch)
        state.get_mutable_discrete_state(self._seen_index).SetFromVector([count])
        return EventStatus.Succeeded()

    @property
    def compiled(self) -> bool:
        """Whether the compiled planner kernel evaluates eq. (28) (else the numpy reference)."""
        return self._compiled

    def kernel_arguments(self, n_star) -> tuple:
        """The planner kernel's arguments before Υ_d, for the plane normal ``n_star``: the
        pose-image map's A, A⁻¹, m_i*, n*, φ's parameters, k1, the hold and the speed limits
        (the one place they are assembled: :meth:`evaluate` and the fused loop's kernel)."""
        pim = self.pose_image_map(n_star)
        lim = self.speed_limits
        return (pim.A, pim.A_inv, pim.m_star, pim.n_star, *self._nav_parameters, self.k1, self.phi_hold,
                lim.z1_star_max_m if lim else 1.0, lim.v_max_mps if lim else np.inf,
                lim.omega_max_radps if lim else np.inf)

    def evaluate(self, upsilon_d, n_star) -> PlannerEvaluation:
        """Evaluate eq. (28) (with time scaling) at Υ_d for the plane normal n*.

        The one place the planner (and the fused loop, which calls this) chooses between the
        compiled kernel (``core/kernels/planner_kernel.py``) and the numpy reference
        (:func:`~nfvs_drake.core.navigation_plan.plan_step`, which also raises, with the words,
        where Π or φ is undefined, and solves what the kernel leaves to it)."""
        pim = self.pose_image_map(n_star)
        if self._compiled:
            y = np.asarray(upsilon_d, dtype=float).reshape(6)
            k = planner_kernel.evaluate(*self.kernel_arguments(n_star), y)
            if k.status == OK:
                return PlannerEvaluation.of_kernel(k, y)
        return plan_step(pim, self.nav, self.k1, self.phi_hold, self.speed_limits, upsilon_d)

    def evaluate_context(self, context) -> PlannerEvaluation:
        return self.evaluate_memoised(context.get_continuous_state_vector().CopyToVector(),
                                      context.get_discrete_state(self._n_index).value())

    def evaluate_memoised(self, y, n) -> PlannerEvaluation:
        """:meth:`evaluate`, answered from the last call when Υ_d and n* are the same (a pure
        function of them: see the controller's memo)."""
        key = (y.tobytes(), n.tobytes())
        if self._memo is None or self._memo[0] != key:
            self._memo = (key, self.evaluate(y, n))
        return self._memo[1]

    def DoCalcTimeDerivatives(self, context, derivatives):
        derivatives.get_mutable_vector().SetFromVector(self._eval.Eval(context).upsilon_d_dot)
