"""Rendering the target with Drake's RgbdSensor and RenderEngineVtk (headless).

The sensor's intrinsics are the scenario's A (eq. 9): ``CameraInfo(width, height, f·k_u,
f·k_v, u0, v0)``. Pixel convention (measured, see tests/test_rendering.py): RenderEngineVtk
in drake 1.51 renders OpenGL-style — pixel column i covers u ∈ [i, i + 1) — so a point
whose pinhole projection is u lands on the pixel whose centre is at index u − 0.5. Drake's
``CameraInfo`` documentation places pixel centres at integers (drake PR #10190 discusses
the half-pixel difference). :data:`PIXEL_CENTER_OFFSET_PX` converts pixel indices to the
paper's continuous coordinates: u = column + 0.5, v = row + 0.5.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo, RgbdSensor

RENDERER_NAME = "nfvs_vtk"
PIXEL_CENTER_OFFSET_PX = 0.5


def camera_info(A, width: int, height: int) -> CameraInfo:
    """Drake CameraInfo with the paper's intrinsics A (px)."""
    A = np.asarray(A, dtype=float)
    if abs(A[0, 1]) > 1e-9:
        raise ValueError("RgbdSensor cannot render a skewed camera (A[0, 1] != 0, i.e. φ != 90°); use phi_deg: 90")
    return CameraInfo(int(width), int(height), A[0, 0], A[1, 1], A[0, 2], A[1, 2])


def ensure_renderer(scene_graph: SceneGraph, name: str = RENDERER_NAME) -> str:
    """Add a headless RenderEngineVtk named ``name`` unless the scene graph has it."""
    if not scene_graph.HasRenderer(name):
        scene_graph.AddRenderer(name, MakeRenderEngineVtk(RenderEngineVtkParams()))
    return name


def add_rgbd_sensor(builder: DiagramBuilder, scene_graph: SceneGraph, parent_frame_id, X_PC: RigidTransform, A,
                    width: int, height: int, name: str = "rgbd_sensor") -> RgbdSensor:
    """An RgbdSensor at X_PC on the geometry frame ``parent_frame_id`` (camera axes +z
    forward, +x right, +y down — the paper's), wired to the scene graph's query port."""
    core = RenderCameraCore(ensure_renderer(scene_graph), camera_info(A, width, height), ClippingRange(0.01, 10.0),
                            RigidTransform())
    sensor = builder.AddSystem(RgbdSensor(parent_frame_id, X_PC, ColorRenderCamera(core, False),
                                          DepthRenderCamera(core, DepthRange(0.02, 9.0))))
    sensor.set_name(name)
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    return sensor


__all__ = ["PIXEL_CENTER_OFFSET_PX", "RENDERER_NAME", "add_rgbd_sensor", "camera_info",
           "ensure_renderer"]
