"""What the adaptive homography controller records: its branch switches (per Context) and
the outputs of one law evaluation (eqs. 40–42 and what is logged with them)."""

from __future__ import annotations

import dataclasses
import math


@dataclasses.dataclass
class BranchSwitchEvent:
    """The planner re-planned with a new estimate of n* (n_previous: the plan's normal before)."""

    time_s: float
    angle_deg: float  # between the old and the new branch normal
    n_previous: list[float]
    n_new: list[float]
    reason: str  # "evidence": the frames' evidence says the other branch is the constant one;
    #             "invalid": the branch in use stopped being a valid decomposition
    cone_deg: float = math.nan  # the estimate's 95 % cone at the re-plan, deg
    evidence: float = math.nan  # the evidence against the branch left (CUSUM; see core/normal_estimation)


@dataclasses.dataclass
class BranchLog:
    """What an :class:`AdaptiveHomographyController` recorded in one Context."""

    switches: list[BranchSwitchEvent] = dataclasses.field(default_factory=list)


class LawOutputs:
    """One evaluation of the controller: the commanded twist and what is logged with it."""

    __slots__ = ("twist", "e_v", "e_omega", "upsilon", "alpha1", "gamma", "saturation", "branch_normal",
                 "z1_hat_dot")

    def __init__(self, twist, e_v, e_omega, upsilon, alpha1, gamma, saturation, branch_normal, z1_hat_dot):
        self.twist, self.e_v, self.e_omega, self.upsilon = twist, e_v, e_omega, upsilon  # (6), (3), (3), (6)
        self.alpha1, self.gamma, self.saturation = alpha1, gamma, saturation  # α_1, d/d* (eq. 55), factor ≤ 1
        self.branch_normal, self.z1_hat_dot = branch_normal, z1_hat_dot  # n* of the branch (3), ż1* (m/s)

    @classmethod
    def of_kernel(cls, r, decomposition) -> LawOutputs:
        """The outputs in the tracking kernel's result ``r`` (``tracking_kernel.BranchLaw`` or its
        plain tuple, status OK) on ``decomposition`` (the estimator's Decomposition whose
        solutions it chose from) — the one place they are built from one."""
        return cls(r[5], r[3], r[4], r[2], float(decomposition.alphas[0]), decomposition.gamma, r[6],
                   decomposition.arrays.ns[r[1]], r[7])


__all__ = ["BranchLog", "BranchSwitchEvent", "LawOutputs"]
