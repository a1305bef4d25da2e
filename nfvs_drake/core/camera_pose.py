"""The camera pose as a 7-vector and the target points seen from a pose — one definition
each, for the camera systems, the scenario, the metrics and the tests.

A pose vector is x = [q_w, q_x, q_y, q_z, p_x, p_y, p_z]: the unit quaternion of R_WC and
the camera position p_WC (m) in the world frame — the free camera's state (eq. 14) and the
logged ``camera_pose``."""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix


def pose_to_vector(X_WC: RigidTransform) -> np.ndarray:
    """x (7) of the pose ``X_WC``: quaternion (w, x, y, z), then position (m)."""
    q = X_WC.rotation().ToQuaternion()
    return np.concatenate([[q.w(), q.x(), q.y(), q.z()], X_WC.translation()])


def vector_to_pose(x) -> RigidTransform:
    """The pose of a 7-vector ``x`` (its quaternion normalised first)."""
    x = np.asarray(x, dtype=float)
    q = x[:4] / np.linalg.norm(x[:4])
    return RigidTransform(RotationMatrix(Quaternion(q)), x[4:7])


def unit_pose(x) -> np.ndarray:
    """A copy of the pose vector ``x`` (7) with its quaternion normalised."""
    x = np.array(x, dtype=float)
    x[:4] /= np.linalg.norm(x[:4])
    return x


def points_in_camera(X_WC: RigidTransform, points_W) -> np.ndarray:
    """m̄_i (N, 3), m: the world points ``points_W`` (N, 3) expressed in the camera frame at
    ``X_WC`` (+z forward), X_CW p_Wi."""
    return X_WC.inverse().multiply(np.asarray(points_W, dtype=float).T).T


__all__ = ["points_in_camera", "pose_to_vector", "unit_pose", "vector_to_pose"]
