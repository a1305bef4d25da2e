"""numpy's small products, bit for bit, in compiled code: for a kernel that replaces numpy
code whose results must not change (the n* estimator's frame candidates,
:mod:`.candidates_kernel`).

numpy computes ``a @ b`` and ``a.dot(b)`` of 1-D float64 vectors and ``B @ x`` of a 3 × 3
matrix through OpenBLAS (ddot, dgemv), whose kernels for these sizes are fused multiply-add
chains in a fixed order — not the left-to-right sums of :mod:`.small_linalg`, which differ
in the last bit about half the time. :func:`blas_dot` and :func:`blas_matvec3` are those
chains (measured against numpy 2.x's OpenBLAS 0.3 on x86-64 Haswell kernels). Another BLAS
or another CPU's kernels may order them otherwise, so :func:`products_match_numpy` checks
them against numpy on random samples once per process, and callers use their compiled path
only when it holds (else the numpy reference: the same results, more slowly).
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from .jit import njit


@intrinsic
def fma(typingctx, a, b, c):
    """a·b + c rounded once (LLVM's ``llvm.fma.f64``)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
        return builder.call(fn, args)

    return sig, codegen


@njit
def blas_dot(a, b):
    """numpy's ``a @ b`` of two float64 vectors of length < 32 (OpenBLAS ddot's tail loop:
    acc = fma(b_i, a_i, acc) from 0)."""
    acc = 0.0
    for i in range(a.shape[0]):
        acc = fma(b[i], a[i], acc)
    return acc


@njit
def blas_norm(a):
    """numpy's ``np.linalg.norm(a)`` of a float64 vector of length < 32 (√(a·a))."""
    return np.sqrt(blas_dot(a, a))


@njit
def blas_matvec3(B, x):
    """numpy's ``B @ x`` for a C-ordered 3 × 3 float64 ``B`` and a 3-vector (OpenBLAS dgemv:
    each row an fma chain over the columns 1, 0, 2)."""
    y = np.empty(3)
    for i in range(3):
        acc = fma(B[i, 1], x[1], 0.0)
        acc = fma(B[i, 0], x[0], acc)
        y[i] = fma(B[i, 2], x[2], acc)
    return y


_MATCH: bool | None = None


def products_match_numpy(samples: int = 400) -> bool:
    """Whether :func:`blas_dot`, :func:`blas_norm` and :func:`blas_matvec3` equal numpy's
    products bit for bit on ``samples`` random draws of mixed scales (checked once per
    process)."""
    global _MATCH
    if _MATCH is None:
        rng = np.random.default_rng(20261221)
        ok = True
        for _ in range(samples):
            scale = 10.0 ** rng.uniform(-3, 3, size=3)
            a, b = rng.standard_normal(3) * scale, rng.standard_normal(3)
            B = np.ascontiguousarray(rng.standard_normal((3, 3)) * scale)
            ok = (ok and float(a @ b) == blas_dot(a, b) and float(a.dot(b)) == blas_dot(a, b)
                  and float(np.linalg.norm(a)) == blas_norm(a) and np.array_equal(B @ a, blas_matvec3(B, a)))
            if not ok:
                break
        _MATCH = bool(ok)
    return _MATCH


__all__ = ["blas_dot", "blas_matvec3", "blas_norm", "fma", "products_match_numpy"]
