"""BranchTracker: the controller's choice of one homography decomposition branch (footnote 2)
and of when to re-plan (with the n* estimator's verdicts), as plain functions of pixels and
normals — shared by the AdaptiveHomographyController's events and witness and by the fused
free-flying loop, so both decide identically."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..core.homography import visibility_margin
from ..core.homography_estimator import HomographyEstimator
from ..core.normal_estimation import NormalEstimator
from ..core.normal_estimator_model import CHI2_3_P999, EVIDENCE, LAST, SEEN, VALIDITY_MARGIN
from ..core.rotations import angle_deg, finite_vector, vector_norm
from .branch_records import BranchSwitchEvent

# A step in which the chosen decomposition's normal turns by more than this, while the two
# decompositions' normals are at least twice as far apart, is a branch switch.
BRANCH_SWITCH_DEG = 5.0
# Below this ‖x_f/d*‖ the normal is not determined by the data (it is undefined for a pure
# rotation, and measured pixels make it noise there): no switch is counted.
BRANCH_MIN_TRANSLATION = 0.02
# A branch whose visibility margin (normalised coordinates) is below this counts as gone: the
# witness function ends the step when the branch in use reaches it, while it is still valid
# (the n* estimator's validity bound is the same number).
BRANCH_MARGIN = VALIDITY_MARGIN


class BranchDecision(NamedTuple):
    """The step-start decision of :meth:`BranchTracker.decide`."""

    est: object  # HomographyEstimate: the decomposition nearest to the planner's n* (the branch used)
    switch: bool  # this step re-plans (counted and logged once, by the controller's update)
    replan_normal: np.ndarray | None  # the normal the planner must re-plan with now (None: it has)
    target: np.ndarray | None  # the normal of the switch (logged), None without one
    estimate: np.ndarray  # n̂ after this step's frame (goal frame, unit)
    nstate: np.ndarray  # the n* estimator's state after this step's frame
    reason: str | None  # when ``switch``: "drift", "invalid", "evidence" (see _decide) or "estimate"
    cone_deg: float  # the estimate's 95 % cone at a re-plan, deg (NaN without one: it is logged with the re-plan only)
    evidence: float  # the evidence against the branch in use (CUSUM E; 0 after a swap)


class BranchTracker:
    """The branch decisions of :class:`~nfvs_drake.systems.AdaptiveHomographyController`
    (see its docstring) on values: features ``p`` (8, px), the planner's normal, the normal
    decided at the start of the last step (``n_old``, NaN before the first), the planner's
    normal that decision saw (``plan_seen``) and the n* estimator's state (``nstate``,
    :class:`~nfvs_drake.core.normal_estimation.NormalEstimator`)."""

    def __init__(self, estimator: HomographyEstimator, normals: NormalEstimator):
        self.estimator = estimator
        self.normals = normals
        self._margin_memo: tuple | None = None  # (image, branch, value) of the last witness value
        self._decision_memo: tuple | None = None  # (inputs, decision) of the last decide()

    def decide(self, p, planned_n, n_old, plan_seen, nstate, time_s: float) -> BranchDecision:
        """The step-start decision (answered from the last call for the same values: the
        fused loop's two step-start stages and a Context's cache ask for the same one).

        The frame is fused into the n* estimate (:meth:`NormalEstimator.step`, not with exact
        features); the step re-plans when the decided branch turned beyond the frame's noise or
        with the frames' evidence (``drift``, ``invalid``), or when the evidence alone overturns
        the plan's branch (``evidence``; ``estimate`` when asked to re-plan within a branch);
        whether the planner has already re-planned at this step start is judged against the plan
        the last decision saw (``plan_seen``; ``replan_normal`` is None after it)."""
        p, nstate = np.asarray(p), np.asarray(nstate)
        key = (p.tobytes(), np.asarray(planned_n).tobytes(), np.asarray(n_old).tobytes(),
               np.asarray(plan_seen).tobytes(), nstate.tobytes(), None if self.time_free(p, nstate) else float(time_s))
        if self._decision_memo is None or self._decision_memo[0] != key:
            self._decision_memo = (key, self._decide(p, planned_n, n_old, plan_seen, nstate, time_s))
        return self._decision_memo[1]

    def time_free(self, p, nstate) -> bool:
        """Whether :meth:`decide` on the frame ``p`` with the estimator's state ``nstate`` does
        not depend on the time: the time matters only to a frame the estimator has not seen
        (NormalEstimator.step leaves the state as it is for the frame it saw last, whenever it is
        asked), so a held camera frame is answered alike at every step until the next frame."""
        return self.normals.exact or (nstate[SEEN] > 0 and np.array_equal(p, nstate[LAST]))

    def _decide(self, p, planned_n, n_old, plan_seen, nstate, time_s) -> BranchDecision:
        est = self.anchored(p, planned_n)
        geometric = self.is_switch(est, n_old, plan_seen, planned_n)  # the decided branch turned (> 5°)
        plan_before = plan_seen if finite_vector(plan_seen) else planned_n  # the plan the last decision saw
        if self.normals.exact:  # exact features (a noise-free ideal camera): every turn is real
            n_hat, _ = self.normals.mean(nstate)
            reason = ("drift" if len(est.solutions) > 1 else "invalid") if geometric else None
            return self._decision(est, reason, est.n_star, plan_before, planned_n, n_hat, nstate, self._cone(nstate, reason))
        step = self.normals.step(nstate, p, time_s)
        state = step.state
        n_hat, _ = self.normals.mean(state)
        reason, target = None, None
        if geometric and (step.event is not None or self._beyond_noise(est, p, nstate)):
            # The turn is real: beyond this frame's noise, or the frames' evidence agrees. Either the
            # plan's branch stopped being a valid decomposition, or the branches' normals crossed.
            reason = "invalid" if self._lost(est, p, planned_n) else "drift"
            target = est.n_star
        elif step.event is not None or self.normals.replan_reason(state, plan_before):
            # The frames' evidence (core/normal_estimation) overturns the plan's branch: re-plan with
            # the valid decomposition nearest to the estimate, unless the image already agrees.
            target = self.anchored(p, n_hat).n_star
            if finite_vector(target) and angle_deg(target, plan_before) > BRANCH_SWITCH_DEG:
                reason = step.event or "estimate"
        if reason in ("invalid", "drift"):
            state = self.normals.adopt(state, target)  # the estimator's track in use follows the branch
        # The cone of the estimate the decision saw (before adopt() moved the track in use).
        return self._decision(est, reason, target, plan_before, planned_n, n_hat, state, self._cone(step.state, reason))

    def _cone(self, state, reason) -> float:
        """The in-use estimate's 95 % cone (deg) at ``state`` when the decision re-plans
        (``reason``), else NaN (only a re-plan's record shows it)."""
        return self.normals.estimate(state)[2] if reason is not None else math.nan

    @staticmethod
    def _decision(est, reason, target, plan_before, planned_n, n_hat, state, cone) -> BranchDecision:
        replanned = not np.array_equal(np.asarray(planned_n), np.asarray(plan_before))
        replan = target if (reason is not None and not replanned) else None
        return BranchDecision(est, reason is not None, replan, target, n_hat, state, reason, cone,
                              float(state[EVIDENCE]))

    def _beyond_noise(self, est, p, nstate) -> bool:
        """Whether the decided branch's new normal is beyond what noise explains about the
        estimate in use: an outlier (χ²₂ 99.9 %) against that track's prediction, with the frame's
        own noise, the track's uncertainty and the calibration's (NormalEstimator.innovation_covariance)."""
        cands = self.normals.candidates(p)
        if not cands:
            return False
        c = max(cands, key=lambda q: float(q.n @ est.n_star))
        # A frame whose translation does not stand out of its noise determines no normal.
        return c.translation_chi2 > CHI2_3_P999 and self.normals.outlier(nstate, c)

    def _lost(self, est, p, planned_n) -> bool:
        """Whether the decision ``est`` is not the decomposition nearest to the plan because that
        one is no longer valid: a lone valid decomposition, or the nearest one's visibility
        margin at BRANCH_MARGIN (:meth:`anchored` took the other)."""
        if len([s for s in est.solutions if finite_vector(s.n_star)]) < 2:
            return True
        nearest = self.estimator.estimate(p, planned_n)
        return not np.array_equal(nearest.n_star, est.n_star)

    def is_switch(self, est, n_old, plan_seen, planned_n) -> bool:
        """Whether the decision ``est`` (:meth:`anchored`) differs from the branch ``n_old``:
        its normal turned by more than BRANCH_SWITCH_DEG from that branch and from the
        planner's n* (``plan_seen``, else ``planned_n``), the two candidates are well apart
        and the translation determines n*."""
        n_new = est.n_star
        if not (finite_vector(n_new) and finite_vector(n_old)):
            return False
        if angle_deg(n_old, n_new) <= BRANCH_SWITCH_DEG:  # the usual step: no turn (the cheapest test first)
            return False
        normals = [s.n_star for s in est.solutions if finite_vector(s.n_star)]
        apart = len(normals) < 2 or angle_deg(normals[0], normals[1]) > 2 * BRANCH_SWITCH_DEG
        # A switch moves the decision away from the branch in use *and* away from the plan
        # (noise that brings a measured normal back towards the planned one is no switch).
        plan = plan_seen if finite_vector(plan_seen) else planned_n  # n* the last decision saw
        return bool(vector_norm(est.t) >= BRANCH_MIN_TRANSLATION and apart
                    and angle_deg(n_old, n_new) > BRANCH_SWITCH_DEG and angle_deg(plan, n_new) > BRANCH_SWITCH_DEG)

    def anchored(self, p, planned_n):
        """The decomposition whose n* is nearest to ``planned_n`` among those whose visibility
        margin exceeds BRANCH_MARGIN — the decision taken at the start of every step."""
        est = self.estimator.estimate(p, planned_n)
        if len(est.solutions) > 1 and self.margin(est.solutions, est.n_star, p) <= BRANCH_MARGIN:
            others = [s for s in est.solutions if float(s.n_star @ est.n_star) < 1.0 - 1e-12]
            if others and self.margin(est.solutions, others[0].n_star, p) > BRANCH_MARGIN:
                est = self.estimator.estimate(p, others[0].n_star)
        return est

    def margin(self, candidates, n, p) -> float:
        """Visibility margin of the candidate whose normal is nearest to ``n``."""
        nearest = max(candidates, key=lambda c: float(c.n_star @ n))
        if math.isfinite(nearest.margin):  # computed with the decomposition of these pixels
            return nearest.margin
        m = np.column_stack([np.asarray(p).reshape(4, 2), np.ones(4)]) @ self.estimator.A_inv.T
        return visibility_margin(nearest, self.estimator.goal_normalized, m)

    @staticmethod
    def update(decision: BranchDecision, n_old, plan_seen, count: float, time_s: float, log):
        """The step-start update of the decided branch: (branch normal, switch count) to store.
        The branch normal is the decision's unless it is undetermined (near the goal n* is
        noise) or within 1e-6° of the stored one (then the stored one is kept, bit for bit). A
        re-plan is appended to ``log()`` (a callable giving the BranchLog) with its evidence."""
        n_new = decision.est.n_star
        known = finite_vector(n_old)
        if decision.switch:
            before = n_old if known else plan_seen
            log().switches.append(BranchSwitchEvent(
                time_s=time_s, angle_deg=angle_deg(before, decision.target) if finite_vector(before) else 0.0,
                n_previous=np.asarray(before).tolist(), n_new=np.asarray(decision.target).tolist(),
                reason=decision.reason, cone_deg=decision.cone_deg, evidence=decision.evidence))
            count += 1
        undetermined = vector_norm(decision.est.t) < BRANCH_MIN_TRANSLATION and not decision.switch
        if not finite_vector(n_new) or (known and (undetermined or angle_deg(n_old, n_new) < 1e-6)):
            return n_old, count
        return n_new, count

    def witness_value(self, p, n_s) -> float:
        """Visibility margin (:func:`~nfvs_drake.core.homography.visibility_margin`) of the
        branch ``n_s`` decided at the start of the step, minus BRANCH_MARGIN: it crosses zero
        just before that branch becomes invalid (−BRANCH_MARGIN once it is); 1 before the
        first decision."""
        if not np.isfinite(n_s).all():
            return 1.0
        # A pure function of the image and the branch: the witness is evaluated at the end of a
        # step and again, at the same state, at the start of the next one.
        key = (p.tobytes(), n_s.tobytes())
        if self._margin_memo is None or self._margin_memo[0] != key:
            self._margin_memo = (key, self._witness_value(p, n_s))
        return self._margin_memo[1]

    def _witness_value(self, p, n_s) -> float:
        # Only the image is needed (not the planner's inputs): the estimator's decomposition of
        # these pixels is usually cached from the step's evaluations.
        solutions = self.estimator.decomposition(p).solutions
        valid = [s for s in solutions if finite_vector(s.n_star)]
        if not valid:
            return 1.0  # pure rotation: n* undetermined, nothing to lose
        nearest = max(valid, key=lambda s: float(s.n_star @ n_s))
        if angle_deg(nearest.n_star, n_s) > BRANCH_SWITCH_DEG:
            return -BRANCH_MARGIN  # the branch in use is no longer among the valid ones
        return self.margin([nearest], n_s, p) - BRANCH_MARGIN


__all__ = ["BRANCH_MARGIN", "BRANCH_MIN_TRANSLATION", "BRANCH_SWITCH_DEG", "BranchDecision", "BranchTracker"]
