"""The NF servo's step-start events as functions of values — the planner's re-plan
(NavigationFunctionPlanner._follow_branch, an unrestricted update) and the controller's branch
decision (AdaptiveHomographyController._track_branch, a discrete update) — for the fused
systems that hold the planner's and the controller's discrete states in one vector
(:class:`~nfvs_drake.systems.FreeFlyingServoLoop`, :class:`~nfvs_drake.systems.FusedServoController`).

The vector's rows, the modular systems' discrete groups in their order: the planner's n* (3)
and switches seen (1), the controller's branch normal (3, NaN before the first decision),
switch count (1), the planner's n* at its last decision (3) and the n* estimator's state.
"""

from __future__ import annotations

import numpy as np

from ..core.normal_estimator_model import STATE_SIZE
from ..core.rotations import finite_vector

N_STAR, SEEN, BRANCH, SWITCHES, PLAN_SEEN = slice(0, 3), 3, slice(4, 7), 7, slice(8, 11)
NSTATE = slice(11, 11 + STATE_SIZE)
NF_ROWS = slice(0, NSTATE.stop)


def initial_nf_state(planner, controller) -> np.ndarray:
    """The rows' values before the initialisation events: the prior n* (unit), no switch, no
    decision, the n* estimator's initial state."""
    return np.concatenate([planner.n_star_prior / np.linalg.norm(planner.n_star_prior), [0.0], np.full(3, np.nan),
                           [0.0], np.full(3, np.nan), controller.normals.initial_state()])


def reference_normal(branch, n_star):
    """The normal the law chooses its branch by: the branch decided at the step's start, else
    (NaN before the first decision) the planner's n* — the controller's reference_normal."""
    return branch if finite_vector(branch) else n_star


def decision(controller, p, d, time_s: float):
    """The controller's step-start BranchDecision for the frame ``p`` (8, px) and the rows ``d``
    (memoised by its BranchTracker: the re-plan and the decision ask for the same one)."""
    return controller.branches.decide(np.array(p, dtype=float), d[N_STAR].copy(), d[BRANCH].copy(),
                                      d[PLAN_SEEN].copy(), d[NSTATE].copy(), time_s)


def replan(planner, controller, p, d, time_s: float, dec=None):
    """The planner's re-plan at a step start: (Υ_d (6), n* (3), switches seen) when the
    controller's switch count, a switch seen now included, exceeds the switches seen; else None.
    ``dec``: the :func:`decision` at these values when the caller has it."""
    dec = decision(controller, p, d, time_s) if dec is None else dec
    count = d[SWITCHES] + dec.switch
    if count <= d[SEEN]:
        return None
    n_branch = dec.estimate if dec.replan_normal is None else dec.replan_normal
    return planner.replanned_pose(p, n_branch), n_branch, count


def track_branch(controller, p, d, time_s: float, log, dec=None) -> np.ndarray | None:
    """The controller's step-start decision on the rows ``d`` the re-plan left: the new rows
    (``NF_ROWS``), or None when nothing changes. ``log()`` gives the BranchLog a switch is
    appended to; ``dec``: the :func:`decision` at these rows when the caller has it (a step
    start that did not re-plan asks for the one its re-plan saw)."""
    dec = decision(controller, p, d, time_s) if dec is None else dec
    n_old, plan_seen, count, nstate = d[BRANCH].copy(), d[PLAN_SEEN].copy(), d[SWITCHES], d[NSTATE].copy()
    n_new, new_count = controller.branches.update(dec, n_old, plan_seen, count, time_s, log)
    # (a == b).all() is np.array_equal for arrays of one shape (NaN unequal), without its wrapper
    if new_count == count and n_new is n_old and (d[N_STAR] == plan_seen).all() and (dec.nstate == nstate).all():
        return None
    rows = np.array(d[NF_ROWS], dtype=float)
    rows[SWITCHES], rows[BRANCH], rows[PLAN_SEEN], rows[NSTATE] = new_count, n_new, d[N_STAR], dec.nstate
    return rows


class QuietStep:
    """One step-start event's memo of "nothing changes": the frame and the rows of its last call
    that changed nothing, kept only where the decision did not depend on the time
    (:meth:`~nfvs_drake.systems.branch_tracking.BranchTracker.time_free`: a held camera frame).
    The event is then a pure function of the frame and the rows, so the same two give the same
    nothing, and the hardware servo's ticks between two camera frames skip the decision (the
    free-flying loop does without: there its decision memo already answers a held frame, and
    the shortcut measured no gain)."""

    def __init__(self, branches):
        self.branches, self._key = branches, None

    def holds(self, p, d) -> bool:
        """Whether the event at the frame ``p`` (8, px) and the rows ``d`` changes nothing, as known."""
        return self._key is not None and self._key == (p.tobytes(), d.tobytes())

    def note(self, p, d, changed: bool) -> None:
        """Record the outcome of the event at ``p`` and ``d``."""
        self._key = None if changed or not self.branches.time_free(p, d[NSTATE]) else (p.tobytes(), d.tobytes())


__all__ = ["BRANCH", "NF_ROWS", "NSTATE", "N_STAR", "PLAN_SEEN", "QuietStep", "SEEN", "SWITCHES", "decision", "initial_nf_state",
           "reference_normal", "replan", "track_branch"]
