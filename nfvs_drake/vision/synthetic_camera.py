"""A synthetic camera: the scenario's target drawn with OpenCV from the true pose, no renderer.

What :class:`~nfvs_drake.builders.free_camera_scene.FreeCameraScene` and the hardware
simulator's RgbdSensor render, drawn in about a millisecond per 512 × 512 frame (a render
costs 20–30 ms of a core with Mesa's llvmpipe), so a laptop can run the robot, its camera
and the controller at full rate:

- the background is RenderEngineVtk's clear colour (204, 229, 255), the board a flat
  white of its render colour (the renderer's default light leaves both flat);
- **discs** (``target.kind: points``): each disc's top face (``MARKER_HEIGHT_M`` above the
  board's printed face) is projected through the pinhole model, eq. (7)–(9) — its outline
  sampled at ``DISC_OUTLINE_POINTS`` points is the projected ellipse — and filled with
  sub-pixel vertices in the disc's colour;
- **AprilTag boards**: each tag's image (its 8 × 8 cells and the white cell around,
  ``texels_per_cell`` texels a cell, as the renderer's texture) is warped onto the image by
  the exact homography G = A [r1 r2 t] of the board plane (eq. 10), bilinearly;
- a lens with distortion warps the pinhole image as the rendered chain does
  (:class:`~nfvs_drake.vision.undistortion.DistortionWarp`).

Pixel convention: as RenderEngineVtk (see :mod:`nfvs_drake.vision.rendering`), pixel
column i covers u ∈ [i, i + 1), so a point whose projection is u is drawn at OpenCV index
u − 0.5. Not drawn: the arm or anything else that could occlude the target, and the
renderer's texture filtering (this draws bilinear samples of the texels). Tests check its
detected corners and centroids against the rendered camera's.
"""

from __future__ import annotations

import cv2
import numpy as np
from pydrake.math import RigidTransform

from ..core.lens_distortion import is_identity
from ..core.tag_board import TAG36H11_CELLS, TagBoardLayout
from ..kinds import TargetKind
from .rendering import PIXEL_CENTER_OFFSET_PX
from .tag_images import tag_image
from .target_board import BOARD_MARGIN_M, MARKER_COLORS, MARKER_HEIGHT_M
from .undistortion import DistortionWarp

BACKGROUND_RGB = (204, 229, 255)  # RenderEngineVtk's default clear colour
DISC_BOARD_RGB = (242, 242, 242)  # the disc target's board (render colour 0.95)
TAG_BOARD_RGB = (255, 255, 255)  # the AprilTag board (render colour 1.0)
DISC_OUTLINE_POINTS = 96  # vertices of a projected disc's outline
SUBPIXEL_BITS = 8  # fillPoly's fractional bits: vertices at 1/256 px
TEXELS_PER_CELL = 8  # as the rendered board's textures (vision/target_board.add_tag_board)
MIN_DEPTH_M = 0.01  # the renderer's near clipping plane: nothing nearer is drawn


class SyntheticCamera:
    """``image(X_WC)`` → H×W×3 uint8 RGB of the scenario's target seen from the camera pose
    X_WC (m; camera axes +z forward, +x right, +y down), as the rendered camera would show it
    (module docstring). ``distort``: apply the scenario's lens (as the hardware simulator's
    camera does); False gives the pinhole image (as FreeCameraScene renders)."""

    def __init__(self, scenario, *, distort: bool = True, texels_per_cell: int = TEXELS_PER_CELL):
        s = scenario  # a validated Scenario (nfvs_drake.scenarios.validate)
        self.A = s.A()
        if abs(self.A[0, 1]) > 1e-9:
            raise ValueError("the synthetic camera, like RgbdSensor, draws an unskewed camera (phi_deg: 90)")
        self.width, self.height = int(s.camera.width), int(s.camera.height)
        self.X_WT = s.target.pose.GetDeterministicValue()
        # OpenCV index coordinates from the paper's continuous pixel coordinates: u − 0.5.
        self._S = np.array([[1.0, 0.0, -PIXEL_CENTER_OFFSET_PX], [0.0, 1.0, -PIXEL_CENTER_OFFSET_PX], [0.0, 0.0, 1.0]])
        self.kind = s.target.kind
        if self.kind == TargetKind.APRILTAG_BOARD:
            layout = s.target.board.layout()
            self._board_outline = _rectangle(np.zeros(2), layout.width_m + 2 * s.target.board.margin_m,
                                             layout.height_m + 2 * s.target.board.margin_m)
            self._board_rgb = TAG_BOARD_RGB
            self._tags = _tag_sheets(layout, texels_per_cell)
            self._discs = []
        else:
            pts = np.asarray(s.target.points, dtype=float)
            lo, hi = pts[:, :2].min(axis=0) - BOARD_MARGIN_M, pts[:, :2].max(axis=0) + BOARD_MARGIN_M
            self._board_outline = _rectangle((lo + hi) / 2, *(hi - lo))
            self._board_rgb = DISC_BOARD_RGB
            self._tags = []
            a = np.linspace(0.0, 2 * np.pi, DISC_OUTLINE_POINTS, endpoint=False)
            self._radius = float(s.target.marker_radius_m)
            circle = self._radius * np.column_stack([np.cos(a), np.sin(a)])
            self._discs = [(p[:2].copy(), np.column_stack([p[:2] + circle, np.full(len(a), p[2] + MARKER_HEIGHT_M)]),
                            p[2] + MARKER_HEIGHT_M, tuple(int(round(255 * c)) for c in rgb))
                           for p, rgb in zip(pts, MARKER_COLORS)]
        self._background = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self._background[:] = BACKGROUND_RGB
        d = s.camera.distortion()
        self._warp = DistortionWarp(self.A, d, self.width, self.height) if distort and not is_identity(d) else None

    def image(self, X_WC: RigidTransform) -> np.ndarray:
        """The view from X_WC (module docstring): H×W×3 uint8 RGB."""
        X_CT = X_WC.inverse().multiply(self.X_WT)
        R, t = X_CT.rotation().matrix(), X_CT.translation()
        img = self._background.copy()
        if t @ R[:, 2] >= 0.0:  # the camera is behind the board's printed face (z_T < 0): it sees its back
            return self._lens(img)
        self._fill(img, R, t, np.column_stack([self._board_outline, np.zeros(4)]), self._board_rgb)
        G = self._S @ self.A @ np.column_stack([R[:, 0], R[:, 1], t])  # board plane (x, y, 1) -> image index
        for M, sheet in self._tags:
            self._warp_sheet(img, G @ M, sheet)
        for centre, outline, height, rgb in self._discs:
            self._disc(img, R, t, centre, outline, height, rgb)
        return self._lens(img)

    def _lens(self, img: np.ndarray) -> np.ndarray:
        return img if self._warp is None else self._warp(img)

    def _fill(self, img, R, t, points_T, rgb) -> None:
        """Fill the polygon of target points ``points_T`` (N × 3, m in T), projected (eq. 7–9)."""
        m = points_T @ R.T + t
        if np.any(m[:, 2] < MIN_DEPTH_M):
            return  # behind or at the near plane: the renderer clips it
        p = (m @ self.A.T)[:, :2] / m[:, 2:3] - PIXEL_CENTER_OFFSET_PX
        cv2.fillPoly(img, [np.round(p * (1 << SUBPIXEL_BITS)).astype(np.int32)], rgb, lineType=cv2.LINE_8,
                     shift=SUBPIXEL_BITS)

    def _disc(self, img, R, t, centre, outline, height, rgb) -> None:
        """Colour the pixels whose centre sees the disc: the pixel centre's ray meets the
        disc's plane (z_T = ``height``) within the radius of ``centre`` — the point sampling of
        a renderer without multisampling, exact for the projected ellipse."""
        m = outline @ R.T + t
        if np.any(m[:, 2] < MIN_DEPTH_M):
            return
        p = (m @ self.A.T)[:, :2] / m[:, 2:3]
        x0, y0 = np.maximum(np.floor(p.min(axis=0)).astype(int) - 1, 0)
        x1, y1 = np.minimum(np.ceil(p.max(axis=0)).astype(int) + 1, [self.width, self.height])
        if x1 <= x0 or y1 <= y0:
            return
        u = np.arange(x0, x1) + PIXEL_CENTER_OFFSET_PX
        v = (np.arange(y0, y1) + PIXEL_CENTER_OFFSET_PX)[:, None]
        inside = np.zeros((y1 - y0, x1 - x0), dtype=bool)
        for z in (height - MARKER_HEIGHT_M, height):  # the cylinder's two faces: their union is its silhouette
            Gi = np.linalg.inv(self.A @ np.column_stack([R[:, 0], R[:, 1], t + z * R[:, 2]]))  # pixel -> plane z
            w = Gi[2, 0] * u + Gi[2, 1] * v + Gi[2, 2]
            x = (Gi[0, 0] * u + Gi[0, 1] * v + Gi[0, 2]) / w - centre[0]
            y = (Gi[1, 0] * u + Gi[1, 1] * v + Gi[1, 2]) / w - centre[1]
            inside |= x * x + y * y <= self._radius ** 2
        img[y0:y1, x0:x1][inside] = rgb

    def _warp_sheet(self, img, H, sheet) -> None:
        """Warp ``sheet`` (a tag image, RGB) by the homography H (sheet index → image index)
        into its bounding box in ``img`` only."""
        h, w = sheet.shape[:2]
        corners = np.array([[-0.5, -0.5, 1.0], [w - 0.5, -0.5, 1.0], [w - 0.5, h - 0.5, 1.0], [-0.5, h - 0.5, 1.0]])
        q = corners @ H.T
        if np.any(q[:, 2] <= 0):
            return
        q = q[:, :2] / q[:, 2:3]
        x0, y0 = np.maximum(np.floor(q.min(axis=0)).astype(int) - 1, 0)
        x1, y1 = np.minimum(np.ceil(q.max(axis=0)).astype(int) + 2, [self.width, self.height])
        if x1 <= x0 or y1 <= y0:
            return
        shift = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]])
        roi = img[y0:y1, x0:x1]
        cv2.warpPerspective(sheet, shift @ H, (x1 - x0, y1 - y0), dst=roi, flags=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_TRANSPARENT)


def _rectangle(centre, width: float, height: float) -> np.ndarray:
    c = np.asarray(centre, dtype=float)
    return c + 0.5 * np.array([[-width, -height], [width, -height], [width, height], [-width, height]])


def _tag_sheets(layout: TagBoardLayout, texels_per_cell: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per tag: (M, image) — M maps the tag image's pixel index (col, row, 1) to the board
    plane (x, y, 1), m: the image spans the tag and its white cell, row 0 at +y."""
    side = layout.tag_size_m * (TAG36H11_CELLS + 2) / TAG36H11_CELLS
    sheets = []
    for k, tag_id in enumerate(layout.ids):
        image = cv2.cvtColor(tag_image(tag_id, texels_per_cell), cv2.COLOR_GRAY2RGB)
        n = image.shape[0]
        step = side / n
        cx, cy = layout.tag_center(k)
        M = np.array([[step, 0.0, cx - side / 2 + 0.5 * step], [0.0, -step, cy + side / 2 - 0.5 * step],
                      [0.0, 0.0, 1.0]])
        sheets.append((M, image))
    return sheets


__all__ = ["BACKGROUND_RGB", "SyntheticCamera"]
