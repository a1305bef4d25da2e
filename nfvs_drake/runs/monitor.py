"""The simulator monitor of a run: records events, stops the simulation when one is
terminal, tracks the smallest border margin and prints progress.

It reads the loop through one interface, ``loop.monitored_signals()``
(:mod:`nfvs_drake.builders.monitored_signals`: the true features, the point depths, the
planner's record with γ_d, φ, the stall measure and Υ_d, γ and the camera pose — values the
loggers compute anyway), and for a frame-based camera ``camera.features_valid``,
``camera.marker_valid``, ``camera.frame_time`` and the detector's per-context log; it never
decides the run's status (see ``status.py``).
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from pydrake.systems.framework import EventStatus

from ..builders import ports
from ..builders.fused_loop import FusedServoLoop
from ..builders.loop import ServoLoop
from .interruption import StopRequest
from .status import (
    DivergedEvent,
    FeaturesLostEvent,
    FovExitEvent,
    InterruptedEvent,
    PlannerStallEvent,
    RunEvents,
    SelfOcclusionEvent,
    WorkspaceExceededEvent,
)


class RunMonitor:
    """Call with the root context after every step (``Simulator.set_monitor``).

    Stops the run when a target point gets behind the camera or leaves the image (unless
    ``stop_at_fov_exit`` is False: then it only records the first exit), when a point gets
    farther than ``divergence_depth_factor`` × z1*, when the camera leaves the workspace
    bound (``workspace_max_distance_m`` from the goal camera), when the rendered camera's features
    have been lost for ``camera.features_lost_hold_s``, when the desired or actual camera
    reaches the target plane (γ < ``self_occlusion_gamma``), when the planner stalls in a
    spurious minimum (``planner_stall_*``) and when ``stop`` is requested (a signal).
    Prints a progress line every 10 % of ``duration`` when ``progress``.
    """

    def __init__(self, loop: ServoLoop | FusedServoLoop, duration: float, progress: bool, stop_at_fov_exit: bool = True,
                 stop: StopRequest | None = None):
        self.loop, self.duration, self.progress = loop, duration, progress
        self.stop = stop if stop is not None else StopRequest()
        self.stop_at_fov_exit = stop_at_fov_exit
        s = loop.scenario
        self.max_depth = s.divergence_depth_factor * s.z1_star_true_m()
        self.bounds = s.image_bounds
        self.min_margin = math.inf
        self.events = RunEvents()
        self.next_report = 0.0
        self.t_wall = time.perf_counter()
        self.detector = loop.detector
        self.hold_s = s.camera.features_lost_hold_s
        d = loop.diagram
        signals = loop.monitored_signals()  # the same interface for the modular and the fused loop
        self._read = signals.read
        planner_fields = signals.planner_fields
        self._gamma_d_at = planner_fields["gamma_d"].start
        self._phi_at = planner_fields["navigation_function"].start
        self._stall_at = planner_fields["stall_measure"].start
        self._upsilon_d_at = planner_fields["upsilon_d"]
        self._stall_since: float | None = None
        self._goal_position = s.X_WG().translation()
        self._self_occlusion_gamma = s.self_occlusion_gamma
        if self.detector is not None:
            self._valid = d.GetOutputPort(ports.FEATURES_VALID)
            self._marker_valid = d.GetOutputPort("camera.marker_valid")
            self._frame_time = d.GetOutputPort("camera.frame_time")

    def __call__(self, root_context):
        t = root_context.get_time()
        if self.stop.requested:
            self.events.interrupted = InterruptedEvent(time_s=t, signal=self.stop.signal_name)
            return EventStatus.ReachedTermination(self.loop.diagram, self.events.interrupted.message())
        features, depths, planner, gamma_of, pose = self._read(root_context)  # a MonitoredSample
        margin = self.bounds.border_margin(features)  # NaN when a feature is not finite
        margin = margin if margin == margin else -math.inf
        self.min_margin = min(self.min_margin, margin)
        if self.progress and t >= self.next_report:
            print(f"[{self.loop.scenario.name}] t = {t:6.2f} / {self.duration:.2f} s  "
                  f"({100 * t / self.duration:3.0f} %)  wall {time.perf_counter() - self.t_wall:6.1f} s  "
                  f"border margin {margin:6.1f} px", file=sys.stderr, flush=True)
            self.next_report += self.duration / 10.0
        ev = self.events
        if self.detector is not None:
            if ev.features_lost is None and self._valid.Eval(root_context)[0] < 0.5:
                ok = self._marker_valid.Eval(root_context) > 0.5
                frame_t = float(self._frame_time.Eval(root_context)[0])
                losses = self.detector.FindLog(root_context).loss_events
                ev.features_lost = FeaturesLostEvent(time_s=frame_t, missing_markers=np.flatnonzero(~ok).tolist(),
                                                     reasons=list(losses[-1].reasons) if losses else [],
                                                     hold_s=self.hold_s)
                if self.progress:
                    print(f"[{self.loop.scenario.name}] marker(s) {ev.features_lost.missing_markers} lost at "
                          f"t = {frame_t:.3f} s ({ev.features_lost.reasons}); commanding zero twist",
                          file=sys.stderr, flush=True)
            if ev.features_lost is not None and t >= ev.features_lost.time_s + self.hold_s:
                return EventStatus.ReachedTermination(self.loop.diagram, ev.features_lost.message())
        for camera, gamma in (("desired", float(planner[self._gamma_d_at])), ("actual", gamma_of())):
            if gamma < self._self_occlusion_gamma:
                ev.self_occlusion = SelfOcclusionEvent(time_s=t, camera=camera, gamma=gamma,
                                                       threshold=self._self_occlusion_gamma)
                return EventStatus.ReachedTermination(self.loop.diagram, ev.self_occlusion.message())
        stall = self._check_stall(planner, t)
        if stall is not None:
            return stall
        # numpy's NaN semantics: a NaN depth makes both extremes NaN (no comparison holds)
        max_depth, min_depth = (max(depths), min(depths)) if not any(z != z for z in depths) else (math.nan, math.nan)
        if max_depth > self.max_depth:
            ev.diverged = DivergedEvent(time_s=t, max_depth_m=float(max_depth),
                                        depth_factor=self.loop.scenario.divergence_depth_factor)
            return EventStatus.ReachedTermination(self.loop.diagram, ev.diverged.message())
        s = self.loop.scenario
        bound = s.workspace_max_distance_m
        if bound > 0:
            distance = float(np.linalg.norm(pose()[4:7] - self._goal_position))
            if distance > bound:
                ev.workspace_exceeded = WorkspaceExceededEvent(time_s=t, distance_m=distance, bound_m=bound)
                return EventStatus.ReachedTermination(self.loop.diagram, ev.workspace_exceeded.message())
        behind = min_depth <= 0.0
        if behind or margin <= 0.0:
            if ev.fov_exit is None:
                pts = np.flatnonzero((np.asarray(depths) <= 0.0) | ~self._inside(features)).tolist()
                ev.fov_exit = FovExitEvent(time_s=t, points=pts, margin_px=margin)
            if self.stop_at_fov_exit or behind:
                return EventStatus.ReachedTermination(self.loop.diagram, ev.fov_exit.message())
        return EventStatus.Succeeded()

    def _check_stall(self, planner_record, t):
        s = self.loop.scenario
        phi = float(planner_record[self._phi_at])
        ratio = float(planner_record[self._stall_at])
        if not (phi > s.planner_stall_phi and ratio < s.planner_stall_ratio):
            self._stall_since = None
            return None
        if self._stall_since is None:
            self._stall_since = t
        if t - self._stall_since < s.planner_stall_time_s:
            return None
        self.events.planner_stall = PlannerStallEvent(time_s=t, since_s=self._stall_since, phi=phi, stall_measure=ratio,
                                                      upsilon_d=planner_record[self._upsilon_d_at].tolist())
        return EventStatus.ReachedTermination(self.loop.diagram, self.events.planner_stall.message())

    def _inside(self, features):
        p = np.asarray(features).reshape(4, 2)
        b = self.bounds
        with np.errstate(invalid="ignore"):
            return (p[:, 0] > b.u_min) & (p[:, 0] < b.u_max) & (p[:, 1] > b.v_min) & (p[:, 1] < b.v_max)


__all__ = ["RunMonitor"]
