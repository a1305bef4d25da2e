"""MarkerFeatureDetector: camera frames → pixel features, sampled at the camera's frame rate."""

from __future__ import annotations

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
        rgb = self._image.Eval(context).data
        det = self.detector.detect(rgb)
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


__all__ = ["MarkerFeatureDetector", "TwistHold"]
