"""BranchTracker: the controller's choice of one homography decomposition branch (footnote 2),
as plain functions of pixels and normals — shared by the AdaptiveHomographyController's
events and witness and by the fused free-flying loop, so both decide identically."""

from __future__ import annotations

import math

import numpy as np

from ..core.homography import visibility_margin
from ..core.homography_estimator import HomographyEstimator
from ..core.rotations import angle_deg, finite_vector, vector_norm
from .branch_records import BranchSwitchEvent

# A step in which the chosen decomposition's normal turns by more than this, while the two
# decompositions' normals are at least twice as far apart, is a branch switch.
BRANCH_SWITCH_DEG = 5.0
# Below this ‖x_f/d*‖ the normal is not determined by the data (it is undefined for a pure
# rotation, and measured pixels make it noise there): no switch is counted.
BRANCH_MIN_TRANSLATION = 0.02
# A branch whose visibility margin (normalised coordinates) is below this counts as gone: the
# witness function ends the step when the branch in use reaches it, while it is still valid.
BRANCH_MARGIN = 1e-3


class BranchTracker:
    """The branch decisions of :class:`~nfvs_drake.systems.AdaptiveHomographyController`
    (see its docstring) on values: features ``p`` (8, px), the planner's normal, the normal
    decided at the start of the last step (``n_old``, NaN before the first) and the planner's
    normal that decision saw (``plan_seen``)."""

    def __init__(self, estimator: HomographyEstimator):
        self.estimator = estimator
        self._margin_memo: tuple | None = None  # (image, branch, value) of the last witness value
        self._decision_memo: tuple | None = None  # (inputs, decision) of the last decide()

    def decide(self, p, planned_n, n_old, plan_seen):
        """The step-start decision: (:meth:`anchored` choice, whether it is a switch
        (:meth:`is_switch`)) — answered from the last call for the same values (the fused
        loop's two step-start stages and a Context's cache ask for the same one)."""
        key = (np.asarray(p).tobytes(), np.asarray(planned_n).tobytes(), np.asarray(n_old).tobytes(),
               np.asarray(plan_seen).tobytes())
        if self._decision_memo is None or self._decision_memo[0] != key:
            est = self.anchored(p, planned_n)
            self._decision_memo = (key, (est, self.is_switch(est, n_old, plan_seen, planned_n)))
        return self._decision_memo[1]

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

    @staticmethod
    def update(est, switch: bool, n_old, count: float, time_s: float, log):
        """The step-start update of the decided branch: None when nothing changes (the state
        and the caches that depend on it are left alone), else (new branch normal, new switch
        count); a switch is appended to ``log()`` (a callable giving the BranchLog)."""
        n_new = est.n_star
        known = finite_vector(n_old)
        undetermined = vector_norm(est.t) < BRANCH_MIN_TRANSLATION  # near the goal: n* is noise
        if not finite_vector(n_new) or (known and (undetermined or angle_deg(n_old, n_new) < 1e-6)):
            return None
        if switch:
            log().switches.append(BranchSwitchEvent(
                time_s=time_s, angle_deg=angle_deg(n_old, n_new), n_previous=n_old.tolist(), n_new=n_new.tolist(),
                reason="drift" if len(est.solutions) > 1 else "invalid"))
            count += 1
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


__all__ = ["BRANCH_MARGIN", "BRANCH_MIN_TRANSLATION", "BRANCH_SWITCH_DEG", "BranchTracker"]
