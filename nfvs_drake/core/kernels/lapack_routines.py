"""numpy's linear algebra, bit for bit, in compiled code: the routines of ``np.linalg`` and of
``@`` that the compiled baselines and measurement chain need, as numpy calls LAPACK and BLAS
for them (:mod:`.lapack_calls`: the same library, the same arguments, so the same results):

- :func:`svd_thin`: ``np.linalg.svd(a, full_matrices=False)`` (dgesdd, ``jobz = 'S'``);
- :func:`solve`: ``np.linalg.solve(a, b)`` for a matrix ``b`` (dgesv);
- :func:`eigh`: ``np.linalg.eigh(a)`` (dsyevd, ``'V'``, ``'L'``);
- :func:`pinv_times`: ``scale * np.linalg.pinv(a) @ e`` (numpy's pinv: the SVD, its cut-off,
  dgemm, then dgemv);
- :func:`norm`: ``np.linalg.norm(x)`` of a vector (ddot).

Each takes the routine's address (:func:`~.lapack_calls.addresses`) first. Callers use them
only where :func:`routines_match_numpy` holds in the process (checked once on random draws):
:func:`checked_addresses` gives the addresses then, and None otherwise.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import kernels_enabled, njit
from .lapack_calls import COL_MAJOR, NO_TRANS, ROW_MAJOR, TRANS, addresses, call_pointers, cblas_ddot, cblas_dgemm, cblas_dgemv

_MATCH: bool | None = None


@njit
def svd_thin(address, a):
    """(info, u (m, k), s (k), vt (k, n)) of ``a`` (m, n), k = min(m, n): numpy's
    ``np.linalg.svd(a, full_matrices=False)`` — LAPACK's dgesdd, ``jobz = 'S'``, on the matrix
    in column order, with the workspace its query asks for."""
    m, n = a.shape
    k = min(m, n)
    af = a.T.copy()  # column-major a
    s = np.empty(k)
    uf = np.empty((k, m))  # column-major u (m, k)
    vtf = np.empty((n, k))  # column-major vt (k, n)
    ints = np.array([m, n, m, m, k, -1, 0], dtype=np.int64)  # m, n, lda, ldu, ldvt, lwork, info
    iwork = np.empty(8 * k, dtype=np.int64)
    jobz = np.array([83], dtype=np.uint8)  # 'S'
    query = np.zeros(1)
    call_pointers(address, (jobz.ctypes.data, ints[0:].ctypes.data, ints[1:].ctypes.data, af.ctypes.data,
                            ints[2:].ctypes.data, s.ctypes.data, uf.ctypes.data, ints[3:].ctypes.data, vtf.ctypes.data,
                            ints[4:].ctypes.data, query.ctypes.data, ints[5:].ctypes.data, iwork.ctypes.data,
                            ints[6:].ctypes.data))
    lwork = max(1, int(query[0]))
    work = np.empty(lwork)
    ints[5], ints[6] = lwork, 0
    call_pointers(address, (jobz.ctypes.data, ints[0:].ctypes.data, ints[1:].ctypes.data, af.ctypes.data,
                            ints[2:].ctypes.data, s.ctypes.data, uf.ctypes.data, ints[3:].ctypes.data, vtf.ctypes.data,
                            ints[4:].ctypes.data, work.ctypes.data, ints[5:].ctypes.data, iwork.ctypes.data,
                            ints[6:].ctypes.data))
    return ints[6], uf.T.copy(), s, vtf.T.copy()


@njit
def solve(address, a, b):
    """(info, x) with a x = b for ``a`` (m, m) and ``b`` (m, n): numpy's ``np.linalg.solve(a, b)``
    — LAPACK's dgesv on both in column order."""
    m, n = b.shape
    af, bf = a.T.copy(), b.T.copy()  # column-major a and b
    ints = np.array([m, n, m, m, 0], dtype=np.int64)  # n, nrhs, lda, ldb, info
    ipiv = np.empty(m, dtype=np.int64)
    call_pointers(address, (ints[0:].ctypes.data, ints[1:].ctypes.data, af.ctypes.data, ints[2:].ctypes.data,
                            ipiv.ctypes.data, bf.ctypes.data, ints[3:].ctypes.data, ints[4:].ctypes.data))
    return ints[4], bf.T.copy()


@njit
def pinv_times(gesdd, gemm, gemv, a, scale, e):
    """(info, (``scale`` · pinv(``a``)) @ ``e``) as numpy computes ``scale * np.linalg.pinv(a) @ e``
    (its default rcond 1e-15: singular values below 1e-15 · σ_max are dropped)."""
    m, n = a.shape
    info, u, s, vt = svd_thin(gesdd, a)
    k = s.shape[0]
    out = np.zeros(n)
    if info != 0:
        return info, out
    cutoff = 1e-15 * s.max()
    for i in range(k):
        s[i] = 1.0 / s[i] if s[i] > cutoff else 0.0
    b = np.empty((k, m))  # s[:, None] * u.T
    for i in range(k):
        for j in range(m):
            b[i, j] = s[i] * u[j, i]
    p = np.empty((n, m))  # vt.T @ b: numpy passes vt.T (a transposed view) as vt with CblasTrans
    cblas_dgemm(gemm, ROW_MAJOR, TRANS, NO_TRANS, n, m, k, 1.0, vt, n, b, m, 0.0, p, m)
    for i in range(n):
        for j in range(m):
            p[i, j] = scale * p[i, j]
    ec = e.copy()
    # (n, m) C-ordered @ (m,): numpy's gemv takes it column-major, transposed
    cblas_dgemv(gemv, COL_MAJOR, TRANS, m, n, 1.0, p, m, ec, 1, 0.0, out, 1)
    return 0, out


@njit
def norm(address, x):
    """np.linalg.norm(x) of a contiguous vector ``x``: √(x·x), the dot product by ddot as numpy's."""
    return math.sqrt(cblas_ddot(address, x.shape[0], x, 1, x, 1))


@njit
def eigh(address, a):
    """(info, w (n), v (n, n)) of the symmetric ``a`` (its lower triangle): numpy's
    ``np.linalg.eigh(a)`` — LAPACK's dsyevd, ``'V'``, ``'L'``, with the workspace its query asks for."""
    n = a.shape[0]
    vf = a.T.copy()  # column-major a, then the eigenvectors
    w = np.empty(n)
    ints = np.array([n, n, -1, -1, 0], dtype=np.int64)  # n, lda, lwork, liwork, info
    flags = np.array([86, 76], dtype=np.uint8)  # 'V', 'L'
    query, iquery = np.zeros(1), np.zeros(1, dtype=np.int64)
    call_pointers(address, (flags[0:].ctypes.data, flags[1:].ctypes.data, ints[0:].ctypes.data, vf.ctypes.data,
                            ints[1:].ctypes.data, w.ctypes.data, query.ctypes.data, ints[2:].ctypes.data,
                            iquery.ctypes.data, ints[3:].ctypes.data, ints[4:].ctypes.data))
    work, iwork = np.empty(max(1, int(query[0]))), np.empty(max(1, iquery[0]), dtype=np.int64)
    ints[2], ints[3], ints[4] = work.shape[0], iwork.shape[0], 0
    call_pointers(address, (flags[0:].ctypes.data, flags[1:].ctypes.data, ints[0:].ctypes.data, vf.ctypes.data,
                            ints[1:].ctypes.data, w.ctypes.data, work.ctypes.data, ints[2:].ctypes.data,
                            iwork.ctypes.data, ints[3:].ctypes.data, ints[4:].ctypes.data))
    return ints[4], w, vf.T.copy()


def routines_match_numpy(samples: int = 300) -> bool:
    """Whether :func:`pinv_times`, :func:`solve`, :func:`eigh` and :func:`norm` equal numpy's
    ``scale * np.linalg.pinv(a) @ e``, ``np.linalg.solve``, ``np.linalg.eigh`` and ``np.linalg.norm`` bit for bit on
    ``samples`` random draws each — full rank and rank-deficient 2N × 6 matrices of mixed column
    scales, intrinsics-like and general 3 × 3 systems, 9 × 9 normal matrices (checked once per
    process; False when numpy's OpenBLAS is not found)."""
    global _MATCH
    if _MATCH is None:
        ad = addresses()
        ok = ad is not None
        rng = np.random.default_rng(20261221)
        for t in range(samples if ok else 0):
            a = rng.standard_normal((2 * int(rng.integers(4, 9)), 6)) * 10.0 ** rng.uniform(-2, 2, size=(1, 6))
            if t % 5 == 0:
                a[:, 5] = 2.0 * a[:, 4]
            e, scale = rng.standard_normal(len(a)), float(-rng.uniform(0.1, 2.0))
            info, out = pinv_times(ad["dgesdd"], ad["cblas_dgemm"], ad["cblas_dgemv"], a, scale, e)
            if info != 0 or not np.array_equal(out, scale * np.linalg.pinv(a) @ e):
                ok = False
                break
            A = np.triu(rng.standard_normal((3, 3))) * 10.0 ** rng.uniform(-1, 3) + 3.0 * np.eye(3)
            A[2] = (0.0, 0.0, 1.0)
            if t % 2:
                A = rng.standard_normal((3, 3))
            b = rng.uniform(-1e3, 1e3, size=(3, 4))
            info, x = solve(ad["dgesv"], A, b)
            if info != 0 or not np.array_equal(x, np.linalg.solve(A, b)):
                ok = False
                break
            M = rng.standard_normal((8, 9)) * 10.0 ** rng.uniform(-2, 2)
            S = M.T @ M
            info, w, v = eigh(ad["dsyevd"], S)
            w0, v0 = np.linalg.eigh(S)
            if info != 0 or not (np.array_equal(w, w0) and np.array_equal(v, v0)):
                ok = False
                break
            x = rng.standard_normal(3 + 6 * (t % 2)) * 10.0 ** rng.uniform(-3, 3)
            if norm(ad["cblas_ddot"], x) != float(np.linalg.norm(x)):
                ok = False
                break
        _MATCH = bool(ok)
    return _MATCH


def checked_addresses() -> dict | None:
    """numpy's OpenBLAS routines (:func:`~.lapack_calls.addresses`) where the kernels are
    enabled and :func:`routines_match_numpy` holds in this process, else None (the numpy path)."""
    return addresses() if kernels_enabled() and routines_match_numpy() else None


__all__ = ["checked_addresses", "eigh", "norm", "pinv_times", "routines_match_numpy", "solve", "svd_thin"]
