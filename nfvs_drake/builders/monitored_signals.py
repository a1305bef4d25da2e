"""What the run monitor reads of a built loop, the same for every loop: the true features,
the point depths, the planner's log record (γ_d, φ, the stall measure, Υ_d), γ and the
camera pose. :class:`~nfvs_drake.builders.ServoLoop` and
:class:`~nfvs_drake.builders.FusedServoLoop` each make one (``monitored_signals()``), so
:class:`~nfvs_drake.runs.monitor.RunMonitor` has one code path for both."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import NamedTuple

import numpy as np


class MonitoredSample(NamedTuple):  # a NamedTuple: made at every integrator step, cheaply
    """One step's values (read from values the loggers compute anyway)."""

    features: np.ndarray  # true features p̄ (8, px)
    depths: list  # z_i of the 4 points in the camera frame (m)
    planner: np.ndarray  # the planner's record; fields at MonitoredSignals.planner_fields
    gamma: Callable[[], float]  # γ = d/d* of the measured homography (eq. 55), read on demand
    pose: Callable[[], np.ndarray]  # camera pose vector (7: quaternion, position m), read on demand


@dataclasses.dataclass(frozen=True)
class MonitoredSignals:
    """``read(root_context)`` → :class:`MonitoredSample`; ``planner_fields``: the slices of
    ``gamma_d``, ``navigation_function``, ``stall_measure`` and ``upsilon_d`` in its planner record."""

    read: Callable[[object], MonitoredSample]
    planner_fields: dict[str, slice]


__all__ = ["MonitoredSample", "MonitoredSignals"]
