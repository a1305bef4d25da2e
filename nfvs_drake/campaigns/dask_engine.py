"""Running a campaign's tasks on an existing Dask distributed cluster (``--dask-scheduler``).

Dask is the optional ``cluster`` extra (``pip install -e '.[cluster]'``), imported only when
this engine is used. Every worker of the cluster needs nfvs-drake installed (the same
version) — the tasks are :func:`~nfvs_drake.campaigns.runner.run_task` calls on small
picklable :class:`~nfvs_drake.campaigns.runner.RunTask` values. Results stream back as they
finish and are recorded by the campaign's process; a stop request cancels the tasks not yet
finished (the finished ones are recorded).
"""

from __future__ import annotations

import importlib
import uuid

from ..runs.interruption import StopRequest
from .engine_error import CampaignEngineError
from .runner import RunTask, error_result, run_task


def _distributed():
    try:
        return importlib.import_module("distributed")
    except ImportError:
        raise CampaignEngineError("--dask-scheduler needs Dask distributed, the optional 'cluster' extra: "
                                  "pip install -e '.[cluster]'") from None


# Dask settings for workers that run CPU-bound Python tasks. A worker's statistical profiler
# samples the task thread's stack every 10 ms and its event loop ticks every 20 ms; both take
# the GIL from the run. Measured on the 2-core VM (40 NF runs, LocalCluster of 2 processes):
# median run 0.82 s with Dask's defaults, 0.42 s with these (0.39 s in a plain process).
# For `dask worker` set them as environment variables (README, "Scale-out"); a LocalCluster
# takes them from `dask.config.set(QUIET_WORKER_CONFIG)`.
QUIET_WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "5s",
}


class DaskEngine:
    """Submits every task to the scheduler at ``address`` (e.g. ``tcp://10.0.0.5:8786``)."""

    name = "dask"

    def __init__(self, address: str, connect_timeout_s: float = 10.0):
        self.address, self.connect_timeout_s = address, connect_timeout_s
        self._workers = None

    def describe(self) -> str:
        n = f", {self._workers} worker(s)" if self._workers is not None else ""
        return f"the Dask scheduler at {self.address}{n}"

    def _client(self):
        distributed = _distributed()
        try:
            client = distributed.Client(self.address, timeout=f"{self.connect_timeout_s}s")
        except Exception as err:  # OSError / TimeoutError with Dask's words
            raise CampaignEngineError(f"cannot reach the Dask scheduler at {self.address}: {err}. Start one with "
                                      "'dask scheduler' and workers with 'dask worker tcp://HOST:8786'") from None
        self._workers = len(client.scheduler_info().get("workers", {}))
        return distributed, client

    def run(self, tasks: list[RunTask], on_result, stop: StopRequest) -> None:
        distributed, client = self._client()
        token = uuid.uuid4().hex[:8]
        try:
            pending = {client.submit(run_task, t, key=f"nfvs-{token}-{t.sample}-{t.controller}", pure=False): t
                       for t in tasks}
            while pending:
                try:
                    done, _ = distributed.wait(list(pending), timeout=0.5, return_when="FIRST_COMPLETED")
                except distributed.TimeoutError:
                    done = set()
                for future in done:
                    task = pending.pop(future)
                    if future.status == "finished":
                        on_result(future.result())
                    elif future.status != "cancelled":  # the task's worker died (KilledWorker) or similar
                        err = future.exception()
                        on_result(error_result(task, f"Dask: {type(err).__name__}: {err}", "dask"))
                if stop.requested:
                    finished = [f for f in pending if f.status == "finished"]
                    for future in finished:
                        on_result(future.result())
                    client.cancel([f for f in pending if f.status != "finished"])
                    return
        finally:
            client.close()


__all__ = ["CampaignEngineError", "DaskEngine", "QUIET_WORKER_CONFIG"]
