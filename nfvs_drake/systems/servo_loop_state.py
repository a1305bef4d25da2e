"""The fused NF loop's state layout and one evaluation of it
(:class:`~nfvs_drake.systems.FreeFlyingServoLoop`)."""

from __future__ import annotations

import numpy as np

from ..core.camera_pose import unit_pose
from .nf_step_events import NF_ROWS
from .twist_hold import held_twist

CAMERA, UPSILON_D, Z1_HAT = slice(0, 7), slice(7, 13), 13  # rows of the continuous state
# Rows of the one discrete state vector: first nf_step_events' (the planner's n* and switches
# seen, the controller's branch normal, switch count, the planner's n* at its last decision and
# the n* estimator's state). With a sampled camera, then: the held frame (8, px) and frames
# taken, the held Υ_d (6) and samples taken — the two FrameSampleHolds of the modular loop —,
# and whether the latest frame was valid (the features hold's ``valid``: 1, or 0 when a board's
# frame failed its fit); with the feature filter then its estimate (8, px), variance (px²), the
# twist of its last update (6) and updates (1).
_H = NF_ROWS.stop
FEATURES_HELD, FRAMES, UPSILON_D_HELD, UPSILON_D_SAMPLES = slice(_H, _H + 8), _H + 8, slice(_H + 9, _H + 15), _H + 15
VALID = _H + 16
ESTIMATE, VARIANCE, LAST_TWIST, UPDATES = slice(_H + 17, _H + 25), _H + 25, slice(_H + 26, _H + 32), _H + 32


NO_HOLD = (np.zeros(8), np.zeros(6))  # the kernel's held-frame arguments of a continuous camera (unused)


class LoopEvaluation:
    """One evaluation of :class:`FreeFlyingServoLoop`: state ``x``, the camera's m̄_i
    (``points_C``, m) and p̄ (``features``, px, true), the PlannerEvaluation, the LawOutputs,
    the planner's n* and what the camera measures (``measured``: the held frame when sampled),
    what the servo reads (``filtered``: the feature filter's estimate, else ``measured``),
    whether that frame is valid, and the twist applied to the camera (``applied``: the law's,
    or zero while the frame is invalid — the TwistHold's output)."""

    __slots__ = ("x", "points_C", "features", "plan", "law", "n_star", "measured", "nstate", "valid", "applied",
                 "filtered", "x_dot")

    def __init__(self, x, points_C, features, plan, law, n_star, measured, nstate, valid=True, filtered=None):
        self.x, self.points_C, self.features, self.plan, self.law = x, points_C, features, plan, law
        self.n_star, self.measured = n_star, measured  # the planner's plane normal (goal frame)
        self.filtered = measured if filtered is None else filtered  # what the servo reads (the filter's output)
        self.nstate = nstate  # the n* estimator's state
        self.valid, self.applied = valid, held_twist(law.twist, valid)
        self.x_dot = None  # ẋ (14) when the compiled evaluation computed it (else the caller derives it)

    def pose(self) -> np.ndarray:
        """camera.pose: the unit quaternion (w, x, y, z) of R_WC, then p_WC (m)."""
        return unit_pose(self.x[CAMERA])


__all__ = ["CAMERA", "ESTIMATE", "FEATURES_HELD", "FRAMES", "LAST_TWIST", "NO_HOLD", "UPDATES", "UPSILON_D",
           "UPSILON_D_HELD", "UPSILON_D_SAMPLES", "VALID", "VARIANCE", "Z1_HAT", "LoopEvaluation"]
