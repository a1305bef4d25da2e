"""One call of every kernel on a sample input: compiles them on the first run on a machine
(and says so, once), loads them from the disk cache afterwards.

A cold compile is split over two processes when the machine has two cores or more: the
homography decomposition (about half the compile time on its own) in one, every other
kernel in the other, both writing numba's disk cache; this process then loads the cache.
If that fails (no second core, an unwritable cache, no ``sys.executable``), it compiles
here, as before."""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
from numba.core.errors import NumbaPerformanceWarning

from . import (
    baseline_kernel,
    blas_products,
    board_fit_kernel,
    board_view_kernel,
    camera_kernel,
    candidates_kernel,
    feature_rate_kernel,
    homography_kernel,
    lapack_routines,
    loop_kernel,
    marker_kernel,
    planner_kernel,
    rotation_kernels,
    small_linalg,
    tracking_kernel,
)
from .jit import kernels_enabled

# POSIX file locks for the compile lock (None elsewhere: the lock is then skipped).
fcntl = importlib.import_module("fcntl") if importlib.util.find_spec("fcntl") else None

_WARM = False
NOTE = "nfvs-drake: compiling kernels, first run only ..."


_KERNELS = (homography_kernel._decompose, planner_kernel._evaluate, tracking_kernel._evaluate_branch, camera_kernel.view,
            camera_kernel.body_view, marker_kernel.coarse_boxes, board_fit_kernel.fit, loop_kernel.nf_derivative,
            loop_kernel.nf_evaluation, loop_kernel.servo_derivative, loop_kernel.servo_outputs,
            candidates_kernel.frame_candidates, blas_products.blas_matvec3, baseline_kernel.ibvs_twist,
            board_view_kernel.corner_pixels, feature_rate_kernel.feature_rate)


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
    t0 = time.perf_counter()
    with _quiet_numba():
        if not _cached_on_disk():
            _fill_cache(verbose)
        _call_every_kernel()  # loads them (or finds them compiled in this process)
    _WARM = True
    return time.perf_counter() - t0


def _fill_cache(verbose: bool) -> None:
    """Compile the kernels into the disk cache — in two processes, else here — unless another
    process did while this one waited for the lock (pytest-xdist workers, a pool)."""
    with _compile_lock():
        if _cached_on_disk():
            return
        if verbose:
            print(NOTE, file=sys.stderr, flush=True)
        if not _compile_in_two_processes():
            _call_every_kernel()  # here, still under the lock: the others then load the cache


@contextlib.contextmanager
def _quiet_numba():
    """numba's advice on array layouts is for us, not for users."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumbaPerformanceWarning)
        yield


def _compile_in_two_processes() -> bool:
    """Fill numba's disk cache from two processes at once (groups 0 and 1 of
    :func:`_call_every_kernel`); whether the cache holds every kernel afterwards."""
    if (os.cpu_count() or 1) < 2 or not sys.executable:
        return False
    code = "import sys; from nfvs_drake.core.kernels.warm import _compile_group; _compile_group(int(sys.argv[1]))"
    # The children import this very package (a checkout on sys.path as well as an installed one).
    package_root = str(Path(__file__).resolve().parents[3])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (package_root, os.environ.get("PYTHONPATH")) if p)}
    try:
        procs = [subprocess.Popen([sys.executable, "-c", code, str(group)], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, env=env) for group in (0, 1)]
        finished = [p.wait() == 0 for p in procs]
    except OSError:
        return False
    return all(finished) and _cached_on_disk()


def ensure_compiled(verbose: bool = True) -> None:
    """Make numba's disk cache hold every kernel (compiling them, with the note, when it does
    not): for a process about to start workers that load them. Nothing when the cache is warm."""
    if kernels_enabled() and not _cached_on_disk():
        warm_up(verbose)  # the cold path compiles into the cache; loading them here then costs ≈ 0.5 s


@contextlib.contextmanager
def _compile_lock():
    """An exclusive lock (POSIX ``flock`` on a file in the temp folder) held while compiling,
    so processes starting cold together compile once and then load; no lock without fcntl."""
    if fcntl is None:  # not POSIX: each process compiles on its own, as numba allows
        yield
        return
    with open(Path(tempfile.gettempdir()) / "nfvs_drake_kernels.lock", "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _compile_group(group: int) -> None:
    """Entry point of a compiling process: one group of :func:`_call_every_kernel`."""
    with _quiet_numba():
        _call_every_kernel(group)


def _call_every_kernel(group: int | None = None) -> None:
    """Call every kernel once with the argument types the loops use; ``group`` 0: only the
    homography decomposition, 1: only the others (None: all)."""
    A = np.array([[1267.5, 0.0, 257.0], [0.0, 1267.5, 253.0], [0.0, 0.0, 1.0]])
    goal = np.array([[130.0, 380.0], [390.0, 367.0], [400.0, 127.0], [143.0, 114.0]])
    T, x, _ = homography_kernel.normalise(goal)
    m = np.column_stack([goal, np.ones(4)]) @ np.linalg.inv(A).T  # numpy here, outside the kernels
    if group != 1:
        homography_kernel.decompose(T, x, m, A, np.linalg.inv(A), goal + 3.0)
        homography_kernel.decompose_batch(T, x, m, A, np.linalg.inv(A), np.stack([goal + 3.0, goal + 4.0]))
        loop_kernel.warm(A, goal, m, T, x)
        candidates_kernel.warm(A, T, x, m, goal)
    if group == 0:
        return
    rotation_kernels.axis_angle_from_rotation(rotation_kernels.rotation_from_axis_angle(np.array([0.1, 0.2, 0.3])))
    rotation_kernels.is_rotation(np.eye(3))
    blas_products.products_match_numpy()
    baseline_kernel.warm(A)
    board_view_kernel.warm()
    feature_rate_kernel.warm(A)
    lapack_routines.routines_match_numpy()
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
    board = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0], [0.0, 0.2]])
    board_fit_kernel.fit(board, 100.0 * board + 250.0, np.ones(5, dtype=np.bool_), board[:4], 4, 0.3, 2.0, True, 2.0, 5)
    board_fit_kernel.board_pixels(np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64), np.full((1, 4, 2), 9.0),
                                  np.zeros(1, dtype=np.int64), np.array([2, 3, 0, 1]), 0, 2.0, 16.0, 16.0)


__all__ = ["ensure_compiled", "warm_up"]
