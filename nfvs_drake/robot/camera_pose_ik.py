"""Inverse kinematics of a camera pose: the arm's joint angles that put the camera at X_WC.

Uses Drake's ``InverseKinematics`` (SNOPT/IPOPT through ``Solve``) with the camera frame's
position and orientation as constraints, the joint limits shrunk by a margin, and a
quadratic cost towards a seed posture; several seeds (the given one, then random ones)
are tried before the pose is declared unreachable.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from .iiwa_model import JointLimits


class UnreachablePoseError(ValueError):
    """No joint configuration within the limits puts the camera at the requested pose."""


def solve_camera_pose(plant, camera_frame, X_WC: RigidTransform, limits: JointLimits, q_seed, *,
                      margin_rad: float = 0.05, position_tol_m: float = 1e-5, rotation_tol_rad: float = 1e-4,
                      restarts: int = 20, seed: int = 0, label: str = "camera") -> np.ndarray:
    """Joint angles q (7, rad) with the camera frame at ``X_WC`` (within the tolerances),
    every joint at least ``margin_rad`` inside its limits, closest to ``q_seed`` in the
    cost's sense. Raises :class:`UnreachablePoseError` when no restart succeeds."""
    q_seed = np.asarray(q_seed, dtype=float)
    lo, hi = limits.lower_rad + margin_rad, limits.upper_rad - margin_rad
    rng = np.random.default_rng(seed)
    p = X_WC.translation()
    best_err = np.inf
    for attempt in range(restarts + 1):
        ik = InverseKinematics(plant, with_joint_limits=False)
        q = ik.q()
        ik.prog().AddBoundingBoxConstraint(lo, hi, q)
        ik.AddPositionConstraint(camera_frame, np.zeros(3), plant.world_frame(), p - position_tol_m, p + position_tol_m)
        ik.AddOrientationConstraint(plant.world_frame(), X_WC.rotation(), camera_frame, RotationMatrix(),
                                    rotation_tol_rad)
        ik.prog().AddQuadraticErrorCost(np.eye(len(q_seed)), q_seed, q)
        start = q_seed if attempt == 0 else rng.uniform(lo, hi)
        ik.prog().SetInitialGuess(q, start)
        result = Solve(ik.prog())
        if result.is_success():
            return np.clip(result.GetSolution(q), lo, hi)
        best_err = min(best_err, _pose_error(plant, camera_frame, result.GetSolution(q), X_WC))
    raise UnreachablePoseError(
        f"the {label} pose (position {np.round(p, 4).tolist()} m in the robot base frame) is not reachable by the "
        f"arm with every joint {margin_rad:.2f} rad inside its limits ({restarts + 1} IK attempts; closest pose "
        f"error {best_err:.3g}). Move the target or the camera pose closer to the arm's workspace (for the iiwa: "
        "a board on the table about 0.55 m in front of the base, camera 0.3-0.6 m above it).")


def _pose_error(plant, frame, q, X_WC) -> float:
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    X = frame.CalcPoseInWorld(ctx)
    d = X_WC.inverse().multiply(X)
    return float(np.linalg.norm(d.translation()) + d.rotation().ToAngleAxis().angle() * 0.1)


__all__ = ["UnreachablePoseError", "solve_camera_pose"]
