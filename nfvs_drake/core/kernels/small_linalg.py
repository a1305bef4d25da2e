"""Small dense linear algebra for the kernels, without BLAS or LAPACK (numba compiles
``@`` and np.linalg through SciPy's bindings; these sizes — 3×3 to 8×8 — are faster as
loops anyway): products (``mm``, ``mv``, ``vm``, ``dot``), the 3×3 determinant, the
symmetric eigenproblem (cyclic Jacobi; n×n and 3×3) and Gaussian elimination with partial pivoting.
``gauss_solve`` returns an ``ok`` flag (False for a near-singular system; callers then fall
back to the numpy reference); ``sym_eig3`` always converges on a symmetric input, and
callers check its eigenvalues (finite, the sign or gap they need)."""

from __future__ import annotations

import numpy as np

from .jit import njit


@njit
def mm(A, B):
    """A B for 2-D arrays."""
    n, k, m = A.shape[0], A.shape[1], B.shape[1]
    C = np.zeros((n, m))
    for i in range(n):
        for j in range(m):
            acc = 0.0
            for r in range(k):
                acc += A[i, r] * B[r, j]
            C[i, j] = acc
    return C


@njit
def mv(A, x):
    """A x for a 2-D A and a vector x."""
    n, k = A.shape[0], A.shape[1]
    y = np.zeros(n)
    for i in range(n):
        acc = 0.0
        for r in range(k):
            acc += A[i, r] * x[r]
        y[i] = acc
    return y


@njit
def vm(x, A):
    """xᵀ A for a vector x and a 2-D A: Aᵀ x (the same sums in the same order)."""
    return mv(A.T, x)


@njit
def dot(a, b):
    acc = 0.0
    for i in range(a.shape[0]):
        acc += a[i] * b[i]
    return acc


@njit
def det3(M):
    return (M[0, 0] * (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1]) - M[0, 1] * (M[1, 0] * M[2, 2] - M[1, 2] * M[2, 0])
            + M[0, 2] * (M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]))


@njit
def sym_eig(S):
    """(eigenvalues ascending, unit eigenvectors as columns) of a symmetric n×n ``S`` by
    cyclic Jacobi rotations, to round-off (at most 50 sweeps; it converges quadratically)."""
    n = S.shape[0]
    A = S.copy()
    V = np.eye(n)
    for _ in range(50):
        off, diag = 0.0, 0.0
        for p in range(n):
            diag += A[p, p] * A[p, p]
            for q in range(p + 1, n):
                off += A[p, q] * A[p, q]
        if off == 0.0 or off <= 1e-36 * diag:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                if A[p, q] == 0.0:
                    continue
                tau = (A[q, q] - A[p, p]) / (2.0 * A[p, q])
                t = (1.0 if tau >= 0 else -1.0) / (abs(tau) + np.sqrt(1.0 + tau * tau))
                c = 1.0 / np.sqrt(1.0 + t * t)
                s = t * c
                for k in range(n):  # A ← Jᵀ A J
                    akp, akq = A[k, p], A[k, q]
                    A[k, p], A[k, q] = c * akp - s * akq, s * akp + c * akq
                for k in range(n):
                    apk, aqk = A[p, k], A[q, k]
                    A[p, k], A[q, k] = c * apk - s * aqk, s * apk + c * aqk
                for k in range(n):
                    vkp, vkq = V[k, p], V[k, q]
                    V[k, p], V[k, q] = c * vkp - s * vkq, s * vkp + c * vkq
    w = np.empty(n)
    for i in range(n):
        w[i] = A[i, i]
    order = np.argsort(w)
    out = np.empty((n, n))
    for j in range(n):
        out[:, j] = V[:, order[j]]
    return w[order], out


@njit
def sym_eig3(S):
    """(eigenvalues in descending order, unit eigenvectors as columns) of a symmetric 3×3
    matrix ``S``: :func:`sym_eig`'s, in the reverse order. Repeated eigenvalues are returned
    repeated, with an orthonormal basis of their eigenspace. There is no ok flag: a non-finite
    ``S`` gives non-finite values, which the callers test."""
    w, V = sym_eig(S)
    return w[::-1].copy(), V[:, ::-1].copy()


@njit
def gauss_solve(M, b, min_pivot_ratio):
    """x with M x = b by Gaussian elimination with partial pivoting; ok False when a pivot is
    below ``min_pivot_ratio`` × the largest entry (near-singular)."""
    n = M.shape[0]
    A = M.copy()
    x = b.copy()
    scale = np.max(np.abs(A))
    if not scale > 0:
        return x, False
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(A[r, col]) > abs(A[piv, col]):
                piv = r
        if abs(A[piv, col]) < min_pivot_ratio * scale:
            return x, False
        if piv != col:
            for k in range(n):
                A[col, k], A[piv, k] = A[piv, k], A[col, k]
            x[col], x[piv] = x[piv], x[col]
        for r in range(col + 1, n):
            f = A[r, col] / A[col, col]
            if f != 0.0:
                for k in range(col, n):
                    A[r, k] -= f * A[col, k]
                x[r] -= f * x[col]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]
    return x, True


__all__ = ["det3", "dot", "gauss_solve", "mm", "mv", "sym_eig", "sym_eig3", "vm"]
