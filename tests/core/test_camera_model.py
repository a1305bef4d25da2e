import numpy as np
import pytest

from nfvs_drake.core.camera_model import (
    a_e,
    feature_rates,
    intrinsic_matrix,
    normalized_coordinates,
    point_rates,
    project_points,
)
from nfvs_drake.core.rotations import skew


def test_paper_intrinsics_eq56():
    A = intrinsic_matrix()
    np.testing.assert_allclose(A, [[1267.5, 0.0, 257.0], [0.0, 1267.5, 253.0], [0.0, 0.0, 1.0]], atol=1e-9)
    skewed = intrinsic_matrix(phi_rad=np.radians(80))
    assert skewed[0, 1] == pytest.approx(-1267.5 / np.tan(np.radians(80)))
    assert skewed[1, 1] == pytest.approx(1267.5 / np.sin(np.radians(80)))


def test_projection_and_back(A):
    P = np.array([[0.01, -0.02, 0.5], [0.1, 0.05, 1.0]])
    p = project_points(A, P)
    np.testing.assert_allclose(p[0], [257 + 1267.5 * 0.02, 253 - 1267.5 * 0.04])
    np.testing.assert_allclose(normalized_coordinates(A, p), P / P[:, 2:3])


def test_projection_rejects_points_behind_camera(A):
    with pytest.raises(ValueError, match="behind"):
        project_points(A, [[0.0, 0.0, -0.1]])
    with pytest.raises(ValueError, match="NaN"):
        project_points(A, [[np.nan, 0.0, 1.0]])


def test_open_loop_dynamics_eq14_by_finite_differences(A):
    """ṗ_e1 = −(1/z1) A_e1 v_c + A_e1 [m1]ₓ ω_c for a point fixed in the world (App. A)."""
    rng = np.random.default_rng(0)
    z_star = 0.45
    for _ in range(20):
        m_bar = np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(0.3, 0.8)])
        v, w = rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.3

        def p_e1(mb):
            u, vv = project_points(A, mb)[0]
            return np.array([u, vv, np.log(mb[2] / z_star)])  # −ln α1 = ln(z1/z1*)

        h = 1e-6
        m_dot = -v + skew(m_bar) @ w
        fd = (p_e1(m_bar + h * m_dot) - p_e1(m_bar - h * m_dot)) / (2 * h)
        u, vv = project_points(A, m_bar)[0]
        Ae = a_e(A, u, vv)
        m1 = m_bar / m_bar[2]
        np.testing.assert_allclose(fd, -Ae @ v / m_bar[2] + Ae @ skew(m1) @ w, rtol=1e-6, atol=1e-6)


def test_closed_form_a_e_inverse_matches_numpy():
    from nfvs_drake.core.camera_model import a_e, a_e_inverse, intrinsic_matrix

    A = intrinsic_matrix(phi_rad=np.radians(80.0))  # skewed camera: a2 != 0
    for u, v in [(0.0, 0.0), (300.5, 120.25), (-40.0, 700.0)]:
        np.testing.assert_allclose(a_e_inverse(A, u, v), np.linalg.inv(a_e(A, u, v)), rtol=1e-12, atol=1e-15)


def test_batched_feature_rates_equal_the_single_sample_ones():
    rng = np.random.default_rng(12)
    A = intrinsic_matrix()
    P = rng.normal(size=(50, 4, 3)) * 0.05 + np.array([0.0, 0.0, 0.5])
    tw = rng.normal(size=(50, 6))
    batch = feature_rates(A, P, tw)
    depth = point_rates(P, tw)
    for k in range(50):
        np.testing.assert_array_equal(batch[k], feature_rates(A, P[k], tw[k]))
        np.testing.assert_array_equal(depth[k], point_rates(P[k], tw[k]))
