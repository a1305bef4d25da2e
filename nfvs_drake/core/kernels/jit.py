"""The numba decorator of the kernels and the switch back to the numpy reference."""

from __future__ import annotations

import os

import numba

KERNELS_ENV = "NFVS_DRAKE_KERNELS"  # "numpy" → the reference modules everywhere


def kernels_enabled() -> bool:
    """True unless ``NFVS_DRAKE_KERNELS=numpy``."""
    return os.environ.get(KERNELS_ENV, "compiled").strip().lower() != "numpy"


def njit(fn):
    """numba.njit with an on-disk cache, no fast-math (results equal the reference's to
    round-off), no GIL held."""
    return numba.njit(cache=True, nogil=True)(fn)


__all__ = ["KERNELS_ENV", "kernels_enabled", "njit"]
