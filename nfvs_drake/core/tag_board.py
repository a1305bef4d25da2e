"""The geometry of an AprilTag board: a rows × cols grid of square tags on the target plane.

Frames and units: the board lies on the z = 0 plane of the target frame T (m), centred on
its origin; +x_T is the board's "right" and +y_T its "up" as printed (a camera at the goal,
x_C = x_T, looking along −z_T, sees the print upright: image down = −y_T). Row 0 is the top
row, column 0 the left column; tag ids run row-major from ``first_id``.

A tag's size is the edge of its black square (the AprilTag convention: the corners a
detector reports); ``gap`` is the white space between the black squares of neighbours.
Each tag has 4 corners numbered like the paper's points O_1..O_4:
(−x, −y), (+x, −y), (+x, +y), (−x, +y). The board's **outer corners** (the 4 features the
planner and controller use, eq. 8) are corner 1 of the bottom-left tag, 2 of the
bottom-right, 3 of the top-right and 4 of the top-left: again (−x, −y), (+x, −y), (+x, +y),
(−x, +y) of the whole board.

Convexity (why the planner needs only the outer corners): a homography maps segments
between points in front of the camera to segments, so the image of the board is the convex
quadrilateral of its outer corners' images whenever the 4 outer corners are in front of the
camera (then every board point is: z_C is affine on the board plane). The visibility set D
(App. C) is a rectangle, hence convex: outer corners in D ⇒ every corner in D.
"""

from __future__ import annotations

import dataclasses

import numpy as np

# The corner signs of one tag (and of the board), in the order of the paper's O_1..O_4.
CORNER_SIGNS = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
# Cells across a tag36h11 tag's black square (6 data + 1 black border each side) and the
# white border it needs around it, in cells.
TAG36H11_CELLS = 8
TAG_WHITE_BORDER_CELLS = 1


@dataclasses.dataclass(frozen=True)
class TagBoardLayout:
    """A board of ``rows`` × ``cols`` tags of black-square edge ``tag_size_m`` (m), ``gap_m``
    (m) apart, ids row-major from ``first_id`` (or the explicit ``ids``)."""

    rows: int
    cols: int
    tag_size_m: float
    gap_m: float
    ids: tuple[int, ...]

    @staticmethod
    def make(rows: int, cols: int, tag_size_m: float, gap_m: float, first_id: int = 0, ids=()) -> TagBoardLayout:
        ids = tuple(int(i) for i in ids) if len(ids) else tuple(range(int(first_id), int(first_id) + rows * cols))
        return TagBoardLayout(int(rows), int(cols), float(tag_size_m), float(gap_m), ids)

    @property
    def count(self) -> int:
        return self.rows * self.cols

    @property
    def width_m(self) -> float:
        """Extent of the black squares along x_T, m (outer corner to outer corner)."""
        return self.cols * self.tag_size_m + (self.cols - 1) * self.gap_m

    @property
    def height_m(self) -> float:
        return self.rows * self.tag_size_m + (self.rows - 1) * self.gap_m

    def tag_center(self, k: int) -> np.ndarray:
        """Centre (x, y) of tag k (row-major index), m."""
        r, c = divmod(k, self.cols)
        pitch = self.tag_size_m + self.gap_m
        return np.array([-self.width_m / 2 + self.tag_size_m / 2 + c * pitch,
                         self.height_m / 2 - self.tag_size_m / 2 - r * pitch])

    def corners_xy(self) -> np.ndarray:
        """(4·count, 2) corner coordinates in T, m: tag k's 4 corners at rows 4k..4k+3."""
        h = self.tag_size_m / 2
        return np.vstack([self.tag_center(k) + h * CORNER_SIGNS for k in range(self.count)])

    def outer_corner_rows(self) -> np.ndarray:
        """Rows of :meth:`corners_xy` holding the board's outer corners O_1..O_4."""
        bottom = (self.rows - 1) * self.cols
        return np.array([4 * bottom + 0, 4 * (bottom + self.cols - 1) + 1, 4 * (self.cols - 1) + 2, 4 * 0 + 3])

    def outer_corners(self) -> np.ndarray:
        """(4, 3) outer corners in T (z = 0), m: the target points of eq. (8)."""
        xy = self.corners_xy()[self.outer_corner_rows()]
        return np.column_stack([xy, np.zeros(4)])

    def print_extent_m(self) -> tuple[float, float]:
        """Width and height of the printed board including its white border, m."""
        border = 2 * TAG_WHITE_BORDER_CELLS * self.tag_size_m / TAG36H11_CELLS
        return self.width_m + border, self.height_m + border


__all__ = ["CORNER_SIGNS", "TAG36H11_CELLS", "TAG_WHITE_BORDER_CELLS", "TagBoardLayout"]
