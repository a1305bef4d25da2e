"""One evaluation of the navigation-function planner (section 3): eq. (28) at Υ_d with the
arrival hold, the desired camera twist (B.3), the speed-limiting time scaling, γ_d (eq. 55)
and the stall measure (Remark 2) — the numpy reference.

``core/kernels/planner_kernel.py`` restates it compiled;
:meth:`NavigationFunctionPlanner.evaluate <nfvs_drake.systems.NavigationFunctionPlanner.evaluate>`
chooses between the two.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .navigation_function import NavigationFunction
from .pose_image_map import PoseImageMap
from .time_scaling import SpeedLimits, desired_camera_twist, time_scaling_factor


@dataclasses.dataclass(slots=True)  # not frozen: evaluations are made at every derivative evaluation
class PlannerEvaluation:
    """One evaluation of eq. (28) at Υ_d (read-only by convention: evaluations are memoised)."""

    upsilon_d: np.ndarray  # Υ_d (6: px, px, 1, rad)
    upsilon_d_dot: np.ndarray  # s Υ̇_d (6, per s), eq. (28) time-scaled
    features: np.ndarray  # p̄_d = Π(Υ_d) (8, px), eq. (19)
    phi: float  # φ(p̄_d) = V1, eq. (31)
    scale: float  # the time scaling s ∈ (0, 1]
    v_cd: np.ndarray  # s v_cd (3): m/s with speed limits, else per metre of z1* (B.3)
    omega_cd: np.ndarray  # s ω_cd (3, rad/s), eq. (B.3)
    gamma_d: float  # d_d / d* of the desired camera: det(H_d) = 1 + n*ᵀ R_dᵀ (x_fd/d*) (eq. 55)
    stall: float  # ‖L_Υdᵀ∇φ‖ / (‖L_Υd‖ ‖∇φ‖): 0 when ∇φ lies in the null space of L_Υdᵀ (Remark 2)

    @classmethod
    def of_kernel(cls, k, upsilon_d) -> PlannerEvaluation:
        """The evaluation in the planner kernel's result ``k`` (``planner_kernel.PlanStep`` or its
        plain tuple, status OK) at ``upsilon_d`` (6, copied) — the one place it is built from one."""
        return cls(upsilon_d=upsilon_d.copy(), upsilon_d_dot=k[3], features=k[1], phi=k[2], scale=k[6], v_cd=k[4],
                   omega_cd=k[5], gamma_d=k[7], stall=k[8])


def plan_step(pim: PoseImageMap, nav: NavigationFunction, k1: float, phi_hold: float,
              speed_limits: SpeedLimits | None, upsilon_d) -> PlannerEvaluation:
    """Υ̇_d = −s k1 (L_ΥdᵀL_Υd)⁻¹ L_Υdᵀ ∇φ (eq. 28) at ``upsilon_d`` for the map Π of ``pim``
    (intrinsics, goal image, n*) and the navigation function ``nav`` (C.5–C.9).

    ``phi_hold``: Υ̇_d = 0 once φ < phi_hold (the arrival hold; 0 = never). ``speed_limits``:
    the time scaling s = min(1, v_max/‖v_cd‖, ω_max/‖ω_cd‖) with (v_cd, ω_cd) of eq. (B.3)
    evaluated with the bound z1*_max (s = 1 and v_cd per metre of z1* without limits).
    Raises ``ValueError`` when Π or φ is undefined at Υ_d (a point behind the desired
    camera, a desired feature outside the image).
    """
    img = pim.image(upsilon_d)
    L = pim.jacobian(upsilon_d, img)
    phi, grad = nav.value_and_gradient(img.features)
    y_dot = -k1 * np.linalg.solve(L.T @ L, L.T @ grad)  # (28)
    if phi < phi_hold:  # arrived: hold Υ_d
        y_dot = np.zeros(6)
    v_cd, w_cd = desired_camera_twist(pim, upsilon_d, y_dot, img, speed_limits.z1_star_max_m if speed_limits else None)
    s = time_scaling_factor(v_cd, w_cd, speed_limits)
    reduced = L.T @ grad
    denom = np.linalg.norm(L) * np.linalg.norm(grad)
    return PlannerEvaluation(upsilon_d=np.asarray(upsilon_d, float).copy(), upsilon_d_dot=s * y_dot,
                             features=img.features, phi=phi, scale=s, v_cd=s * v_cd, omega_cd=s * w_cd,
                             gamma_d=float(1.0 + pim.n_star @ (img.R_d.T @ img.t_d)),
                             stall=float(np.linalg.norm(reduced) / denom) if denom > 0 else 0.0)


__all__ = ["PlannerEvaluation", "plan_step"]
