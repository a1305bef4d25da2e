"""Images of tag36h11 tags: the textures the renderer maps onto the board and the printable board.

A tag's bit pattern comes from OpenCV's copy of the AprilTag family (``cv2.aruco``
``DICT_APRILTAG_36h11``: the same 587 codes as the AprilRobotics library that detects them).
A tag image is its 8 × 8 cells (6 × 6 data inside a black border) with one white cell around,
10 × 10 cells, each ``texels_per_cell`` texels wide, as printed: row 0 at the top.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import cv2
import numpy as np

from ..core.tag_board import TAG36H11_CELLS, TagBoardLayout

TAG_FAMILY_SIZE = 587  # codes in tag36h11
TEXTURE_DIR_ENV = "NFVS_DRAKE_TEXTURE_DIR"  # where textures are cached (default: the temp dir)


def tag_cells(tag_id: int) -> np.ndarray:
    """The 8 × 8 cells of tag ``tag_id`` (uint8, 0 black / 255 white), row 0 at the top."""
    if not 0 <= int(tag_id) < TAG_FAMILY_SIZE:
        raise ValueError(f"tag36h11 has ids 0..{TAG_FAMILY_SIZE - 1}, got {tag_id}")
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    return cv2.aruco.generateImageMarker(dictionary, int(tag_id), TAG36H11_CELLS)


def tag_image(tag_id: int, texels_per_cell: int) -> np.ndarray:
    """Tag ``tag_id`` with its one-cell white border: (10 k) × (10 k) uint8 grey, k texels per cell."""
    cells = np.pad(tag_cells(tag_id), 1, constant_values=255)
    return np.kron(cells, np.ones((texels_per_cell, texels_per_cell), dtype=np.uint8))


def tag_texture(tag_id: int, texels_per_cell: int = 4) -> Path:
    """A PNG of :func:`tag_image` (RGB), cached in ``$NFVS_DRAKE_TEXTURE_DIR`` or the temp dir."""
    folder = Path(os.environ.get(TEXTURE_DIR_ENV) or Path(tempfile.gettempdir()) / "nfvs_drake_textures")
    folder.mkdir(parents=True, exist_ok=True)
    rgb = cv2.cvtColor(tag_image(tag_id, texels_per_cell), cv2.COLOR_GRAY2BGR)
    digest = hashlib.sha1(rgb.tobytes()).hexdigest()[:10]
    path = folder / f"tag36h11_{int(tag_id):03d}_{texels_per_cell}_{digest}.png"
    if not path.exists():  # written under a temporary name, then renamed: parallel workers never read half a file
        tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.png")
        if not cv2.imwrite(str(tmp), rgb):
            raise OSError(f"cannot write the tag texture {tmp}")
        tmp.replace(path)
    return path


def board_image(layout: TagBoardLayout, margin_m: float, px_per_m: float) -> np.ndarray:
    """The printed board (uint8 grey, row 0 at the top = +y_T) at ``px_per_m`` pixels per metre:
    white, with each tag's 8 × 8 cells drawn at its place (nearest pixel edges)."""
    width = layout.width_m + 2 * margin_m
    height = layout.height_m + 2 * margin_m
    W, H = int(round(width * px_per_m)), int(round(height * px_per_m))
    img = np.full((H, W), 255, dtype=np.uint8)
    cell = layout.tag_size_m / TAG36H11_CELLS
    for k, tag_id in enumerate(layout.ids):
        c = layout.tag_center(k)
        x0 = c[0] - layout.tag_size_m / 2 + width / 2  # from the board's left edge, m
        y0 = height / 2 - (c[1] + layout.tag_size_m / 2)  # from the top edge, m
        cells = tag_cells(tag_id)
        for r in range(TAG36H11_CELLS):
            for q in range(TAG36H11_CELLS):
                if cells[r, q] == 0:
                    img[int(round((y0 + r * cell) * px_per_m)):int(round((y0 + (r + 1) * cell) * px_per_m)),
                        int(round((x0 + q * cell) * px_per_m)):int(round((x0 + (q + 1) * cell) * px_per_m))] = 0
    return img


__all__ = ["TAG_FAMILY_SIZE", "TEXTURE_DIR_ENV", "board_image", "tag_cells", "tag_image", "tag_texture"]
