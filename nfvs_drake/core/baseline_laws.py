"""Classical visual-servo regulation laws used as baselines (pure numpy).

Twists are in the paper's order and frame: (v_c m/s, ω_c rad/s) of the camera in its own
frame. A target point fixed in the world then moves in the camera frame as
ṁ̄ = −v_c − ω_c × m̄ (Appendix A), and its normalised image point x = X/Z, y = Y/Z moves with
the classical interaction matrix (Chaumette & Hutchinson, IEEE RAM 2006, eq. 11)

    [ẋ; ẏ] = L(x, y, Z) [v; ω],
    L = [[−1/Z, 0, x/Z, x y, −(1 + x²), y],
         [0, −1/Z, y/Z, 1 + y², −x y, −x]].

* IBVS (Chaumette & Hutchinson 2006, eqs. 3–5): e = s − s* on the 4 normalised points,
  v_c = −λ L̂⁺ e, with L̂ at the current features (``current``), the desired ones
  (``desired``) or their mean (``mean``: ½(L(s, Z) + L(s*, Z*)), Malis 2004).
* PBVS (ibid., section IV, the "c*t_c" variant): from the homography, R_GC = Rᵀ (R of eq. 1
  maps goal to current coordinates) and p_GC = −Rᵀ x_f with x_f = (x_f/d*) d̂*; with θu the
  axis-angle of R_GC: v_c = −λ R_GCᵀ p_GC, ω_c = −λ θu. The camera centre then moves on a
  straight line to the goal (ṗ_GC = −λ p_GC) and rotates about a fixed axis.
* 2.5D / HBVS (Malis, Chaumette & Boudet, IEEE T-RA 1999): e_v = (x₁ − x₁*, y₁ − y₁*,
  log(Z₁/Z₁*)) with Z₁/Z₁* = 1/α₁ from the homography, e_ω = θu; ω_c = −λ θu and
  v_c = −L_v⁻¹(λ e_v + L_vω ω_c), where ė_v = L_v v + L_vω ω,
  L_v = (1/Z₁)[[−1, 0, x₁], [0, −1, y₁], [0, 0, −1]],
  L_vω = [[x₁y₁, −(1 + x₁²), y₁], [1 + y₁², −x₁y₁, −x₁], [−y₁, x₁, 0]].
"""

from __future__ import annotations

import numpy as np

from .rotations import axis_angle_from_rotation


def interaction_matrix(xy: np.ndarray, Z: np.ndarray) -> np.ndarray:
    """Stacked 2N×6 interaction matrix of N normalised points ``xy`` (N, 2) at depths ``Z`` (m)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    Z = np.broadcast_to(np.asarray(Z, dtype=float), (len(xy),))
    if np.any(Z <= 0) or not np.all(np.isfinite(Z)):
        raise ValueError("interaction matrix: depths must be positive and finite")
    L = np.zeros((2 * len(xy), 6))
    for i, ((x, y), z) in enumerate(zip(xy, Z)):
        L[2 * i] = [-1 / z, 0, x / z, x * y, -(1 + x * x), y]
        L[2 * i + 1] = [0, -1 / z, y / z, 1 + y * y, -x * y, -x]
    return L


def ibvs_twist(xy, xy_star, Z, Z_star, gain: float, interaction: str = "current") -> np.ndarray:
    """v_c = −λ L̂⁺ (s − s*) (6: v then ω)."""
    e = (np.asarray(xy, float) - np.asarray(xy_star, float)).reshape(-1)
    if interaction == "current":
        L = interaction_matrix(xy, Z)
    elif interaction == "desired":
        L = interaction_matrix(xy_star, Z_star)
    elif interaction == "mean":
        L = 0.5 * (interaction_matrix(xy, Z) + interaction_matrix(xy_star, Z_star))
    else:
        raise ValueError(f"IBVS interaction matrix must be 'current', 'desired' or 'mean', got '{interaction}'")
    return -gain * np.linalg.pinv(L) @ e


def pbvs_twist(R, x_f_over_d, d_star_m: float, gain: float) -> np.ndarray:
    """PBVS twist from the homography's R (goal → current) and x_f/d* (see module doc)."""
    R = np.asarray(R, dtype=float)
    R_GC = R.T
    p_GC = -R.T @ (np.asarray(x_f_over_d, float) * d_star_m)
    theta_u = axis_angle_from_rotation(R_GC)
    return np.concatenate([-gain * R_GC.T @ p_GC, -gain * theta_u])


def hybrid_twist(m1, m1_star, alpha1: float, R, Z1_star_m: float, gain: float) -> np.ndarray:
    """2.5D visual servoing twist (Malis et al. 1999) for point 1 (normalised m1 = [x, y, 1])."""
    x, y = float(m1[0]), float(m1[1])
    xs, ys = float(m1_star[0]), float(m1_star[1])
    if not alpha1 > 0:
        raise ValueError("2.5D servoing: the depth ratio alpha1 must be positive")
    rho = 1.0 / alpha1  # Z1 / Z1*
    Z1 = rho * Z1_star_m
    e_v = np.array([x - xs, y - ys, np.log(rho)])
    theta_u = axis_angle_from_rotation(np.asarray(R, float).T)
    w = -gain * theta_u
    L_v = np.array([[-1.0, 0.0, x], [0.0, -1.0, y], [0.0, 0.0, -1.0]]) / Z1
    L_vw = np.array([[x * y, -(1 + x * x), y], [1 + y * y, -x * y, -x], [-y, x, 0.0]])
    v = -np.linalg.solve(L_v, gain * e_v + L_vw @ w)
    return np.concatenate([v, w])


__all__ = ["hybrid_twist", "ibvs_twist", "interaction_matrix", "pbvs_twist"]
