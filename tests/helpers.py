"""Shared test helpers (plain functions and constants; the fixtures are in conftest.py).

Test modules import them as ``from helpers import ...`` (``pythonpath = ["tests"]`` in
pyproject.toml); no test module imports another test module or conftest."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from nfvs_drake.core.camera_model import project_points
from nfvs_drake.core.camera_pose import points_in_camera
from nfvs_drake.core.rotations import rotation_from_axis_angle

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"
EXAMPLES = REPO / "examples"
PACKAGE = REPO / "nfvs_drake"

IIWA_TASKS = ["iiwa_task1", "iiwa_task2", "iiwa_task3", "iiwa_task4"]

# Drake's official iiwa model (../shared/drake_models), for the cross-check tests only.
OFFICIAL_URL = "package://drake_models/iiwa_description/sdf/iiwa14_no_collision.sdf"
SHARED_MODELS_HINT = ("Drake's official iiwa14 model folder (with its package.xml) was not found: set "
                      "NFVS_DRAKE_SHARED_MODELS=/path/to/drake_models, or place it at ../shared/drake_models beside "
                      "the repository, to run this cross-check")


def official_models_dir():
    """Drake's official model folder: $NFVS_DRAKE_SHARED_MODELS, else ../shared/drake_models
    relative to the repository; None if neither holds a package.xml."""
    candidates = [os.environ.get("NFVS_DRAKE_SHARED_MODELS", ""), REPO.parent / "shared" / "drake_models"]
    for c in candidates:
        if c and (Path(c) / "package.xml").exists():
            return str(c)
    return None


def random_rotation(rng, scale=1.0):
    return rotation_from_axis_angle(rng.normal(size=3) * scale)


class PlanarTarget:
    """Ground-truth geometry: a 4-point planar target seen from a goal camera."""

    def __init__(self, rng, A, tilt=0.3):
        self.A = A
        pts = np.array([[-0.05, -0.045, 0], [0.055, -0.04, 0], [0.05, 0.05, 0], [-0.04, 0.055, 0]])
        pts[:, :2] += rng.normal(size=(4, 2)) * 0.005
        self.R_goal = rotation_from_axis_angle(rng.normal(size=3) * tilt)
        self.points_goal = pts @ self.R_goal.T + np.array([0.0, 0.0, 0.5])  # m̄_i* (goal frame)
        n = self.R_goal @ np.array([0.0, 0.0, 1.0])
        if n @ self.points_goal[0] < 0:
            n = -n
        self.n_star = n
        self.d_star = float(n @ self.points_goal[0])
        self.goal_pixels = project_points(A, self.points_goal)

    def view(self, R, x_f):
        """Current-frame points m̄_i = x_f + R m̄_i* (eq. 1) and their pixels."""
        P = self.points_goal @ R.T + x_f
        return P, (project_points(self.A, P) if np.all(P[:, 2] > 0) else None)


def random_views(A, n, seed, rotation_scale=0.25):
    """n random (target, R, x_f, m̄_i, pixels) with every point at least 0.1 m in front."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        tgt = PlanarTarget(rng, A)
        R = random_rotation(rng, rotation_scale)
        x_f = rng.normal(size=3) * np.array([0.05, 0.05, 0.15])
        P, p = tgt.view(R, x_f)
        if p is None or np.any(P[:, 2] < 0.1):
            continue
        out.append((tgt, R, x_f, P, p))
    return out


def random_board_view(rng, s, corners_W):
    """A random view of the whole board: from 0.3–0.6 m, up to 45° off its normal, any roll."""
    centre = corners_W.mean(axis=0)
    while True:
        tilt, azimuth, roll = np.radians(rng.uniform(0, 45)), rng.uniform(0, 2 * np.pi), rng.uniform(-np.pi, np.pi)
        d = rng.uniform(0.3, 0.6)
        offset = d * np.array([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), np.cos(tilt)])
        z = -offset / d
        x = np.cross([0.0, 1.0, 0.0] if abs(z[1]) < 0.9 else [1.0, 0.0, 0.0], z)
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z]) @ RotationMatrix.MakeZRotation(roll).matrix()
        X = RigidTransform(RotationMatrix(R), centre + offset + rng.uniform(-0.02, 0.02, 3))
        p = project_points(s.A(), points_in_camera(X, corners_W))
        if np.all((p > 12) & (p < np.array([s.camera.width, s.camera.height]) - 12)):
            return X, p
