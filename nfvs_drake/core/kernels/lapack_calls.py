"""numpy's own BLAS and LAPACK, called from compiled code: for a kernel whose results must be
numpy's bit for bit (numba's ``np.linalg`` needs SciPy, which this project does not install,
and a hand-written SVD or eigensolver agrees with LAPACK only to round-off).

numpy's wheels carry OpenBLAS (``scipy-openblas64``: LAPACK and CBLAS with 64-bit integers,
symbols ``scipy_<name>_64_`` / ``scipy_cblas_<name>64_``), and ``numpy.linalg`` and ``@``
call it. :func:`addresses` finds that library in this process and returns the functions'
addresses; a kernel takes them as arguments (so that numba can cache it: no address is
compiled in) and calls them through :func:`call_pointers` (Fortran LAPACK: every argument by
reference) or :func:`cblas_dgemm` / :func:`cblas_dgemv` (by value, as numpy calls them).
Called with the arguments numpy passes, they compute what numpy computes, on any CPU
(OpenBLAS picks its kernels per CPU, for numpy and for these calls alike). A caller still
checks its results against numpy once per process
(:func:`~.lapack_routines.routines_match_numpy`) and takes the numpy path when they differ or
the library is not found. The routines built on these calls are in :mod:`.lapack_routines`.
"""

from __future__ import annotations

import ctypes
import glob
import os

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from .jit import njit

ROW_MAJOR, COL_MAJOR, NO_TRANS, TRANS = 101, 102, 111, 112  # CBLAS enums
_FUNCTIONS = {"dgesdd": "scipy_dgesdd_64_", "dsyevd": "scipy_dsyevd_64_", "dgesv": "scipy_dgesv_64_",
              "cblas_dgemm": "scipy_cblas_dgemm64_", "cblas_dgemv": "scipy_cblas_dgemv64_",
              "cblas_dsyrk": "scipy_cblas_dsyrk64_", "cblas_ddot": "scipy_cblas_ddot64_"}
_ADDRESSES: dict | None = None


def _candidate_libraries() -> list[str]:
    """The OpenBLAS builds loaded in this process (Linux: /proc/self/maps; OpenCV brings its own,
    without these symbols), then the one in numpy's wheel."""
    np.linalg.svd(np.eye(2))  # numpy.linalg's extension (and its OpenBLAS) is loaded
    paths = []
    try:
        with open("/proc/self/maps") as maps:
            for line in maps:
                fields = line.split()
                if len(fields) >= 6 and "openblas" in os.path.basename(fields[-1]) and fields[-1] not in paths:
                    paths.append(fields[-1])
    except OSError:
        pass
    root = os.path.dirname(np.__file__)
    return paths + glob.glob(os.path.join(root + ".libs", "*openblas64*")) + glob.glob(
        os.path.join(root, ".dylibs", "*openblas64*"))


def addresses() -> dict | None:
    """{name: address} of :data:`_FUNCTIONS` in numpy's OpenBLAS, or None (not found, or
    another BLAS: the callers' numpy path)."""
    global _ADDRESSES
    if _ADDRESSES is None:
        _ADDRESSES = {}
        for path in _candidate_libraries():
            try:
                lib = ctypes.CDLL(path)
                _ADDRESSES = {name: ctypes.cast(getattr(lib, symbol), ctypes.c_void_p).value
                              for name, symbol in _FUNCTIONS.items()}
                break
            except (OSError, AttributeError):  # not numpy's build: the next one
                continue
    return _ADDRESSES or None


@intrinsic
def call_pointers(typingctx, address, pointers):
    """``void f(void *, …)`` at ``address`` (int) with the addresses ``pointers`` (a tuple of
    ints): a Fortran LAPACK routine, whose arguments are all references."""
    if not (isinstance(pointers, types.UniTuple) and isinstance(pointers.dtype, types.Integer)):
        return None
    count = pointers.count

    def codegen(context, builder, signature, args):
        i8p = ir.IntType(8).as_pointer()
        fn = builder.inttoptr(args[0], ir.FunctionType(ir.VoidType(), [i8p] * count).as_pointer())
        builder.call(fn, [builder.inttoptr(builder.extract_value(args[1], i), i8p) for i in range(count)])
        return context.get_dummy_value()

    return types.void(address, pointers), codegen


def _by_value(kinds: str, returns_double: bool = False):
    """An intrinsic calling ``void f(…)`` (``double f(…)`` when ``returns_double``) at an
    address with arguments by value: ``kinds`` per argument, ``i`` int32 (a CBLAS enum), ``q``
    int64 (an ILP64 integer), ``d`` double, ``p`` a pointer (given as an int)."""
    llvm = {"i": ir.IntType(32), "q": ir.IntType(64), "d": ir.DoubleType(), "p": ir.IntType(8).as_pointer()}

    def typer(typingctx, address, args):
        if not (isinstance(args, types.BaseTuple) and len(args) == len(kinds)):
            return None

        def codegen(context, builder, signature, llvm_args):
            result = ir.DoubleType() if returns_double else ir.VoidType()
            fnty = ir.FunctionType(result, [llvm[k] for k in kinds])
            fn = builder.inttoptr(llvm_args[0], fnty.as_pointer())
            values = []
            for i, k in enumerate(kinds):
                v = builder.extract_value(llvm_args[1], i)
                if k == "p":
                    v = builder.inttoptr(v, llvm[k])
                elif k in "iq":
                    v = builder.trunc(v, llvm[k]) if v.type.width > llvm[k].width else builder.sext(v, llvm[k]) \
                        if v.type.width < llvm[k].width else v
                values.append(v)
            value = builder.call(fn, values)
            return value if returns_double else context.get_dummy_value()

        return (types.float64 if returns_double else types.void)(address, args), codegen

    return intrinsic(typer)


_dgemm = _by_value("iiiqqqdpqpqdpq")  # order, transA, transB, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc
_dgemv = _by_value("iiqqdpqpqdpq")  # order, trans, M, N, alpha, A, lda, x, incx, beta, y, incy
_dsyrk = _by_value("iiiqqdpqdpq")  # order, uplo, trans, N, K, alpha, A, lda, beta, C, ldc
_ddot = _by_value("qpqpq", returns_double=True)  # N, x, incx, y, incy
UPPER = 121  # CBLAS enum


@njit
def cblas_dgemm(address, order, trans_a, trans_b, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc):
    """``cblas_dgemm`` (numpy's ``@`` of two matrices); ``a``, ``b``, ``c`` arrays."""
    _dgemm(address, (order, trans_a, trans_b, m, n, k, alpha, a.ctypes.data, lda, b.ctypes.data, ldb, beta,
                     c.ctypes.data, ldc))


@njit
def cblas_dsyrk(address, order, uplo, trans, n, k, alpha, a, lda, beta, c, ldc):
    """``cblas_dsyrk`` (numpy's ``@`` of a matrix and its own transpose); ``a``, ``c`` arrays."""
    _dsyrk(address, (order, uplo, trans, n, k, alpha, a.ctypes.data, lda, beta, c.ctypes.data, ldc))


@njit
def cblas_ddot(address, n, x, incx, y, incy):
    """``cblas_ddot`` (numpy's ``x.dot(y)`` of two vectors); ``x``, ``y`` arrays."""
    return _ddot(address, (n, x.ctypes.data, incx, y.ctypes.data, incy))


@njit
def cblas_dgemv(address, order, trans, m, n, alpha, a, lda, x, incx, beta, y, incy):
    """``cblas_dgemv`` (numpy's ``@`` of a matrix and a vector); ``a``, ``x``, ``y`` arrays."""
    _dgemv(address, (order, trans, m, n, alpha, a.ctypes.data, lda, x.ctypes.data, incx, beta, y.ctypes.data,
                     incy))


__all__ = ["COL_MAJOR", "NO_TRANS", "ROW_MAJOR", "TRANS", "UPPER", "addresses", "call_pointers", "cblas_ddot",
           "cblas_dgemm", "cblas_dgemv", "cblas_dsyrk"]
