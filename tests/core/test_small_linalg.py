"""The kernels' small dense linear algebra (core/kernels/small_linalg.py) against numpy's
LAPACK-backed routines: products, the 3×3 determinant, the symmetric 3×3 eigenproblem
(random, repeated and already-diagonal cases) and the pivoting solver (well-conditioned,
needing a row swap, ill-conditioned, near-singular and singular systems)."""

import numpy as np
import pytest

from nfvs_drake.core.kernels.small_linalg import det3, dot, gauss_solve, mm, mv, sym_eig3, vm


def _random_rotation(rng):
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    return Q * np.sign(np.diag(R))


def test_products_and_determinant_match_numpy():
    rng = np.random.default_rng(0)
    for _ in range(50):
        A, B, x = rng.normal(size=(4, 3)), rng.normal(size=(3, 5)), rng.normal(size=3)
        np.testing.assert_allclose(mm(A, B), A @ B, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(mv(A, x), A @ x, rtol=1e-13, atol=1e-14)
        y = rng.normal(size=4)
        np.testing.assert_allclose(vm(y, A), y @ A, rtol=1e-13, atol=1e-14)
        assert dot(x, x) == pytest.approx(float(x @ x), rel=1e-14)
        M = rng.normal(size=(3, 3))
        assert det3(M) == pytest.approx(np.linalg.det(M), rel=1e-12, abs=1e-14)


def _check_eigen(S, w, V, tol):
    assert np.all(np.diff(w) <= 1e-15 * max(1.0, np.abs(w).max()))  # descending
    np.testing.assert_allclose(V.T @ V, np.eye(3), atol=tol)  # orthonormal, also inside a repeated eigenspace
    np.testing.assert_allclose(S @ V, V * w, atol=tol * max(1.0, np.abs(w).max()))  # S v = λ v
    np.testing.assert_allclose(w, np.sort(np.linalg.eigvalsh(S))[::-1], atol=tol * max(1.0, np.abs(w).max()))


def test_symmetric_eigen_of_random_matrices():
    rng = np.random.default_rng(1)
    for _ in range(200):
        M = rng.normal(size=(3, 3)) * 10 ** rng.uniform(-3, 3)
        S = M + M.T
        w, V = sym_eig3(S)
        _check_eigen(S, w, V, 1e-12)


@pytest.mark.parametrize("eigenvalues", [(2.0, 2.0, 1.0), (3.0, 1.0, 1.0), (5.0, 5.0, 5.0), (1.0, 1.0 + 1e-12, 0.5),
                                         (1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (4.0, -4.0, -4.0)])
def test_symmetric_eigen_with_repeated_eigenvalues(eigenvalues):
    """Repeated (and nearly repeated) eigenvalues: the eigenvector basis is not unique, but it
    must still be an orthonormal basis of eigenvectors (what the decomposition relies on)."""
    rng = np.random.default_rng(2)
    for _ in range(20):
        Q = _random_rotation(rng)
        S = Q @ np.diag(eigenvalues) @ Q.T
        S = 0.5 * (S + S.T)
        w, V = sym_eig3(S)
        _check_eigen(S, w, V, 1e-12)


def test_symmetric_eigen_of_a_diagonal_matrix_is_exact():
    w, V = sym_eig3(np.diag([1.0, 3.0, 2.0]))
    assert list(w) == [3.0, 2.0, 1.0]
    assert np.array_equal(np.abs(V), np.eye(3)[:, [1, 2, 0]])


def test_gauss_solve_matches_numpy_and_pivots():
    rng = np.random.default_rng(3)
    for n in (3, 6, 8):
        for _ in range(50):
            M, b = rng.normal(size=(n, n)), rng.normal(size=n)
            x, ok = gauss_solve(M, b, 1e-14)
            assert ok
            np.testing.assert_allclose(x, np.linalg.solve(M, b), rtol=1e-9, atol=1e-10)
    # A zero leading pivot needs a row swap; without pivoting this divides by zero.
    M = np.array([[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [3.0, 0.0, 1.0]])
    x, ok = gauss_solve(M, np.array([1.0, 2.0, 3.0]), 1e-14)
    assert ok and np.allclose(M @ x, [1.0, 2.0, 3.0], atol=1e-14)


def test_gauss_solve_on_ill_conditioned_and_near_singular_systems():
    rng = np.random.default_rng(4)
    Q1, Q2 = _random_rotation(rng), _random_rotation(rng)
    b = rng.normal(size=3)
    # Ill-conditioned but solvable (cond 1e10, above the pivot threshold): the residual is small.
    M = Q1 @ np.diag([1.0, 1e-5, 1e-10]) @ Q2
    x, ok = gauss_solve(M, b, 1e-14)
    assert ok and np.linalg.norm(M @ x - b) <= 1e-5 * np.linalg.norm(b)
    # Near-singular (a pivot below 1e-14 of the largest entry): refused, so the caller uses the reference.
    M = Q1 @ np.diag([1.0, 1.0, 1e-17]) @ Q2
    assert not gauss_solve(M, b, 1e-14)[1]
    # Exactly singular (rank 2) and the zero matrix: refused, never a NaN or inf solution.
    M = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [1.0, 0.0, 1.0]])
    assert not gauss_solve(M, b, 1e-14)[1]
    x, ok = gauss_solve(np.zeros((3, 3)), b, 1e-14)
    assert not ok and np.all(np.isfinite(x))
