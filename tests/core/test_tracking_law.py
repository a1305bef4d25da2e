"""The tracking law (40)–(42) against the true camera kinematics (eq. 14)."""

import numpy as np

from helpers import PlanarTarget, random_rotation
from nfvs_drake.core.camera_model import a_e
from nfvs_drake.core.homography_estimator import HomographyEstimator
from nfvs_drake.core.rotations import axis_angle_from_rotation, rotation_from_axis_angle, skew
from nfvs_drake.core.tracking_law import TrackingGains, lyapunov_v2, measured_pose, tracking_law


def _step(R, x_f, v, w, h):
    """Exact motion of the goal frame seen from a camera with constant twist: Ṙ = −[ω]ₓR,
    ẋ_f = −v − ω × x_f (App. A), integrated with a tiny RK4 step."""
    def f(state):
        Rm = state[:9].reshape(3, 3)
        xf = state[9:]
        return np.concatenate([(-skew(w) @ Rm).ravel(), -v - np.cross(w, xf)])
    s = np.concatenate([R.ravel(), x_f])
    k1 = f(s); k2 = f(s + h / 2 * k1); k3 = f(s + h / 2 * k2); k4 = f(s + h * k3)  # noqa: E702
    s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    U, _, Vt = np.linalg.svd(s[:9].reshape(3, 3))
    return U @ Vt, s[9:]


def test_closed_loop_error_dynamics_and_v2_derivative(A):
    """With the twist of (40)–(41), ė_ω = −K_ω e_ω (43), z1* ė_v = −K_v e_v + Φ z̃ (44) and
    V̇2 = −e_ωᵀK_ωe_ω − e_vᵀK_ve_v (49), checked by finite differences along the true motion."""
    rng = np.random.default_rng(0)
    gains = TrackingGains(K_v=(1.0, 0.8, 1.2), K_omega=(0.3, 0.4, 0.5), k2=0.04)
    for _ in range(20):
        tgt = PlanarTarget(rng, A)
        z1_star = tgt.points_goal[0, 2]
        R = random_rotation(rng, 0.3)
        x_f = rng.normal(size=3) * 0.04
        _, p = tgt.view(R, x_f)
        upsilon, _ = measured_pose(p, HomographyEstimator(tgt.goal_pixels, A, tgt.n_star))
        y_d = upsilon + rng.normal(size=6) * np.array([5, 5, 0.02, 0.02, 0.02, 0.02])
        y_d_dot = rng.normal(size=6) * np.array([20, 20, 0.1, 0.1, 0.1, 0.1])
        z1_hat = z1_star * rng.uniform(0.5, 1.5)
        est = HomographyEstimator(tgt.goal_pixels, A, tgt.n_star)
        out = tracking_law(est, p, y_d, y_d_dot, z1_hat, gains)

        h = 1e-5
        e = {}
        for sgn in (+1, -1):
            Rh, xh = _step(R, x_f, out.v_c, out.omega_c, sgn * h)
            _, ph = tgt.view(Rh, xh)
            res = tracking_law(est, ph, y_d + sgn * h * y_d_dot, y_d_dot, z1_hat + sgn * h * out.z1_hat_dot, gains)
            e[sgn] = res
        ew_dot = (e[1].e_omega - e[-1].e_omega) / (2 * h)
        ev_dot = (e[1].e_v - e[-1].e_v) / (2 * h)
        np.testing.assert_allclose(ew_dot, -np.array(gains.K_omega) * out.e_omega, atol=1e-6)
        m1 = np.linalg.solve(A, [p[0, 0], p[0, 1], 1.0])
        Phi = a_e(A, *p[0]) @ skew(m1) @ out.omega_c - y_d_dot[:3]
        np.testing.assert_allclose(z1_star * ev_dot, -np.array(gains.K_v) * out.e_v + Phi * (z1_star - z1_hat),
                                   rtol=1e-5, atol=1e-5)
        V = [lyapunov_v2(e[s].e_omega, e[s].e_v, z1_star, z1_hat + s * h * out.z1_hat_dot, gains.k2)[0] for s in (1, -1)]
        V_dot = (V[0] - V[1]) / (2 * h)
        expected = -(np.array(gains.K_omega) * out.e_omega) @ out.e_omega - (np.array(gains.K_v) * out.e_v) @ out.e_v
        np.testing.assert_allclose(V_dot, expected, rtol=1e-4, atol=1e-6)


def test_zero_error_and_zero_feedforward_gives_zero_twist(A):
    rng = np.random.default_rng(1)
    tgt = PlanarTarget(rng, A)
    R = rotation_from_axis_angle([0.1, -0.2, 0.05])
    _, p = tgt.view(R, np.array([0.02, 0.01, 0.05]))
    upsilon, _ = measured_pose(p, HomographyEstimator(tgt.goal_pixels, A, tgt.n_star))
    out = tracking_law(HomographyEstimator(tgt.goal_pixels, A, tgt.n_star), p, upsilon, np.zeros(6), 0.3,
                       TrackingGains())
    np.testing.assert_allclose(out.v_c, 0, atol=1e-12)
    np.testing.assert_allclose(out.omega_c, 0, atol=1e-12)
    np.testing.assert_allclose(out.upsilon[3:], axis_angle_from_rotation(R), atol=1e-9)
