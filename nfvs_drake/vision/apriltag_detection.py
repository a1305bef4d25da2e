"""Detection of an AprilTag board in a camera frame: every tag's corners (AprilRobotics'
detector through pupil-apriltags), undistorted, then the N-point homography fit of
:mod:`nfvs_drake.core.corner_homography` giving the 4 outer-corner features of eq. (8).

Pipeline for one 8-bit RGB(A) frame:
1. grey (OpenCV), C-contiguous (the detector's requirement), tag36h11 detection;
2. a detection counts when its id is one of the board's, it was decoded with at most
   ``max_hamming`` bit errors and no corner lies within ``border_px`` of the image edge (a
   tag cut by the border gets a corner on the edge, several px off);
3. corner order: pupil-apriltags reports a tag's corners as (top-right, top-left,
   bottom-left, bottom-right) of the printed tag; they are reordered to the board's O_1..O_4
   order, (−x, −y), (+x, −y), (+x, +y), (−x, +y) (:mod:`nfvs_drake.core.tag_board`);
4. pixel convention: the AprilTag library puts pixel edges at integers, i.e. its corner at
   u is the paper's u (column + 0.5 at a pixel centre): no offset (measured, see
   tests/vision/test_apriltag_rendering.py);
5. undistortion (OpenCV ``undistortPoints``) with the calibration's A and distortion, when given;
6. the fit: features, validity, inliers and residual.
"""

from __future__ import annotations

import ctypes
import dataclasses

import cv2
import numpy as np
import pupil_apriltags
from pupil_apriltags.bindings import _ApriltagDetection, _ImageU8, _ZArray

from ..core.corner_homography import CornerFit, CornerFitSettings, fit_board_homography
from ..core.kernels import board_fit_kernel, kernels_enabled
from ..core.lens_distortion import is_identity
from ..core.tag_board import TagBoardLayout
from .undistortion import undistort_pixels

# pupil-apriltags' corner k → the board's corner order
PUPIL_TO_BOARD_CORNERS = np.array([2, 3, 0, 1])


@dataclasses.dataclass(frozen=True)
class TagBoardDetection:
    """One frame: ``features`` (8, px; NaN when the fit is not valid), ``valid``,
    ``marker_valid`` (4: the tag of outer corner i was seen), ``pixel_counts`` (4: that tag's
    area, px²), ``reasons`` (4 str, '' where seen; the fit's reason when not valid), and
    ``extra``: ``corners`` (2N, px, undistorted, NaN where not detected), ``corner_valid``
    (N: detected and an inlier), ``residual_px`` (1) and ``tags_seen`` (1)."""

    features: np.ndarray
    valid: bool
    marker_valid: np.ndarray
    pixel_counts: np.ndarray
    reasons: tuple[str, ...]
    extra: dict
    fit: CornerFit


_CORNERS_OFFSET = _ApriltagDetection.p.offset  # bytes from a detection's start to its corners p[4][2]
_DETECTION_ARRAY = ctypes.POINTER(ctypes.POINTER(_ApriltagDetection))


class _Detector(pupil_apriltags.Detector):
    """pupil_apriltags' Detector, freed in the order the C library needs, and called directly.

    Teardown: the detector (whose destroy walks its tag families) before the families. The
    library's own ``__del__`` frees the families first, a use-after-free that segfaults within
    a few dozen dropped detectors (upstream pupil-labs/apriltags#46) — wherever the garbage
    collector happens to run it.

    Detection (:meth:`detect_tags`): the same C call as the library's ``detect``, on an
    ``image_u8`` that points at the caller's grey buffer (row stride = width; the library
    reads rows through the stride) instead of a copy, and only the fields the board needs
    (id, Hamming distance, the 4 corners) read back — not each tag's homography and centre."""

    def __init__(self, **settings):
        super().__init__(**settings)
        self.libc.apriltag_detector_detect.restype = ctypes.POINTER(_ZArray)
        self.libc.apriltag_detections_destroy.restype = None

    def detect_tags(self, gray: np.ndarray) -> tuple[list[int], list[int], np.ndarray]:
        """Tag ids, Hamming distances and corners ((n, 4, 2) px, the library's corner order)
        of the C-contiguous uint8 H×W image ``gray``."""
        H, W = gray.shape
        image = _ImageU8(W, H, W, gray.ctypes.data_as(ctypes.POINTER(ctypes.c_uint8)))
        found = self.libc.apriltag_detector_detect(self.tag_detector_ptr, ctypes.byref(image))
        try:
            n = found.contents.size
            ids, hamming, corners = [], [], np.empty((n, 4, 2))
            if n:
                tags = ctypes.cast(found.contents.data, _DETECTION_ARRAY)
                for i in range(n):
                    tag = tags[i].contents
                    ids.append(tag.id)
                    hamming.append(tag.hamming)
                    ctypes.memmove(corners[i].ctypes.data, ctypes.addressof(tag) + _CORNERS_OFFSET, 64)
            return ids, hamming, corners
        finally:
            self.libc.apriltag_detections_destroy(found)

    def __del__(self):
        ptr = getattr(self, "tag_detector_ptr", None)
        if ptr is None:
            return
        self.tag_detector_ptr = None  # the library's __del__ (if it ever runs) then does nothing
        self.libc.apriltag_detector_destroy.restype = None
        self.libc.apriltag_detector_destroy(ptr)
        for family, tf in self.tag_families.items():
            destroy = getattr(self.libc, f"{family}_destroy")
            destroy.restype = None
            destroy(tf)


class TagBoardDetector:
    """Detects the board ``layout`` (tag36h11) in frames. ``A`` and ``distortion`` (8
    coefficients): the calibration used to undistort corners (None: no undistortion);
    ``quad_decimate``: the library's (see ``AprilTagBoardConfig.quad_decimate``)."""

    def __init__(self, layout: TagBoardLayout, A=None, distortion=None, *, quad_decimate: float = 3.0,
                 max_hamming: int = 0, border_px: float = 2.0, fit: CornerFitSettings = CornerFitSettings(),
                 threads: int = 1):
        self.layout = layout
        self.index = {tag_id: k for k, tag_id in enumerate(layout.ids)}
        self.A = None if A is None else np.asarray(A, dtype=float)
        self.d = None if distortion is None or is_identity(distortion) else np.asarray(distortion, dtype=float)
        self.max_hamming, self.border_px, self.fit = int(max_hamming), float(border_px), fit
        self.corners_xy = layout.corners_xy()
        self.outer_rows = layout.outer_corner_rows()
        self.outer_xy = self.corners_xy[self.outer_rows]
        self._detector = _Detector(families="tag36h11", nthreads=int(threads), quad_decimate=float(quad_decimate),
                                   refine_edges=1)
        n = 4 * layout.count
        self.extra_outputs = {"corners": 2 * n, "corner_valid": n, "residual_px": 1, "tags_seen": 1}
        self._slot_of_id = np.full(max(layout.ids) + 1, -1, dtype=np.int64)  # the kernel's id → tag index
        self._slot_of_id[list(layout.ids)] = np.arange(layout.count)
        self._gray = None  # the grey frame's buffer, reused frame after frame (no allocation per frame)

    def _grey(self, rgb: np.ndarray) -> np.ndarray:
        """The C-contiguous uint8 grey image of an H×W×3 (or ×4) frame, in this detector's buffer."""
        if self._gray is None or self._gray.shape != rgb.shape[:2]:
            self._gray = np.empty(rgb.shape[:2], dtype=np.uint8)
        code = cv2.COLOR_RGBA2GRAY if rgb.shape[2] == 4 else cv2.COLOR_RGB2GRAY
        cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8), code, dst=self._gray)
        return self._gray

    def _select(self, ids, hamming, tag_corners, W: int, H: int):
        """The board's tags among the library's detections (module docstring, steps 2–3):
        corner pixels (4·count, 2; NaN where not seen), seen (count) and areas (count, px²)."""
        if kernels_enabled():
            return board_fit_kernel.board_pixels(np.asarray(ids, dtype=np.int64), np.asarray(hamming, dtype=np.int64),
                                                 tag_corners, self._slot_of_id, PUPIL_TO_BOARD_CORNERS,
                                                 self.max_hamming, self.border_px, float(W), float(H))
        n = 4 * self.layout.count  # the reference
        pixels = np.full((n, 2), np.nan)
        seen = np.zeros(self.layout.count, dtype=bool)
        areas = np.zeros(self.layout.count)
        b = self.border_px
        for tag_id, errors, corners in zip(ids, hamming, tag_corners):
            k = self.index.get(tag_id)
            if k is None or errors > self.max_hamming:
                continue
            c = corners[PUPIL_TO_BOARD_CORNERS]
            if c.min() < b or c[:, 0].max() > W - b or c[:, 1].max() > H - b:
                continue
            pixels[4 * k:4 * k + 4] = c
            seen[k] = True
            x, y = c[:, 0], c[:, 1]  # the tag's area (its 4 corners in order): shoelace
            areas[k] = 0.5 * abs(float(x @ y[[1, 2, 3, 0]] - y @ x[[1, 2, 3, 0]]))
        return pixels, seen, areas

    def detect(self, rgb: np.ndarray) -> TagBoardDetection:
        rgb = np.asarray(rgb)
        if rgb.ndim == 3 and rgb.shape[2] in (3, 4):  # RgbdSensor's RGBA converts in place of a copy
            gray = self._grey(rgb)
        elif rgb.ndim == 2:
            gray = np.ascontiguousarray(rgb, dtype=np.uint8)
        else:
            raise ValueError(f"AprilTag detection needs an H×W grey or H×W×3 (or ×4) image, got shape {rgb.shape}")
        H, W = gray.shape
        pixels, seen, areas = self._select(*self._detector.detect_tags(gray), W, H)
        if self.d is not None and seen.any():
            pixels = undistort_pixels(self.A, self.d, pixels)
        detected = np.repeat(seen, 4)
        fit = fit_board_homography(self.corners_xy, pixels, detected, self.outer_xy, self.fit)
        outer_tags = self.outer_rows // 4
        marker_valid = seen[outer_tags]
        reasons = tuple("" if ok else "tag not detected" for ok in marker_valid)
        if not fit.valid:
            reasons = tuple(fit.reason for _ in range(4))
        extra = {"corners": pixels.reshape(-1), "corner_valid": (fit.inliers & detected).astype(float),
                 "residual_px": [fit.residual_px if np.isfinite(fit.residual_px) else -1.0],
                 "tags_seen": [float(seen.sum())]}
        return TagBoardDetection(features=fit.features, valid=fit.valid, marker_valid=marker_valid,
                                 pixel_counts=areas[outer_tags], reasons=reasons, extra=extra, fit=fit)


__all__ = ["PUPIL_TO_BOARD_CORNERS", "TagBoardDetection", "TagBoardDetector"]
