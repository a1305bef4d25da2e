"""The frame-rate bound: what keeps the adaptive loop (eqs. 40–42) stable when the camera
delivers frames every T seconds and each frame is held until the next (a sampled camera).

**Derivation.** With p_e1, α_1 and ẑ1* as in section 4, eq. (41) gives the closed loop
z1* ė_v = −K_v e_v + z̃ W and, by eq. (42), d z̃/dt = −k2 e_vᵀ W, where z̃ = z1* − ẑ1* and
W = A_e1 [m_1]ₓ ω_c − ṗ_ed1 (the image motion of point 1 that the camera's translation
causes, A_e1 v_c / z_1). Held frames make the controller see e_v(t_k) over [t_k, t_k + T):
one frame period is a forward-Euler step of this pair. Along W (‖W‖ = w, a scalar K_v) the
step matrix is I + T M with M = [[−a, w/z1*], [−k2 w, 0]], a = K_v/z1*; its characteristic
polynomial μ² − (2 − aT) μ + (1 − aT + k2 w² T²/z1*) has both roots inside the unit circle
(Jury) iff

    k2 w² T < K_v   and   aT < 2.

The first condition does not involve the unknown z1*. The paper's gains break it on any
camera: task 4 (K_v = 1, k2 = 4e-3) at 30 Hz allows w ≤ 61 px/s where the plan's last phase
moves point 1 at thousands of px/s. Slowing the plan to 61 px/s would take minutes, so the
bound is applied to the adaptation instead: the **normalised adaptive law**

    ż1* = k2 e_vᵀ W / (1 + k2 c ‖W‖²),   c = T / (β K_v,min),

whose effective gain k2/(1 + k2 c w²) satisfies (k2_eff) w² T < β K_v,min for every w —
the Jury condition with margin β (β = 0.5: the step's determinant is then at most
1 − aT/2, a contraction). Where k2 c w² ≪ 1 it is the paper's law; as T → 0 it is exactly
eq. (42) (a continuous camera uses c = 0). The price: along a fast plan ẑ1* adapts more
slowly, and Theorem 2's V̇2 ≤ 0 holds only up to the term
(1 − ρ) z̃ e_vᵀW, ρ = 1/(1 + k2 c w²) — a sampled loop has no continuous-time V̇2 anyway.
The rotational loop ė_ω = −K_ω e_ω needs K_ω T < 2; the scenario is refused (one line naming
``gains.K_omega``) beyond K_ω T ≤ 1, as is K_v T / ẑ1*(0) > 1 (``gains.K_v``).
"""

from __future__ import annotations

import math

FRAME_RATE_MARGIN = 0.5  # β


def adaptation_normaliser(K_v, period_s: float, margin: float = FRAME_RATE_MARGIN) -> float:
    """c = T / (β K_v,min) (s) of the normalised adaptive law for the diagonal K_v (eq. 41) and
    the frame period T (s); the image rate the paper's k2 would allow is W_max = 1/√(k2 c)."""
    if not (period_s > 0 and min(K_v) > 0):
        raise ValueError("adaptation_normaliser: the frame period and K_v must be positive")
    return period_s / (margin * min(K_v))


def frame_rate_bound_report(K_v, k2: float, period_s: float) -> dict:
    """What metrics.json reports as ``frame_rate_bound`` for the NF controller on a camera
    that delivers a frame every ``period_s`` (a continuous camera reports none: eq. 42 as the
    paper has it): the frame period T (s), the normaliser c (s) and W_max = 1/√(k2 c) =
    √(β K_v,min/(k2 T)) (px/s): the paper's k2 meets the Jury condition with margin β up to that
    image rate of point 1, and the normalised law halves the adaptation gain there
    (1/(1 + k2 c‖W‖²); ≈ eq. 42 well below it)."""
    c = adaptation_normaliser(K_v, period_s)
    return {"active": True, "period_s": float(period_s), "adaptation_normaliser_s": c,
            "max_image_rate_px_per_s": 1.0 / math.sqrt(k2 * c) if k2 > 0 else math.inf}


# The desired image may move at most this far between two frames (px): what the held-frame
# loop follows open-loop until the next frame arrives.
FRAME_IMAGE_STEP_PX = 20.0


def frame_speed_limits(focal_px: float, period_s: float, z1_star_max_m: float,
                       step_px: float = FRAME_IMAGE_STEP_PX) -> tuple[float, float]:
    """(v_max m/s, ω_max rad/s) of the planner's time scaling on a camera that delivers a
    frame every ``period_s``: between two frames the controller acts on a held image, so the
    desired camera must not move the image by more than ``step_px`` per frame. A rotation ω
    moves points near the optical axis by about f ω T px, a translation v at depth z by
    f v T / z px (eq. 8); with the depth bound z1*_max: ω_max = Δ/(f T), v_max = Δ z1*_max/(f T)."""
    if not (focal_px > 0 and period_s > 0 and z1_star_max_m > 0):
        raise ValueError("frame_speed_limits: the focal length, frame period and depth bound must be positive")
    omega = step_px / (focal_px * period_s)
    return omega * z1_star_max_m, omega


def gains_refused(K_v, K_omega, z1_hat_initial_m: float, period_s: float) -> str | None:
    """The one-line refusal for gains whose own loops are too fast for the frame period, or None."""
    if max(K_omega) * period_s > 1.0:
        return (f"gains.K_omega up to {max(K_omega):g} 1/s is too fast for a camera at {1 / period_s:g} Hz: the "
                f"sampled rotation loop needs K_omega * T <= 1 (K_omega <= {1 / period_s:g}); lower gains.K_omega "
                "or raise camera.frame_rate_hz")
    if max(K_v) * period_s / z1_hat_initial_m > 1.0:
        return (f"gains.K_v up to {max(K_v):g} is too fast for a camera at {1 / period_s:g} Hz: the sampled "
                f"translation loop needs K_v * T / z1* <= 1 (K_v <= {z1_hat_initial_m / period_s:g} with "
                "z1_hat_initial_m); lower gains.K_v or raise camera.frame_rate_hz")
    return None


__all__ = ["FRAME_IMAGE_STEP_PX", "FRAME_RATE_MARGIN", "adaptation_normaliser", "frame_rate_bound_report", "frame_speed_limits",
           "gains_refused"]
