"""numpy's LAPACK and BLAS called from compiled code (core/kernels/lapack_calls.py) and the
compiled IBVS twist on them (core/kernels/baseline_kernel.py): numpy's results bit for bit."""

import numpy as np
import pytest

from nfvs_drake.core.baseline_laws import ibvs_twist
from nfvs_drake.core.camera_model import normalized_coordinates
from nfvs_drake.core.kernels import baseline_kernel, lapack_calls, lapack_routines
from nfvs_drake.core.kernels.status_codes import OK
from nfvs_drake.core.rotations import axis_angle_from_rotation, rotation_from_axis_angle
from nfvs_drake.systems.baseline_controller import BaselineController

ADDRESSES = lapack_calls.addresses()
pytestmark = pytest.mark.skipif(ADDRESSES is None, reason="numpy's OpenBLAS (scipy-openblas64) not found in this "
                                                          "process: the compiled IBVS twist is not used here")


def _matrices(rng, count):
    for t in range(count):
        m = 2 * int(rng.integers(4, 9))
        a = rng.standard_normal((m, 6)) * 10.0 ** rng.uniform(-3, 3, size=(1, 6))
        if t % 4 == 0:
            a[:, 5] = -3.0 * a[:, 1]  # rank 5
        if t % 9 == 0:
            a[:, 4] = 0.0
        yield a


def test_the_thin_svd_is_numpys_bit_for_bit():
    rng = np.random.default_rng(7)
    for a in _matrices(rng, 300):
        info, u, s, vt = lapack_routines.svd_thin(ADDRESSES["dgesdd"], a)
        U, S, Vt = np.linalg.svd(a, full_matrices=False)
        assert info == 0 and np.array_equal(u, U) and np.array_equal(s, S) and np.array_equal(vt, Vt)


def test_the_scaled_pseudo_inverse_times_a_vector_is_numpys_bit_for_bit():
    rng = np.random.default_rng(8)
    args = ADDRESSES["dgesdd"], ADDRESSES["cblas_dgemm"], ADDRESSES["cblas_dgemv"]
    for a in _matrices(rng, 600):
        e, scale = rng.standard_normal(len(a)), -float(rng.uniform(0.05, 3.0))
        info, out = lapack_routines.pinv_times(*args, a, scale, e)
        assert info == 0 and np.array_equal(out, scale * np.linalg.pinv(a) @ e)
        # and it is a least-squares solution of a x = scale e (the normal equations), minimum norm
        np.testing.assert_allclose(a.T @ (a @ out - scale * e), 0.0, atol=1e-8 * np.abs(a).max() ** 2 * np.abs(e).max()
                                   * (1 + np.abs(out).max()))
    assert lapack_routines.routines_match_numpy()


def test_solve_and_the_normalised_coordinates_are_numpys_bit_for_bit():
    rng = np.random.default_rng(10)
    for t in range(400):
        f = 10.0 ** rng.uniform(1, 3.5)
        A = np.array([[f, rng.uniform(-2, 2), rng.uniform(100, 600)], [0.0, f * rng.uniform(0.9, 1.1),
                      rng.uniform(100, 600)], [0.0, 0.0, 1.0]])
        p = rng.uniform(-50, 700, size=(4 + 12 * (t % 2), 2))
        status, m = baseline_kernel.normalized_coordinates(ADDRESSES["dgesv"], A, p)
        assert status == OK and np.array_equal(m, normalized_coordinates(A, p))
        np.testing.assert_allclose(m @ A.T, np.column_stack([p, np.ones(len(p))]), rtol=1e-12, atol=1e-9)  # A m = p̄
        M, B = rng.standard_normal((3, 3)), rng.standard_normal((3, 5)) * 1e3
        info, x = lapack_routines.solve(ADDRESSES["dgesv"], M, B)
        assert info == 0 and np.array_equal(x, np.linalg.solve(M, B))


@pytest.mark.parametrize("interaction", baseline_kernel.INTERACTIONS)
def test_the_compiled_ibvs_twist_is_the_references_bit_for_bit(interaction):
    rng = np.random.default_rng(9)
    xy_star = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])
    Z_star = np.full(4, 0.4)
    args = ADDRESSES["dgesdd"], ADDRESSES["cblas_dgemm"], ADDRESSES["cblas_dgemv"]
    for _ in range(300):
        xy = xy_star + rng.normal(scale=0.05, size=(4, 2))
        Z = rng.uniform(0.2, 1.5, size=4)
        gain = float(rng.uniform(0.1, 2.0))
        status, twist = baseline_kernel.ibvs_twist(*args, xy, xy_star, Z, Z_star, gain,
                                                   baseline_kernel.INTERACTIONS.index(interaction))
        assert status == OK and np.array_equal(twist, ibvs_twist(xy, xy_star, Z, Z_star, gain, interaction))


def test_a_bad_depth_goes_to_the_reference_which_says_what_is_wrong():
    A = np.array([[1267.5, 0.0, 257.0], [0.0, 1267.5, 253.0], [0.0, 0.0, 1.0]])
    goal = np.array([130.0, 380.0, 390.0, 367.0, 400.0, 127.0, 143.0, 114.0])
    c = BaselineController("ibvs", A, goal, [0.0, 0.0, 1.0], depth="goal")
    assert c._ibvs_kernel is not None  # the compiled path serves this process
    xy = np.zeros((4, 2))
    args = ADDRESSES["dgesdd"], ADDRESSES["cblas_dgemm"], ADDRESSES["cblas_dgemv"]
    status, _ = baseline_kernel.ibvs_twist(*args, xy, xy, np.array([0.4, -0.1, 0.4, 0.4]), np.full(4, 0.4), 1.0, 0)
    assert status != OK
    with pytest.raises(ValueError, match="depths must be positive and finite"):
        c._ibvs_twist(xy, np.array([0.4, np.nan, 0.4, 0.4]))
    # a good frame: the controller's twist is the reference's
    m = np.column_stack([goal.reshape(4, 2) + 5.0, np.ones(4)]) @ np.linalg.inv(A).T
    assert np.array_equal(c._ibvs_twist(m[:, :2], c.Z_star),
                          ibvs_twist(m[:, :2], c.m_star[:, :2], c.Z_star, c.Z_star, c.gain, "current"))


def test_the_baselines_axis_angle_is_the_references_bit_for_bit_on_every_branch():
    c = BaselineController("ibvs", np.array([[1267.5, 0.0, 257.0], [0.0, 1267.5, 253.0], [0.0, 0.0, 1.0]]),
                           np.array([130.0, 380.0, 390.0, 367.0, 400.0, 127.0, 143.0, 114.0]), [0.0, 0.0, 1.0])
    assert c._ddot is not None  # the compiled terms serve this process
    rng = np.random.default_rng(13)
    angles = [*rng.uniform(1e-4, np.pi - 1e-3, 2000), *10.0 ** rng.uniform(-7, -4, 100), *(np.pi - 10.0 ** rng.uniform(
        -6, -3, 100)), 0.0, np.pi]
    for angle in angles:
        axis = rng.standard_normal(3)
        R = rotation_from_axis_angle(axis / np.linalg.norm(axis) * angle)
        theta = c._axis_angle(R)
        assert np.array_equal(theta, axis_angle_from_rotation(R))
        np.testing.assert_allclose(np.linalg.norm(theta), angle, rtol=1e-6, atol=1e-9)  # the angle it was built from
    with pytest.raises(ValueError, match="not a rotation"):
        c._axis_angle(np.eye(3) * 1.01)
    ok = baseline_kernel.rotation_terms(ADDRESSES["cblas_ddot"], np.diag([1.0, 1.0, -1.0]))[0]
    assert not ok  # a reflection: the reference's case
