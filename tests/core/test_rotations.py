import numpy as np
import pytest

from nfvs_drake.core.rotations import axis_angle_from_rotation, l_omega, l_omega_inverse, rotation_from_axis_angle, skew


def _expm_so3(W):
    """Independent exponential: truncated power series of a skew matrix."""
    out, term = np.eye(3), np.eye(3)
    for k in range(1, 40):
        term = term @ W / k
        out = out + term
    return out


@pytest.mark.parametrize("theta", [0.0, 1e-9, 1e-5, 0.3, 1.5, 3.0, np.pi - 1e-4, np.pi - 1e-9, np.pi])
def test_axis_angle_round_trip_including_0_and_pi(theta):
    rng = np.random.default_rng(1)
    for _ in range(20):
        mu = rng.normal(size=3)
        mu /= np.linalg.norm(mu)
        R = _expm_so3(skew(mu * theta))
        Th = axis_angle_from_rotation(R)
        assert 0.0 <= np.linalg.norm(Th) <= np.pi + 1e-12
        np.testing.assert_allclose(rotation_from_axis_angle(Th), R, atol=1e-9)
        if 1e-6 < theta < np.pi - 1e-6:
            np.testing.assert_allclose(Th, mu * theta, atol=1e-8)


def test_axis_angle_matches_eq17_in_the_regular_range():
    rng = np.random.default_rng(2)
    for _ in range(50):
        R = rotation_from_axis_angle(rng.normal(size=3))
        th = np.arccos(0.5 * (np.trace(R) - 1.0))
        mu_x = (R - R.T) / (2 * np.sin(th))
        np.testing.assert_allclose(axis_angle_from_rotation(R), th * np.array([mu_x[2, 1], mu_x[0, 2], mu_x[1, 0]]),
                                   atol=1e-9)


def test_axis_angle_rejects_non_rotations():
    with pytest.raises(ValueError, match="not a rotation"):
        axis_angle_from_rotation(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError):
        axis_angle_from_rotation(np.full((3, 3), np.nan))


def _l_omega_paper(Th):
    th = np.linalg.norm(Th)
    mu = Th / th
    sinc = lambda x: np.sin(x) / x  # noqa: E731
    M = skew(mu)
    return np.eye(3) - th / 2 * M + (1 - sinc(th) / sinc(th / 2) ** 2) * M @ M


def test_l_omega_matches_eq16_and_its_inverse():
    rng = np.random.default_rng(3)
    for _ in range(50):
        Th = rng.normal(size=3)
        Th *= rng.uniform(0.05, 3.0) / np.linalg.norm(Th)
        np.testing.assert_allclose(l_omega(Th), _l_omega_paper(Th), atol=1e-12)
        np.testing.assert_allclose(l_omega(Th) @ l_omega_inverse(Th), np.eye(3), atol=1e-12)
    np.testing.assert_allclose(l_omega(np.zeros(3)), np.eye(3))
    for small in (1e-3, 5e-3, 9e-3):  # the Taylor-series branch agrees with eq. (16)
        Th = np.array([0.6, -0.8, 0.0]) * small
        np.testing.assert_allclose(l_omega(Th), _l_omega_paper(Th), atol=1e-12)
        np.testing.assert_allclose(l_omega_inverse(Th) @ _l_omega_paper(Th), np.eye(3), atol=1e-12)


@pytest.mark.parametrize("angle", [1e-6, 0.2, 1.0, 2.5, 3.0])
def test_theta_dot_equals_minus_l_omega_omega_by_finite_differences(angle):
    """Θ̇ = −L_ω ω_c when Ṙ = −[ω_c]ₓ R (eqs. 14, 16)."""
    rng = np.random.default_rng(4)
    for _ in range(10):
        Th = rng.normal(size=3)
        Th *= angle / np.linalg.norm(Th)
        R = rotation_from_axis_angle(Th)
        w = rng.normal(size=3)
        h = 1e-6
        Rp = _expm_so3(-skew(w) * h) @ R
        Rm = _expm_so3(skew(w) * h) @ R
        Th_dot = (axis_angle_from_rotation(Rp) - axis_angle_from_rotation(Rm)) / (2 * h)
        np.testing.assert_allclose(Th_dot, -l_omega(Th) @ w, atol=1e-6)
