"""What the simulator and the run monitor recorded of one run, besides its logged signals:
the typed input of :func:`~nfvs_drake.runs.metrics.compute_metrics`."""

from __future__ import annotations

import dataclasses

from ..robot.iiwa_model import JointLimits
from .status import RunEvents


@dataclasses.dataclass(frozen=True)
class RunRecord:
    """The facts of a run that metrics.json reports next to what its logs give."""

    wall_time_s: float  # wall-clock time of the simulation, s
    sim_time_s: float  # simulated time reached, s
    integrator_steps: int
    derivative_evaluations: int
    min_border_margin_px: float  # smallest distance of a true feature to the image border, px (−inf: behind)
    events: RunEvents  # what the monitor (and the simulator) recorded
    # v_cd is logged per metre of z1* without speed limits (eq. B.3): the factor to m/s (m), else 1
    desired_speed_scale_m: float = 1.0
    joint_limits: JointLimits | None = None  # the arm's limits (None for the free camera)
    branch_switches: list[dict] = dataclasses.field(default_factory=list)  # BranchSwitchEvent dicts

    def event(self, name: str) -> dict | None:
        """The event ``name`` of :class:`~nfvs_drake.runs.status.RunEvents` (``fov_exit``,
        ``diverged``, …) as the dict metrics.json holds; None where it did not happen."""
        event = getattr(self.events, name)
        return dataclasses.asdict(event) if event is not None else None


__all__ = ["RunRecord"]
