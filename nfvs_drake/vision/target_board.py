"""The planar target as visual geometry, for rendering (RgbdSensor) and for Meshcat: a white
board with one coloured disc centred on each target point, or an AprilTag board."""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box, Cylinder, GeometryInstance, IllustrationProperties, PerceptionProperties, Rgba
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant

from ..core.tag_board import TAG36H11_CELLS, TagBoardLayout
from .tag_images import tag_texture

# Colour of the disc on point i (RGB in 0..1); MarkerDetector classifies pixels by these.
MARKER_COLORS = [(0.9, 0.1, 0.1), (0.1, 0.75, 0.1), (0.1, 0.2, 0.95), (0.95, 0.85, 0.1)]
# The board extends this far beyond the points' bounding box, m.
BOARD_MARGIN_M = 0.03
# Board thickness and disc height, m. The discs sit 0.1 mm above the printed face (z = 0).
BOARD_THICKNESS_M = 0.005
MARKER_HEIGHT_M = 0.0002
# A tag's textured box: this thin, its printed face exactly on the board plane z = 0 (the
# white board below it then sits this far under the plane); thin enough that the depth
# buffer (24 bit, near 0.01 m) still orders them at several metres.
TAG_THICKNESS_M = 2e-5


def add_target_board(plant: MultibodyPlant, X_WT: RigidTransform, points_T, marker_radius_m: float) -> None:
    """Register the board and the 4 discs on the world body of ``plant`` (before Finalize).

    ``X_WT``: pose of the target frame T in the world; ``points_T``: the 4 target points
    in T (m, on the plane z = 0, which is the board's printed face; its normal +z_T points
    towards the cameras); ``marker_radius_m``: disc radius, m.
    """
    pts = np.asarray(points_T, dtype=float)
    lo, hi = pts[:, :2].min(axis=0) - BOARD_MARGIN_M, pts[:, :2].max(axis=0) + BOARD_MARGIN_M
    centre = np.r_[(lo + hi) / 2, -BOARD_THICKNESS_M / 2]
    world = plant.world_body()
    plant.RegisterVisualGeometry(world, X_WT.multiply(RigidTransform(centre)), Box(*(hi - lo), BOARD_THICKNESS_M),
                                 "target_board", np.array([0.95, 0.95, 0.95, 1.0]))
    for i, (p, rgb) in enumerate(zip(pts, MARKER_COLORS)):
        plant.RegisterVisualGeometry(world, X_WT.multiply(RigidTransform(p + [0, 0, 0.0001])),
                                     Cylinder(marker_radius_m, MARKER_HEIGHT_M), f"target_marker_{i + 1}",
                                     np.array([*rgb, 1.0]))


def add_tag_board(plant: MultibodyPlant, X_WT: RigidTransform, layout: TagBoardLayout, margin_m: float,
                  texels_per_cell: int = 8) -> None:
    """Register an AprilTag board on the world body of ``plant`` (before Finalize): a white
    board of the tags' extent plus ``margin_m`` and, per tag, a thin box whose +z face carries
    the tag's texture (RenderEngineVtk's ``("phong", "diffuse_map")``, which maps the whole PNG
    onto the face, row 0 at +y) — its printed face on z_T = 0, its black square exactly at the
    layout's corners. ``texels_per_cell``: texture resolution; 8 puts 1.2–2.3 screen px on a
    texel for the paper camera's 35 mm tags at 0.3–0.6 m (corners within 0.08 px RMS, tests)."""
    world = plant.world_body()
    width, height = layout.width_m + 2 * margin_m, layout.height_m + 2 * margin_m
    plant.RegisterVisualGeometry(world, X_WT.multiply(RigidTransform([0, 0, -TAG_THICKNESS_M - BOARD_THICKNESS_M / 2])),
                                 Box(width, height, BOARD_THICKNESS_M), "target_board", np.array([1.0, 1.0, 1.0, 1.0]))
    side = layout.tag_size_m * (TAG36H11_CELLS + 2) / TAG36H11_CELLS  # the black square and its white cell
    for k, tag_id in enumerate(layout.ids):
        texture = str(tag_texture(tag_id, texels_per_cell))
        centre = np.r_[layout.tag_center(k), -TAG_THICKNESS_M / 2]
        instance = GeometryInstance(X_WT.multiply(RigidTransform(centre)), Box(side, side, TAG_THICKNESS_M),
                                    f"target_tag_{tag_id}")
        perception = PerceptionProperties()
        perception.AddProperty("phong", "diffuse", Rgba(1.0, 1.0, 1.0, 1.0))  # multiplies the texture
        perception.AddProperty("phong", "diffuse_map", texture)
        instance.set_perception_properties(perception)
        illustration = IllustrationProperties()  # Meshcat: a grey square (textures are for rendering only)
        illustration.AddProperty("phong", "diffuse", Rgba(0.25, 0.25, 0.25, 1.0))
        instance.set_illustration_properties(illustration)
        plant.RegisterVisualGeometry(world, instance)


__all__ = ["BOARD_MARGIN_M", "MARKER_COLORS", "TAG_THICKNESS_M", "add_tag_board", "add_target_board"]
