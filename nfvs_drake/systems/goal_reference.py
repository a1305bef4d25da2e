"""GoalReference: the planner's stand-in for baselines that regulate straight to the goal."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from .log_record import LogRecord


class GoalReference(LeafSystem):
    """Stands in for the planner when a baseline regulates straight to the goal: constant
    outputs with the planner's port names — ``upsilon_d`` = Υ* (6), ``upsilon_d_dot`` = 0,
    ``desired_features`` = goal image (8, px), ``navigation_function`` = 0,
    ``time_scaling`` = 1, ``desired_camera_twist`` = 0 (6), ``n_star`` = prior (3),
    ``gamma_d`` = 1 (the goal camera's d/d*), ``stall_measure`` = 1. Its
    ``features`` input (like the planner's) is not read."""

    def __init__(self, goal_features, n_star_prior):
        super().__init__()
        g = np.asarray(goal_features, dtype=float).reshape(8)
        self.DeclareVectorInputPort("features", 8)
        values = {"upsilon_d": np.r_[g[:2], np.zeros(4)], "upsilon_d_dot": np.zeros(6), "desired_features": g,
                  "navigation_function": np.zeros(1), "time_scaling": np.ones(1), "desired_camera_twist": np.zeros(6),
                  "n_star": np.asarray(n_star_prior, dtype=float) / np.linalg.norm(n_star_prior),
                  "gamma_d": np.ones(1), "stall_measure": np.ones(1)}
        self.speed_limits = None
        record = LogRecord(self)
        for name, value in values.items():
            record.output(name, len(value), lambda c, v=value: v, {self.nothing_ticket()})
        record.declare({self.nothing_ticket()})


__all__ = ["GoalReference"]
