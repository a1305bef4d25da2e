"""MarkerFeatureDetector: camera frames → pixel features, sampled at the camera's frame rate."""

from __future__ import annotations

import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from ..marker_detection import MarkerDetector


class MarkerFeatureDetector(LeafSystem):
    """Detects the 4 coloured markers (:class:`~nfvs_drake.marker_detection.MarkerDetector`)
    once per camera frame and holds the result until the next frame (zero-order hold).

    A periodic discrete update at ``frame_rate_hz`` reads the colour image, so the renderer
    runs once per frame and never inside the continuous integration. Until the first
    update, the outputs are computed from the current image directly — this is how the
    planner's initialisation event sees the first image (p̄_d(0) = p̄(0)).

    Ports:
      input ``color_image`` (ImageRgba8U, from RgbdSensor).
      outputs ``features`` (8, px: the last frame in which all four markers were valid —
      never NaN, never a partial detection), ``valid`` (1: 1 when the latest frame had all
      four markers, else 0), ``marker_valid`` (4), ``marker_pixel_counts`` (4, px),
      ``frame_time`` (1, s: time of the latest frame).
    State: discrete [features (8), valid, marker_valid (4), counts (4), frame time,
    frames processed] (19).

    ``record_every`` > 0 keeps every n-th frame (image, features, validity) in
    ``recorded_frames`` for videos — a Python-side recording like a logger, not state.
    """

    def __init__(self, detector: MarkerDetector, frame_rate_hz: float, initial_features, *, record_every: int = 0):
        super().__init__()
        if not frame_rate_hz > 0:
            raise ValueError("frame_rate_hz must be positive")
        self.detector = detector
        self.period = 1.0 / float(frame_rate_hz)
        self.record_every = int(record_every)
        self.recorded_frames: list[tuple[float, np.ndarray, np.ndarray, bool]] = []
        self.events: list[dict] = []
        # Wall time spent rendering (RgbdSensor evaluation) and detecting, and frame count.
        self.timing = {"render_s": 0.0, "detect_s": 0.0, "frames": 0}
        self._image = self.DeclareAbstractInputPort("color_image", AbstractValue.Make(ImageRgba8U()))
        x0 = np.concatenate([np.asarray(initial_features, dtype=float).reshape(8), [0.0], np.zeros(4), np.zeros(4),
                             [0.0, 0.0]])
        self._state = self.DeclareDiscreteState(BasicVector(x0))
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)
        deps = {self.xd_ticket(), self._image.ticket()}
        for name, sl in [("features", slice(0, 8)), ("valid", slice(8, 9)), ("marker_valid", slice(9, 13)),
                         ("marker_pixel_counts", slice(13, 17)), ("frame_time", slice(17, 18))]:
            self.DeclareVectorOutputPort(name, sl.stop - sl.start, self._make_output(sl), prerequisites_of_calc=deps)

    def _make_output(self, sl):
        def calc(context, output):
            x = context.get_discrete_state(self._state).value()
            if x[18] == 0:  # no frame processed yet: detect in the current image
                x = self._detect(context, x, context.get_time(), record=False)
            output.SetFromVector(x[sl])
        return calc

    def _detect(self, context, x, t, record=True):
        t0 = time.perf_counter()
        rgb = self._image.Eval(context).data  # renders the frame
        t1 = time.perf_counter()
        det = self.detector.detect(rgb)
        self.timing["render_s"] += t1 - t0
        self.timing["detect_s"] += time.perf_counter() - t1
        self.timing["frames"] += 1
        x = x.copy()
        if det.valid:
            x[:8] = det.features
        x[8] = 1.0 if det.valid else 0.0
        x[9:13] = det.marker_valid
        x[13:17] = det.pixel_counts
        x[17] = t
        x[18] = x[18] + 1
        if not det.valid and (not self.events or self.events[-1]["time_s"] != t):
            self.events.append({"time_s": t, "missing_markers": np.flatnonzero(~det.marker_valid).tolist(),
                                "reasons": [r for r in det.reasons]})
        if record:
            if self.record_every > 0 and (int(x[18]) - 1) % self.record_every == 0:
                self.recorded_frames.append((t, np.array(rgb[:, :, :3], copy=True), det.features.copy(), det.valid))
        return x

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._state).value()
        discrete_state.get_mutable_vector(self._state).SetFromVector(self._detect(context, x, context.get_time()))


class FrameSampleHold(LeafSystem):
    """Samples a vector signal at the camera's frame times and holds it (zero-order hold
    synchronised with :class:`MarkerFeatureDetector`; same period, offset 0).

    Used for the planner's Υ_d: the controller then compares the features of frame k with
    the desired pose at the same instant t_k, instead of with Υ_d(t), which is up to one
    frame ahead — a spurious error of Υ̇_d (t − t_k) that the ideal camera does not have.
    Before the first sample the output passes the input through (initialisation events).

    Ports: input ``u`` (n); output ``y`` (n). State: discrete [u(t_k) (n), samples (1)].
    """

    def __init__(self, size: int, frame_rate_hz: float):
        super().__init__()
        self.n = int(size)
        self._u = self.DeclareVectorInputPort("u", self.n)
        self._state = self.DeclareDiscreteState(BasicVector(np.zeros(self.n + 1)))
        self.DeclarePeriodicDiscreteUpdateEvent(1.0 / float(frame_rate_hz), 0.0, self._update)
        self.DeclareVectorOutputPort("y", self.n, self._calc, prerequisites_of_calc={self.xd_ticket(),
                                                                                     self._u.ticket()})

    def _calc(self, context, output):
        x = context.get_discrete_state(self._state).value()
        output.SetFromVector(self._u.Eval(context) if x[-1] == 0 else x[:-1])

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._state).value()
        discrete_state.get_mutable_vector(self._state).SetFromVector(np.r_[self._u.Eval(context), x[-1] + 1])


class TwistHold(LeafSystem):
    """Passes the commanded camera twist through while the features are valid and commands
    zero twist (the arm holds its pose) when they are not.

    Ports: inputs ``camera_twist`` (6), ``valid`` (1); output ``camera_twist`` (6).
    """

    def __init__(self):
        super().__init__()
        self._twist = self.DeclareVectorInputPort("camera_twist", 6)
        self._valid = self.DeclareVectorInputPort("valid", 1)
        self.DeclareVectorOutputPort("camera_twist", 6, self._calc)

    def _calc(self, context, output):
        ok = self._valid.Eval(context)[0] > 0.5
        output.SetFromVector(self._twist.Eval(context) if ok else np.zeros(6))


__all__ = ["FrameSampleHold", "MarkerFeatureDetector", "TwistHold"]
