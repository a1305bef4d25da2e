"""Camera twist → joint velocities for a redundant arm, within joint position and velocity limits.

Given the camera Jacobian J (6×n, rows [v; ω] in the camera frame — the paper's twist
order; Drake's ``CalcJacobianSpatialVelocity`` gives [ω; v] and is reordered by the caller)
and a desired camera twist V (m/s, rad/s), find q̇ (rad/s) with

    J q̇ = s V,   lo ≤ q̇ ≤ hi,   s ∈ [0, 1] as large as possible,

where the box [lo, hi] holds the velocity limits and a position-limit term that slows each
joint down as it approaches its (margin-shrunk) limit (:func:`joint_velocity_bounds`).

Method:
1. Damped least squares (Nakamura & Hanafusa 1986; Chiaverini 1997): q̇ = Jᵀ(JJᵀ + λ²I)⁻¹V
   with λ² = λ_max² (1 − (σ_min/ε)²) when the smallest singular value σ_min < ε, else 0.
   Far from singularities this is the minimum-norm exact solution; near one the speed stays
   bounded (damped behaviour) at the price of a small task error.
2. If a joint leaves its box, the redundancy is used first (Saturation in the Null Space,
   Flacco, De Luca & Khatib 2012): the most violating joint is fixed at its bound and the
   task is re-solved with the others, until feasible or fewer than 6 joints are free.
3. If the task is still infeasible, the damped solution is scaled uniformly by the largest
   s ≤ 1 that fits the box: the camera moves in the commanded direction, slower.
Because 0 is always inside the box, step 3 always succeeds, and a final clip guarantees that
no command ever exceeds a bound.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable


@dataclasses.dataclass(frozen=True)
class JointVelocitySolution:
    """q̇ (rad/s); ``task_scale`` s (1 = twist fully realised); ``requested`` q̇ before any
    limit was applied (damped least squares); ``method`` ``dls`` | ``sns`` | ``scaled``."""

    qdot: np.ndarray
    task_scale: float
    requested: np.ndarray
    method: str


def camera_jacobian(plant, plant_context, camera_frame, q) -> np.ndarray:
    """J (6×n) of ``camera_frame`` at the posture ``q`` (rad), rows [v; ω] in the camera frame
    (the paper's order; Drake's ``CalcJacobianSpatialVelocity`` w.r.t. v gives [ω; v])."""
    plant.SetPositions(plant_context, q)
    J = plant.CalcJacobianSpatialVelocity(plant_context, JacobianWrtVariable.kV, camera_frame, np.zeros(3),
                                          plant.world_frame(), camera_frame)
    return np.vstack([J[3:], J[:3]])


def damped_pseudoinverse_solve(J: np.ndarray, V: np.ndarray, epsilon: float = 0.02, lambda_max: float = 0.05):
    """q̇ = Jᵀ(JJᵀ + λ²I)⁻¹V with the singular-value-dependent damping λ described above."""
    return _damped_solve(*np.linalg.svd(J, full_matrices=False), V, epsilon, lambda_max)


def _damped_solve(U, sig, Wt, V, epsilon: float, lambda_max: float):
    """:func:`damped_pseudoinverse_solve` from the SVD U, σ, Wᵀ of J (``full_matrices=False``)."""
    smin = sig[-1] if len(sig) else 0.0
    lam2 = lambda_max ** 2 * (1.0 - (smin / epsilon) ** 2) if smin < epsilon else 0.0
    return Wt.T @ ((sig / (sig ** 2 + lam2)) * (U.T @ V))


def _pinv(U, sig, Wt, rcond: float):
    """``np.linalg.pinv(J, rcond)`` from the SVD of J that it would compute (numpy's own steps
    on the same singular values, so the same matrix), without a second SVD."""
    large = sig > rcond * np.amax(sig, axis=-1, keepdims=True)
    s = np.divide(1, sig, where=large, out=sig.copy())
    s[~large] = 0
    return np.matmul(np.transpose(Wt), np.multiply(s[..., np.newaxis], np.transpose(U)))


def joint_velocity_bounds(q, lower, upper, v_max, margin: float, time_constant: float):
    """Box [lo, hi] (rad/s) for q̇ at q: |q̇_i| ≤ v_max_i, and towards a limit at most
    (distance to the limit shrunk by ``margin``)/``time_constant``, so a joint decelerates
    exponentially and never crosses limit − margin. Always lo ≤ 0 ≤ hi."""
    q = np.asarray(q, dtype=float)
    hi = np.minimum(v_max, np.maximum(0.0, (upper - margin - q) / time_constant))
    lo = np.maximum(-np.asarray(v_max), np.minimum(0.0, (lower + margin - q) / time_constant))
    return lo, hi


def _fits(qd, lo, hi, tol=1e-12):
    return bool((qd >= lo - tol).all() and (qd <= hi + tol).all())  # the methods: np.all's wrapper costs µs


def _max_uniform_scale(qd, lo, hi) -> float:
    s = 1.0
    for x, a, b in zip(qd, lo, hi):
        if x > b:
            s = min(s, b / x)
        elif x < a:
            s = min(s, a / x)
    return max(0.0, s)


def _task_and_null(J, V, qdot_null, epsilon, lambda_max):
    svd = np.linalg.svd(J, full_matrices=False)  # one SVD for the task and the null-space projection
    qd = _damped_solve(*svd, V, epsilon, lambda_max)
    if qdot_null is not None:
        qd = qd + qdot_null - _pinv(*svd, 1e-6) @ (J @ qdot_null)
    return qd


def solve_joint_velocity(J, V, lo, hi, epsilon: float = 0.02, lambda_max: float = 0.05,
                         qdot_null=None) -> JointVelocitySolution:
    """q̇ realising the twist ``V`` (6) with Jacobian ``J`` (6×n) inside [lo, hi] (see module doc).

    ``qdot_null`` (n, optional): a secondary joint velocity (e.g. a pull towards a nominal
    posture) projected onto the null space of J, so it never disturbs the camera twist; it
    keeps the redundant arm's self-motion from drifting into a joint limit."""
    J = np.asarray(J, dtype=float)
    V = np.asarray(V, dtype=float)
    if not (np.isfinite(J).all() and np.isfinite(V).all()):
        raise ValueError("joint velocity solver: the Jacobian or the commanded twist contains NaN/inf")
    n = J.shape[1]
    qd0 = _task_and_null(J, V, qdot_null, epsilon, lambda_max)
    if _fits(qd0, lo, hi):
        return JointVelocitySolution(qd0, 1.0, qd0, "dls")
    saturated = np.zeros(n, dtype=bool)
    fixed = np.zeros(n)
    cand = qd0
    while n - int(saturated.sum()) > 6:
        violation = np.maximum(cand - hi, lo - cand)
        violation[saturated] = 0.0
        i = int(np.argmax(violation))
        saturated[i] = True
        fixed[i] = np.clip(cand[i], lo[i], hi[i])
        free = ~saturated
        cand = fixed.copy()
        cand[free] = damped_pseudoinverse_solve(J[:, free], V - J[:, saturated] @ fixed[saturated], epsilon, lambda_max)
        # Accept only an exact task solution (a reduced Jacobian may be near-singular).
        if _fits(cand, lo, hi) and np.allclose(J @ cand, V, atol=1e-9 * (1.0 + np.linalg.norm(V))):
            return JointVelocitySolution(np.clip(cand, lo, hi), 1.0, qd0, "sns")
    qd0 = damped_pseudoinverse_solve(J, V, epsilon, lambda_max)  # scaling keeps the task direction
    s = _max_uniform_scale(qd0, lo, hi)
    return JointVelocitySolution(np.clip(s * qd0, lo, hi), s, qd0, "scaled")


__all__ = ["JointVelocitySolution", "camera_jacobian", "damped_pseudoinverse_solve", "joint_velocity_bounds",
           "solve_joint_velocity"]
