"""MarkerFeatureDetector: camera frames → pixel features, sampled at the camera's frame rate."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from ..vision.apriltag_detection import TagBoardDetector
from ..vision.marker_detection import MarkerDetector
from .context_log import context_log, declare_context_log


@dataclasses.dataclass
class MarkerLossEvent:
    """A frame in which at least one marker was not valid."""

    time_s: float
    missing_markers: list[int]  # 0-based marker indices
    reasons: list[str]  # per marker, '' where valid


@dataclasses.dataclass
class DetectorLog:
    """What a :class:`MarkerFeatureDetector` recorded in one Context (see
    :meth:`MarkerFeatureDetector.FindLog`): the frames with a missing marker, the wall time
    spent rendering and detecting, and — when ``record_every`` > 0 — every n-th frame as
    (t s, H×W×3 uint8 RGB, features (8, px, NaN where invalid), valid)."""

    loss_events: list[MarkerLossEvent] = dataclasses.field(default_factory=list)
    render_s: float = 0.0
    detect_s: float = 0.0
    frames_timed: int = 0
    recorded_frames: list[tuple[float, np.ndarray, np.ndarray, bool]] = dataclasses.field(default_factory=list)
    last_reasons: list[str] = dataclasses.field(default_factory=list)  # the latest detection's, per marker


class MarkerFeatureDetector(LeafSystem):
    """Detects the target — the 4 coloured markers
    (:class:`~nfvs_drake.vision.marker_detection.MarkerDetector`) or an AprilTag board
    (:class:`~nfvs_drake.vision.apriltag_detection.TagBoardDetector`) — once per camera frame
    and holds the result until the next frame (zero-order hold).

    A periodic discrete update at ``frame_rate_hz`` reads the colour image, so the renderer
    runs once per frame and never inside the continuous integration. Until the first
    update, the outputs are computed from the current image directly — this is how the
    planner's initialisation event sees the first image (p̄_d(0) = p̄(0)).

    Ports:
      input ``color_image`` (ImageRgba8U, from RgbdSensor).
      outputs ``features`` (8, px: the last frame in which all four markers were valid —
      never NaN, never a partial detection), ``valid`` (1: 1 when the latest frame had all
      four markers, else 0), ``marker_valid`` (4), ``marker_pixel_counts`` (4, px),
      ``frame_time`` (1, s: time of the latest frame); for a board also the detector's
      ``extra_outputs``: ``corners`` (2N, px, undistorted, NaN where not detected),
      ``corner_valid`` (N: per corner, detected and an inlier of the fit), ``residual_px``
      (1: RMS of the fit) and ``tags_seen`` (1). For a board, ``marker_valid`` i says whether
      the tag of outer corner i was seen (the feature is predicted from the others when not)
      and ``marker_pixel_counts`` i is that tag's area (px²).
    State: discrete groups ``features`` (8), ``valid`` (1), ``marker_valid`` (4),
    ``marker_pixel_counts`` (4), ``frame_time`` (1), ``frames`` (1: frames processed), then
    one per extra output.
    With ``stamped`` (frames that arrive from a camera driver, e.g. over LCM) the update runs
    every ``poll_period_s`` instead and detects only when the extra input ``frame_stamp``
    (1, s: the capture time of the frame on ``color_image``, < 0 while there is none) has
    changed; state group and output ``frame_stamp`` hold the processed frame's stamp; every
    output is then the state (before the first frame the initial features, not valid), and
    :meth:`detect_now` processes the current frame outside the simulation.
    Per-context log (:meth:`FindLog`, a :class:`DetectorLog`): marker-loss events with
    their reasons, render/detect wall times, and every ``record_every``-th frame (0 = none).
    """

    def __init__(self, detector: MarkerDetector | TagBoardDetector, frame_rate_hz: float, initial_features, *,
                 record_every: int = 0, stamped: bool = False, poll_period_s: float = 0.005):
        super().__init__()
        if not frame_rate_hz > 0:
            raise ValueError("frame_rate_hz must be positive")
        self.detector = detector
        self.period = float(poll_period_s) if stamped else 1.0 / float(frame_rate_hz)
        self.stamped = bool(stamped)
        self.record_every = int(record_every)
        self._image = self.DeclareAbstractInputPort("color_image", AbstractValue.Make(ImageRgba8U()))
        initial = {"features": np.asarray(initial_features, dtype=float).reshape(8), "valid": [0.0],
                   "marker_valid": np.zeros(4), "marker_pixel_counts": np.zeros(4), "frame_time": [0.0],
                   "frames": [0.0]}
        if self.stamped:
            self._stamp_in = self.DeclareVectorInputPort("frame_stamp", 1)
            initial["frame_stamp"] = [-1.0]
        self.extra_outputs = dict(getattr(detector, "extra_outputs", {}))
        initial.update({name: np.zeros(size) for name, size in self.extra_outputs.items()})
        self._groups = {name: self.DeclareDiscreteState(BasicVector(np.asarray(v, dtype=float)))
                        for name, v in initial.items()}
        self._log = declare_context_log(self, "detector log", DetectorLog)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)
        names = ("features", "valid", "marker_valid", "marker_pixel_counts", "frame_time", *self.extra_outputs,
                 *(["frame_stamp"] if self.stamped else []))
        if self.stamped:  # frames come when they come: every output is state (no Python call to evaluate one)
            for name in names:
                self.DeclareStateOutputPort(name, self._groups[name])
        else:
            deps = {self.xd_ticket(), self._image.ticket()}
            for name in names:
                self.DeclareVectorOutputPort(name, len(initial[name]), self._make_output(name),
                                             prerequisites_of_calc=deps)

    def FindLog(self, context) -> DetectorLog:
        """The detector's log in ``context`` (its own or the root Context)."""
        return context_log(self._log, self.GetMyContextFromRoot(context))

    def state(self, context) -> dict[str, np.ndarray]:
        """The discrete state by group name (copies)."""
        return {name: context.get_discrete_state(i).value().copy() for name, i in self._groups.items()}

    def detect_now(self, context) -> None:
        """Stamped: detect in the current frame now and hold the result (``context``: the root
        Context) — the hardware run's wait for a detected target, before the simulation's
        first update."""
        mine = self.GetMyMutableContextFromRoot(context)
        if not self._has_frame(mine):
            return
        x = self._detect(mine, self.state(mine), mine.get_time(), record=False)
        for name, index in self._groups.items():
            mine.get_mutable_discrete_state(index).SetFromVector(x[name])

    def _make_output(self, name):
        group, frames = self._groups[name], self._groups["frames"]

        def calc(context, output):
            if context.get_discrete_state(frames).value()[0] == 0 and self._has_frame(context):
                # none processed yet: detect in the current image
                output.SetFromVector(self._detect(context, self.state(context), context.get_time(), record=False)[name])
                return
            output.SetFromVector(context.get_discrete_state(group).value())
        return calc

    def _has_frame(self, context) -> bool:
        return not self.stamped or self._stamp_in.Eval(context)[0] >= 0

    def _detect(self, context, x: dict, t: float, record: bool = True) -> dict:
        t0 = time.perf_counter()
        rgb = self._image.Eval(context).data  # renders the frame
        t1 = time.perf_counter()
        det = self.detector.detect(rgb)
        log = context_log(self._log, context)
        log.render_s += t1 - t0
        log.detect_s += time.perf_counter() - t1
        log.frames_timed += 1
        log.last_reasons = list(det.reasons)
        x = dict(x)
        if det.valid:
            x["features"] = det.features
        x["valid"] = [1.0 if det.valid else 0.0]
        x["marker_valid"] = det.marker_valid
        x["marker_pixel_counts"] = det.pixel_counts
        x["frame_time"] = [t]
        x["frames"] = [x["frames"][0] + 1]
        if self.stamped:
            x["frame_stamp"] = [float(self._stamp_in.Eval(context)[0])]
        for name in self.extra_outputs:
            x[name] = det.extra[name]
        if not det.valid and (not log.loss_events or log.loss_events[-1].time_s != t):
            log.loss_events.append(MarkerLossEvent(time_s=t, missing_markers=np.flatnonzero(~det.marker_valid).tolist(),
                                                   reasons=list(det.reasons)))
        if record and self.record_every > 0 and (int(x["frames"][0]) - 1) % self.record_every == 0:
            log.recorded_frames.append((t, np.array(rgb[:, :, :3], copy=True), det.features.copy(), det.valid))
        return x

    def _update(self, context, discrete_state):
        if self.stamped:
            stamp = self._stamp_in.Eval(context)[0]
            if stamp < 0 or stamp == context.get_discrete_state(self._groups["frame_stamp"]).value()[0]:
                return  # no new frame since the last one processed (checked before any copy: most polls)
        x = self._detect(context, self.state(context), context.get_time())
        for name, index in self._groups.items():
            discrete_state.get_mutable_vector(index).SetFromVector(x[name])


__all__ = ["DetectorLog", "MarkerFeatureDetector", "MarkerLossEvent"]
