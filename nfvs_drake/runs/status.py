"""How a run ended: one status per way, and the one function that decides it.

The monitor (``monitor.py``) records what happened during the simulation as events; after
the run, :func:`classify_run` turns the events and the convergence check into a
:class:`RunStatus` and its message. Metrics, the CLI and the comparison table all read that
status; nothing else decides it.
"""

from __future__ import annotations

import dataclasses
import math

from ..kinds import StrKind


class RunStatus(StrKind):
    """Every way a run can end (precedence: the first that applies, in this order)."""

    INTERRUPTED = "interrupted"  # stopped by SIGINT (Ctrl-C) or SIGTERM; the partial results are kept
    ERROR = "error"  # an unexpected exception inside a system; the message says which, and when
    HARDWARE_TIMEOUT = "hardware_timeout"  # the robot's status stopped (or never came): the arm was told to hold
    DIVERGED = "diverged"  # a target point got farther than divergence_depth_factor × z1*
    WORKSPACE_EXCEEDED = "workspace_exceeded"  # the camera left the workspace bound around the goal
    SELF_OCCLUSION = "self_occlusion"  # the desired or actual camera reached the target plane (γ → 0, eq. 55)
    PLANNER_LOCAL_MINIMUM = "planner_local_minimum"  # eq. 28 stalled with ∇φ ∈ NS(L_Υdᵀ) (Remark 2)
    FEATURES_LOST = "features_lost"  # the rendered camera lost a marker and the hold time ran out
    FEATURES_LEFT_FOV = "features_left_fov"  # a target point left the image or got behind the camera
    CONVERGED = "converged"  # the feature error ended and stayed below the threshold
    TIMEOUT = "timeout"  # none of the above, but not converged within the duration


@dataclasses.dataclass
class InterruptedEvent:
    """The run was stopped by a signal (Ctrl-C = SIGINT, or SIGTERM)."""

    time_s: float  # simulated time at which it stopped
    signal: str  # "SIGINT" or "SIGTERM"

    def message(self) -> str:
        return f"interrupted by {self.signal} at t = {self.time_s:.3f} s; the results up to then are kept"


@dataclasses.dataclass
class HardwareTimeoutEvent:
    """The robot driver's status stopped arriving (or never arrived): the controller commanded
    a hold at the last measured position and ended."""

    time_s: float  # controller time when the watchdog fired (or the wait for the first status ended)
    channel: str
    status_age_s: float  # age of the newest status when it fired, s (inf: none ever arrived)
    timeout_s: float  # the watchdog's limit, s

    def message(self) -> str:
        if self.status_age_s == math.inf:
            return (f"no status on {self.channel} within {self.timeout_s:g} s: is the robot driver (or "
                    "`nfvs-drake hardware-sim`) running on this LCM bus?")
        return (f"the robot's status on {self.channel} stopped: the newest was {1e3 * self.status_age_s:.1f} ms old "
                f"(limit {1e3 * self.timeout_s:.1f} ms) at t = {self.time_s:.3f} s; the arm was told to hold")


@dataclasses.dataclass
class FovExitEvent:
    """The first time a target point was outside the image bounds or behind the camera."""

    time_s: float
    points: list[int]  # 0-based indices of the points outside (or behind)
    margin_px: float  # border margin at that time (negative outside, -inf behind)

    def message(self) -> str:
        return f"target point(s) {self.points} left the field of view at t = {self.time_s:.3f} s"


@dataclasses.dataclass
class DivergedEvent:
    """A target point got too far from the camera."""

    time_s: float
    max_depth_m: float
    depth_factor: float  # the scenario's divergence_depth_factor

    def message(self) -> str:
        return (f"the camera diverged: a target point {self.max_depth_m:.2f} m away "
                f"(> {self.depth_factor:g} × z1*) at t = {self.time_s:.3f} s")


@dataclasses.dataclass
class WorkspaceExceededEvent:
    """The camera got farther than ``workspace_max_distance_m`` from the goal camera."""

    time_s: float
    distance_m: float
    bound_m: float

    def message(self) -> str:
        return (f"the camera left the workspace at t = {self.time_s:.3f} s: {self.distance_m:.3f} m from the goal "
                f"camera, bound {self.bound_m:g} m (workspace_max_distance_m)")


@dataclasses.dataclass
class SelfOcclusionEvent:
    """The desired (planner) or actual (homography) camera came within the scenario's
    ``self_occlusion_gamma`` of the target plane: γ = d/d* (eq. 55) fell below it."""

    time_s: float
    camera: str  # "desired" or "actual"
    gamma: float
    threshold: float

    def message(self) -> str:
        return (f"the {self.camera} camera reached the target plane: γ = d/d* = {self.gamma:.3g} "
                f"< {self.threshold:g} at t = {self.time_s:.3f} s (eq. 55)")


@dataclasses.dataclass
class PlannerStallEvent:
    """The planner stopped short of the goal: φ stayed above ``planner_stall_phi`` while
    ‖L_Υdᵀ∇φ‖/(‖L_Υd‖‖∇φ‖) stayed below ``planner_stall_ratio`` for ``planner_stall_time_s``
    — a critical point of φ∘Π that is not the goal (Theorem 1's assumption fails)."""

    time_s: float  # when the stall was confirmed
    since_s: float  # when it began
    phi: float
    stall_measure: float
    upsilon_d: list[float]

    def message(self) -> str:
        return (f"the planner stalled in a spurious minimum at t = {self.since_s:.3f} s: φ = {self.phi:.3g}, "
                f"‖L_Υdᵀ∇φ‖/(‖L_Υd‖‖∇φ‖) = {self.stall_measure:.2g}, Υ_d = "
                f"{[round(v, 4) for v in self.upsilon_d]}")


@dataclasses.dataclass
class FeaturesLostEvent:
    """The first frame in which the detector missed a marker."""

    time_s: float
    missing_markers: list[int]
    reasons: list[str]  # per marker, '' where valid
    hold_s: float  # how long the arm holds before the run ends

    def message(self) -> str:
        return (f"marker(s) {self.missing_markers} lost at t = {self.time_s:.3f} s "
                f"({'; '.join(r for r in self.reasons if r)}); the arm held for {self.hold_s} s")


@dataclasses.dataclass
class RunEvents:
    """What the monitor (and the simulator) recorded; None where it did not happen."""

    interrupted: InterruptedEvent | None = None
    error: str | None = None  # "ExceptionType: message at t = … s"
    hardware_timeout: HardwareTimeoutEvent | None = None
    diverged: DivergedEvent | None = None
    workspace_exceeded: WorkspaceExceededEvent | None = None
    self_occlusion: SelfOcclusionEvent | None = None
    planner_stall: PlannerStallEvent | None = None
    features_lost: FeaturesLostEvent | None = None
    fov_exit: FovExitEvent | None = None


@dataclasses.dataclass(frozen=True)
class ConvergenceCheck:
    """The numbers convergence is judged on (from the metrics of the true features)."""

    final_error_px: float | None  # max over the 8 coordinates at the end, px
    time_to_converge_s: float | None  # first time after which the error stays below the threshold
    threshold_px: float
    min_border_margin_px: float  # over the whole run, px

    def converged(self) -> bool:
        return (self.min_border_margin_px > 0 and self.time_to_converge_s is not None
                and self.final_error_px is not None and self.final_error_px < self.threshold_px)


def classify_run(events: RunEvents, convergence: ConvergenceCheck, duration_s: float) -> tuple[RunStatus, str]:
    """(status, message) of a finished run; the message is empty for ``converged``."""
    if events.interrupted is not None:
        return RunStatus.INTERRUPTED, events.interrupted.message()
    if events.error is not None:
        return RunStatus.ERROR, events.error
    if events.hardware_timeout is not None:
        return RunStatus.HARDWARE_TIMEOUT, events.hardware_timeout.message()
    if events.diverged is not None:
        return RunStatus.DIVERGED, events.diverged.message()
    if events.workspace_exceeded is not None:
        return RunStatus.WORKSPACE_EXCEEDED, events.workspace_exceeded.message()
    if events.self_occlusion is not None:
        return RunStatus.SELF_OCCLUSION, events.self_occlusion.message()
    if events.planner_stall is not None:
        return RunStatus.PLANNER_LOCAL_MINIMUM, events.planner_stall.message()
    if events.features_lost is not None:
        return RunStatus.FEATURES_LOST, events.features_lost.message()
    if events.fov_exit is not None:
        return RunStatus.FEATURES_LEFT_FOV, events.fov_exit.message()
    if convergence.final_error_px is not None and not math.isfinite(convergence.final_error_px):
        # never a silent NaN
        return RunStatus.ERROR, f"the final feature error is not finite ({convergence.final_error_px})"
    if convergence.converged():
        return RunStatus.CONVERGED, ""
    if convergence.final_error_px is None:
        return RunStatus.TIMEOUT, f"no feature error could be measured after {duration_s:g} s"
    return RunStatus.TIMEOUT, f"feature error {convergence.final_error_px:.3g} px after {duration_s:g} s"


__all__ = ["ConvergenceCheck", "DivergedEvent", "FeaturesLostEvent", "FovExitEvent", "HardwareTimeoutEvent",
           "InterruptedEvent", "PlannerStallEvent", "RunEvents", "RunStatus", "SelfOcclusionEvent",
           "WorkspaceExceededEvent", "classify_run"]
