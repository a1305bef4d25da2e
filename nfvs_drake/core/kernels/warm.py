"""One call of every kernel on a sample input: compiles them on the first run on a machine
(and says so, once), loads them from the disk cache afterwards."""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

import numpy as np
from numba.core.errors import NumbaPerformanceWarning

from . import camera_kernel, homography_kernel, marker_kernel, planner_kernel, rotation_kernels, small_linalg, tracking_kernel
from .jit import kernels_enabled

_WARM = False


_KERNELS = (homography_kernel.decompose, planner_kernel.evaluate, tracking_kernel.evaluate_branch, camera_kernel.view,
            camera_kernel.body_view, marker_kernel.coarse_boxes)


def _cached_on_disk() -> bool:
    """Whether numba's on-disk cache holds the kernels — where numba put it: beside the
    modules, or its user-wide cache folder when the package folder is read-only."""
    try:
        return all(Path(k._cache._cache_file._index_path).is_file() for k in _KERNELS)
    except AttributeError:  # another numba's internals: fall back to the package folder
        folder = Path(__file__).resolve().parent / "__pycache__"
        return folder.is_dir() and any(folder.glob("*.nbi"))


def warm_up(verbose: bool = True) -> float:
    """Compile (first run on this machine) or load every kernel once per process; returns the
    seconds it took. Prints one line to stderr when it has to compile."""
    global _WARM
    if _WARM or not kernels_enabled():
        return 0.0
    if verbose and not _cached_on_disk():
        print("nfvs-drake: compiling kernels, first run only ...", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    with warnings.catch_warnings():  # numba's advice on array layouts is for us, not for users
        warnings.simplefilter("ignore", NumbaPerformanceWarning)
        _call_every_kernel()
    _WARM = True
    return time.perf_counter() - t0


def _call_every_kernel() -> None:
    A = np.array([[1267.5, 0.0, 257.0], [0.0, 1267.5, 253.0], [0.0, 0.0, 1.0]])
    goal = np.array([[130.0, 380.0], [390.0, 367.0], [400.0, 127.0], [143.0, 114.0]])
    T, x, _ = homography_kernel.normalise(goal)
    m = np.column_stack([goal, np.ones(4)]) @ np.linalg.inv(A).T  # numpy here, outside the kernels
    homography_kernel.decompose(T, x, m, A, np.linalg.inv(A), goal + 3.0)
    rotation_kernels.axis_angle_from_rotation(rotation_kernels.rotation_from_axis_angle(np.array([0.1, 0.2, 0.3])))
    rotation_kernels.is_rotation(np.eye(3))
    small_linalg.det3(np.eye(3))
    x = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.4])
    camera_kernel.view(x, np.zeros((4, 3)), A)
    camera_kernel.body_view(np.eye(4), np.eye(4), np.zeros((4, 3)), A)
    camera_kernel.derivative(x, np.ones(6))
    planner_kernel.warm(A, goal, m)
    tracking_kernel.warm(A)
    rgb = np.zeros((8, 8, 3), dtype=np.uint8)
    rgb.setflags(write=False)  # as the rendered frames come (read-only views): the same specialisation
    chroma = np.full((4, 3), 1.0 / 3.0)
    marker_kernel.coarse_boxes(rgb, 4, chroma, 50, 40, 0.0144)
    marker_kernel.blob_moments(rgb, 0, 0, 8, 0, 8, chroma, 50, 40, 0.0144)
    marker_kernel.max_mahalanobis2(rgb, 0, 0, 8, 0, 8, chroma, 50, 40, 0.0144, 1.0, 1.0, np.eye(2))


__all__ = ["warm_up"]
