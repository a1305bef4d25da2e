"""Running a campaign's tasks on this machine: in this process (1 worker) or a pool of
worker processes (``--workers N``).

Python systems hold the GIL, so parallel runs need processes (drake issue #17363; Drake's
own ``MonteCarloSimulation`` runs serially from Python). Workers are started with
``spawn`` (a clean interpreter: nothing of the parent's Drake state is forked) and load
the compiled kernels from numba's disk cache once each; they ignore SIGINT / SIGTERM,
which the campaign's process handles (it stops submitting, lets the running tasks finish
and records them).
"""

from __future__ import annotations

import multiprocessing
import signal
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from ..core.kernels import ensure_compiled, warm_up
from ..runs.interruption import StopRequest
from .engine_error import CampaignEngineError
from .runner import RunTask, error_result, run_task

# A task whose worker process died this many times is recorded as an error, not retried.
MAX_WORKER_DEATHS = 2


def _init_worker() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    warm_up()


def _died(task: RunTask, err: Exception) -> dict:
    return error_result(task, f"the worker process running this sample died ({type(err).__name__}: {err}); it was "
                              f"retried {MAX_WORKER_DEATHS - 1} time(s)", "died")


class LocalEngine:
    """``workers`` = 1: runs the tasks one after the other in this process; more: a pool."""

    name = "local"

    def __init__(self, workers: int = 1):
        if not (isinstance(workers, int) and workers >= 1):
            raise ValueError(f"--workers must be an integer >= 1, got {workers!r}")
        self.workers = workers

    def describe(self) -> str:
        return f"{self.workers} local worker process{'es' if self.workers > 1 else ''}" if self.workers > 1 \
            else "1 worker (this process)"

    def run(self, tasks: list[RunTask], on_result, stop: StopRequest) -> None:
        """Call ``on_result(result)`` for each finished task, as it finishes; return when all
        are done, or — once ``stop`` is requested — when the running ones are."""
        if self.workers == 1:
            for task in tasks:
                if stop.requested:
                    return
                on_result(run_task(task))
            return
        ensure_compiled()  # a cold cache is filled once here, not by every worker at once
        todo, deaths = list(tasks), {}
        while todo and not stop.requested:
            todo = self._pool_round(todo, on_result, stop, deaths)

    def _pool_round(self, tasks, on_result, stop, deaths) -> list[RunTask]:
        """One pool's life; returns the tasks to resubmit when a worker process died."""
        ctx = multiprocessing.get_context("spawn")
        retry, completed = [], 0
        with ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx, initializer=_init_worker) as pool:
            pending = {pool.submit(run_task, t): t for t in tasks}
            stopping = False
            while pending:
                done, _ = wait(list(pending), timeout=0.25, return_when=FIRST_COMPLETED)
                for future in done:
                    task = pending.pop(future)
                    if future.cancelled():
                        continue
                    try:
                        result = future.result()
                    except BrokenProcessPool as err:
                        if completed == 0 and not deaths:
                            raise CampaignEngineError(
                                f"the worker processes could not start or died at once ({err}); run with "
                                "--workers 1 to see the error in this process") from None
                        deaths[task] = deaths.get(task, 0) + 1
                        if deaths[task] >= MAX_WORKER_DEATHS:
                            on_result(_died(task, err))
                        else:
                            retry.append(task)
                        continue
                    completed += 1
                    on_result(result)
                if stop.requested and not stopping:  # keep the running tasks, drop the queued ones
                    stopping = True
                    for future in list(pending):
                        if future.cancel():
                            pending.pop(future)
        return [] if stop.requested else retry


__all__ = ["LocalEngine"]
