"""AdaptiveHomographyController: the tracking controller of section 4 (eqs. 36–42)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import (
    BasicVector,
    ContinuousStateIndex,
    EventStatus,
    LeafSystem,
    WitnessFunctionDirection,
)

from ..core.camera_model import check_intrinsics
from ..core.homography_estimator import HomographyEstimator
from ..core.kernels import tracking_kernel
from ..core.kernels.status_codes import OK
from ..core.normal_estimation import NormalEstimator
from ..core.normal_estimator_model import STATE_SIZE, NormalEstimatorSettings
from ..core.rotations import finite_vector
from ..core.time_scaling import saturate_twist
from ..core.tracking_law import TrackingGains, tracking_law
from .branch_records import BranchLog, BranchSwitchEvent, LawOutputs
from .branch_tracking import BRANCH_MARGIN, BRANCH_MIN_TRANSLATION, BRANCH_SWITCH_DEG, BranchTracker
from .cached_value import declare_object_cache
from .context_log import context_log, declare_context_log
from .log_record import LogRecord


class AdaptiveHomographyController(LeafSystem):
    """Camera twist (v_c, ω_c) from pixels and the planner's Υ_d, Υ̇_d (eqs. 40–41).

    The only measurement is the 8-vector of pixel features; R, α_1 and γ come from the
    homography between the current and goal images (eq. 10). No ground-truth pose enters
    this system.

    **One plane normal, one branch at a time.** A planar homography has two physically
    valid decompositions (R, x_f/d*, n*); at any single instant both explain the image
    exactly (footnote 2). At the start of every integrator step the controller decides for
    the decomposition whose n* is nearest to the planner's (input ``n_star``, the normal the
    path Π(Υ_d) is computed with) and stores its normal (state ``branch_normal``); within the
    step — all integrator stages, rejected trial steps included — it takes the decomposition
    nearest to that stored normal, so the choice is fixed per step and reproducible. The
    true branch's normal is constant in the goal frame while the other one drifts as the
    camera moves; so if the plan was made with the wrong branch, the true one eventually is
    the nearer to the planned n* (or the wrong one stops being valid) and the decision moves
    to it. That is a **branch switch** (the decided normal turned by more than
    ``BRANCH_SWITCH_DEG`` away from the last one and from the planned n*, while the two
    candidates are well apart and ‖x_f/d*‖ ≥ ``BRANCH_MIN_TRANSLATION``): it is logged (:meth:`FindLog`) and counted
    (``branch_switch_count``), and the planner re-plans with the new normal at the start of
    the same step (see NavigationFunctionPlanner), which sets e_ω = e_v = 0. A witness
    function (the visibility margin of the branch in use) ends the integrator step at the
    instant that branch becomes invalid, so no step integrates across a switch. Anchoring the
    decision to the planner's n*, not to the last noisy decomposition, keeps measured pixels
    near a degenerate geometry from walking the branch away.

    Ports:
      inputs ``features`` (8, px), ``upsilon_d`` (6), ``upsilon_d_dot`` (6), ``n_star``
      (3: the planner's plane normal, goal frame; if unconnected, the constructor's prior).
      outputs ``camera_twist`` (6: v_c m/s then ω_c rad/s, camera frame — the paper's
      order, not Drake's [ω; v]), ``e_v`` (3, eq. 37), ``e_omega`` (3, rad, eq. 36),
      ``upsilon`` (6, eq. 11), ``alpha1`` (1, eq. 5), ``gamma`` (1, d/d*, eq. 55),
      ``z1_hat`` (1, m), ``saturation`` (1, factor applied to the twist, 1 = none),
      ``branch_normal`` (3: n* of the decomposition in use, goal frame),
      ``branch_candidate`` (3: n* of the decomposition nearest to the planner's, now),
      ``branch_switch_count`` (1: branch switches so far, including one happening now — so
      the planner can re-plan at the start of the very step the switch is seen).
    State: continuous ẑ1* (1, m), updated by eq. (42); discrete ``branch_normal`` (3: the
    normal decided at the start of the last step; NaN before the first), ``switch_count``
    (1) and ``plan_seen`` (3: the planner's n* at that decision), updated at the start of a
    step when the decision changes.

    Optional ``v_max_mps`` / ``omega_max_radps`` saturate the commanded twist as a whole
    vector (direction kept) so a large tracking error cannot exceed a robot's limits; the
    adaptation (42) uses the unsaturated law, for which V̇2 ≤ 0 holds.
    """

    def __init__(self, A, goal_features, n_star_prior, gains: TrackingGains, z1_hat_initial_m: float,
                 v_max_mps: float | None = None, omega_max_radps: float | None = None,
                 normal_estimation: NormalEstimatorSettings | None = None):
        super().__init__()
        if not z1_hat_initial_m > 0:
            raise ValueError(f"the initial depth estimate ẑ1*(0) must be positive (m), got {z1_hat_initial_m}")
        self.A = check_intrinsics(A)
        self.goal_features = np.asarray(goal_features, dtype=float).reshape(8)
        self.n_star_prior = np.asarray(n_star_prior, dtype=float).reshape(3)
        self.gains = gains
        self._estimator = HomographyEstimator(self.goal_features.reshape(4, 2), self.A, self.n_star_prior)
        self._memo: tuple | None = None  # (inputs, result) of the last law evaluation
        # n* as the constant of the scene (core/normal_estimation) and the branch decisions on values
        self.normals = NormalEstimator(self._estimator, self.n_star_prior, normal_estimation or NormalEstimatorSettings())
        self.branches = BranchTracker(self._estimator, self.normals)
        self.v_max, self.omega_max = v_max_mps, omega_max_radps
        self._v_limit = math.inf if v_max_mps is None else float(v_max_mps)  # the kernel's "no limit"
        self._omega_limit = math.inf if omega_max_radps is None else float(omega_max_radps)
        self._features = self.DeclareVectorInputPort("features", 8)
        self._yd = self.DeclareVectorInputPort("upsilon_d", 6)
        self._yd_dot = self.DeclareVectorInputPort("upsilon_d_dot", 6)
        self._n_star = self.DeclareVectorInputPort("n_star", 3)
        self.z1_hat_initial_m = float(z1_hat_initial_m)
        self.DeclareContinuousState(BasicVector([self.z1_hat_initial_m]))
        self._branch = self.DeclareDiscreteState(BasicVector(np.full(3, np.nan)))
        self._switch_count = self.DeclareDiscreteState(BasicVector([0.0]))
        self._plan_seen = self.DeclareDiscreteState(BasicVector(np.full(3, np.nan)))
        self._nstate = self.DeclareDiscreteState(BasicVector(self.normals.initial_state()))
        self.DeclarePerStepDiscreteUpdateEvent(self._track_branch)
        # plan_seen starts as the planner's initial n* (its initialisation event runs first).
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize_plan_seen)
        # Ends an integrator step exactly when the branch in use stops being valid, so the
        # switch (and the planner's re-plan) happens at a step boundary, never mid-step.
        self._validity_witness = self.MakeWitnessFunction(
            "decomposition branch in use stays valid", WitnessFunctionDirection.kPositiveThenNonPositive,
            self._branch_margin)
        self._log = declare_context_log(self, "branch log", BranchLog)
        deps = {self.all_input_ports_ticket(), self.xc_ticket(), self.xd_ticket()}
        self._law = declare_object_cache(self, "tracking law", self._compute, deps)
        # The step-start decision (anchored choice and whether it is a switch), once per context.
        self._decision = declare_object_cache(self, "branch decision", self._decide, deps)

        record = LogRecord(self)

        def out(name, size, fn):
            record.output(name, size, fn, deps, source=self._law)

        out("camera_twist", 6, lambda r: r.twist)
        out("e_v", 3, lambda r: r.e_v)
        out("e_omega", 3, lambda r: r.e_omega)
        out("upsilon", 6, lambda r: r.upsilon)
        out("alpha1", 1, lambda r: r.alpha1)
        out("gamma", 1, lambda r: r.gamma)
        out("saturation", 1, lambda r: r.saturation)
        out("branch_normal", 3, lambda r: r.branch_normal)
        self.DeclareVectorOutputPort("branch_candidate", 3, self._calc_replan_normal, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort(
            "branch_switch_count", 1,
            lambda c, o: o.SetFromVector(c.get_discrete_state(self._switch_count).value() + self._decision.Eval(c).switch),
            prerequisites_of_calc=deps)
        record.state_output("z1_hat", 1, ContinuousStateIndex(0))
        record.state_output("n_star_estimator", STATE_SIZE, self._nstate)
        record.declare(deps)

    def FindLog(self, context) -> BranchLog:
        """The branch switches recorded in ``context`` (the controller's or the root Context)."""
        return context_log(self._log, self.GetMyContextFromRoot(context))

    def record_of(self, law: LawOutputs, z1_hat, nstate) -> np.ndarray:
        """``log_record`` for the law's outputs ``law`` with ẑ1* (1, m) and the n* estimator's
        state ``nstate``, without a Context (the fused systems, which hold this system's state)."""
        states = {"z1_hat": z1_hat, "n_star_estimator": nstate}
        return self.log_record.fill([law], lambda name, fn: states[name])

    def planned_normal(self, context) -> np.ndarray:
        """The planner's n* (input ``n_star``), else the prior."""
        return self._n_star.Eval(context) if self._n_star.HasValue(context) else self.n_star_prior

    def reference_normal(self, context) -> np.ndarray:
        """The normal the branch is chosen by within a step: the one decided at the start of
        the step (state), else the planner's n*."""
        n = context.get_discrete_state(self._branch).value()
        return n if finite_vector(n) else self.planned_normal(context)  # NaN until the first decision

    def anchored_choice(self, context):
        """The decomposition whose n* is nearest to the planner's among those whose
        visibility margin exceeds BRANCH_MARGIN — the decision taken at the start of every
        step (cached per context)."""
        return self._decision.Eval(context).est

    def _compute(self, context) -> LawOutputs:
        z1_hat = float(context.get_continuous_state_vector()[0])
        p, y_d, yd_dot = self._features.Eval(context), self._yd.Eval(context), self._yd_dot.Eval(context)
        return self.law(p, y_d, yd_dot, z1_hat, self.reference_normal(context))

    def law(self, p, y_d, yd_dot, z1_hat: float, n_ref) -> LawOutputs:
        """Eqs. (36)–(42) and the saturation for features ``p`` (8, px), the planner's Υ_d, Υ̇_d,
        ẑ1* (m) and the branch normal ``n_ref`` (:meth:`reference_normal`).

        The one place the controller (and the fused loop, which calls this) chooses between the
        compiled kernel (``core/kernels/tracking_kernel.py``) and the numpy reference
        (:func:`~nfvs_drake.core.tracking_law.tracking_law`, which also raises, with the words,
        for degenerate input)."""
        # The law is a pure function of these values: the step-end evaluation the monitor and
        # loggers ask for is asked again at the next step's start (RK3 does not reuse it).
        key = (p.tobytes(), y_d.tobytes(), yd_dot.tobytes(), z1_hat, n_ref.tobytes())
        if self._memo is not None and self._memo[0] == key:
            return self._memo[1]
        result = self._kernel_law(p, y_d, yd_dot, z1_hat, n_ref) if self._estimator.compiled else None
        if result is None:  # the reference (it also raises, with the words, for degenerate input)
            law = tracking_law(self._estimator, p, y_d, yd_dot, z1_hat, self.gains, n_ref)
            result = self._saturated(law.v_c, law.omega_c, law.e_v, law.e_omega, law.upsilon, law.alpha1, law.gamma,
                                     law.homography.n_star, law.z1_hat_dot)
        self._memo = (key, result)
        return result

    def _kernel_law(self, p, y_d, yd_dot, z1_hat, n_ref) -> LawOutputs | None:
        """Eqs. (36)–(42), the branch choice and the saturation in one compiled call
        (``tracking_kernel.evaluate_branch``) on the estimator's memoised decomposition; None
        when the reference must answer (a case the kernel leaves to it, or one it words).
        ``n_ref`` is copied: the discrete state's value is a read-only view, which numba would
        compile a second specialisation for, at the first evaluation rather than in the warm-up."""
        d = self._estimator.decomposition(p)
        g = self.gains
        k = d.arrays
        if k is not None:  # the decomposition kernel's solutions, all of them: the kernel chooses
            r = tracking_kernel.evaluate_branch(
                self.A, self._estimator.A_inv, p, d.alphas, k.count, k.Rs, k.ns, np.array(n_ref, dtype=float), y_d,
                yd_dot, z1_hat, *self.law_kernel_gains())
            return LawOutputs.of_kernel(r, d) if r.status == OK else None
        # The reference decomposed this image (a case the decomposition kernel leaves to it): the
        # law still runs compiled, on the branch the estimator chose, and is saturated here.
        est = self._estimator.estimate(p, n_ref)
        r = tracking_kernel.evaluate_branch(
            self.A, self._estimator.A_inv, np.asarray(p, dtype=float).reshape(8), est.alphas, 1,
            np.ascontiguousarray(est.R, dtype=float).reshape(1, 3, 3),
            np.ascontiguousarray(est.n_star, dtype=float).reshape(1, 3), est.n_star, y_d, yd_dot, float(z1_hat),
            g.K_omega_array, g.K_v_array, float(g.k2), math.inf, math.inf, float(g.adaptation_normaliser))
        if r.status != OK:
            return None
        return self._saturated(r.twist[:3], r.twist[3:], r.e_v, r.e_omega, r.upsilon, float(est.alphas[0]), est.gamma,
                               est.n_star, float(r.z1_hat_dot))

    @property
    def estimator(self) -> HomographyEstimator:
        """The homography estimator of the measured images (compiled or reference)."""
        return self._estimator

    def law_kernel_gains(self) -> tuple:
        """The tracking kernel's arguments after ẑ1*: K_ω, K_v, k2, the twist limits and the
        adaptation's normaliser (assembled here only: :meth:`law` and the fused loop's kernel)."""
        g = self.gains
        return (g.K_omega_array, g.K_v_array, float(g.k2), self._v_limit, self._omega_limit,
                float(g.adaptation_normaliser))

    def _saturated(self, v_c, omega_c, e_v, e_omega, upsilon, alpha1, gamma, n_star, z1_hat_dot) -> LawOutputs:
        """The outputs of an unsaturated law evaluation, its twist saturated as a whole vector
        (``saturate_twist``; ż1* stays the unsaturated law's, eq. 42)."""
        v, w, s = saturate_twist(v_c, omega_c, self.v_max, self.omega_max)
        return LawOutputs(np.concatenate([v, w]), e_v, e_omega, upsilon, alpha1, gamma, s, n_star, z1_hat_dot)

    def DoGetWitnessFunctions(self, context):
        return [self._validity_witness]

    def _branch_margin(self, context) -> float:
        """The witness value (:meth:`BranchTracker.witness_value`) of the branch decided at the
        start of the step."""
        n_s = context.get_discrete_state(self._branch).value()
        return self.branches.witness_value(self._features.Eval(context), n_s) if finite_vector(n_s) else 1.0

    def _decide(self, context):
        """The step-start BranchDecision, for the cache entry."""
        # Copies: a decision is memoised beyond this Context (views into its state would dangle).
        return self.branches.decide(self._features.Eval(context).copy(), self.planned_normal(context).copy(),
                                    context.get_discrete_state(self._branch).value().copy(),
                                    context.get_discrete_state(self._plan_seen).value().copy(),
                                    context.get_discrete_state(self._nstate).value().copy(), context.get_time())

    def _calc_replan_normal(self, context, output):
        """``branch_candidate``: the normal the planner re-plans with (the estimate of n*)."""
        d = self._decision.Eval(context)
        output.SetFromVector(d.estimate if d.replan_normal is None else d.replan_normal)

    def _initialize_plan_seen(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._plan_seen).SetFromVector(self.planned_normal(context))

    def _track_branch(self, context, discrete_state):
        d = self._decision.Eval(context)
        n_old = context.get_discrete_state(self._branch).value()
        plan_seen = context.get_discrete_state(self._plan_seen).value()
        count = context.get_discrete_state(self._switch_count).value()[0]
        n_new, new_count = self.branches.update(d, n_old, plan_seen, count, context.get_time(),
                                                lambda: context_log(self._log, context))
        planned = self.planned_normal(context)
        nstate = context.get_discrete_state(self._nstate).value()
        if (new_count == count and n_new is n_old and np.array_equal(planned, plan_seen)
                and np.array_equal(d.nstate, nstate)):
            return EventStatus.DidNothing()  # leaves the state and the caches that depend on it
        discrete_state.get_mutable_vector(self._switch_count).SetFromVector([new_count])
        discrete_state.get_mutable_vector(self._branch).SetFromVector(n_new)
        discrete_state.get_mutable_vector(self._plan_seen).SetFromVector(planned)
        discrete_state.get_mutable_vector(self._nstate).SetFromVector(d.nstate)
        return EventStatus.Succeeded()

    def DoCalcTimeDerivatives(self, context, derivatives):
        derivatives.get_mutable_vector().SetFromVector([self._law.Eval(context).z1_hat_dot])


__all__ = ["AdaptiveHomographyController", "BRANCH_MARGIN", "BRANCH_MIN_TRANSLATION", "BRANCH_SWITCH_DEG", "BranchLog",
           "BranchSwitchEvent"]
