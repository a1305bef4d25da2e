"""One campaign run, as a worker executes it: a sample's scenario YAML and a controller in,
the outcome cells of results.csv and the timing cells out. Never raises: an exception or
a non-finite result becomes a row with status ``error`` and its message."""

from __future__ import annotations

import dataclasses
import math
import os
import socket
import time
import traceback

from ..core.kernels import warm_up
from ..runs.simulation import run
from ..runs.status import RunStatus
from ..scenarios import load_scenario


@dataclasses.dataclass(frozen=True)
class RunTask:
    """What a worker needs (small and picklable, for a process pool or a Dask cluster)."""

    sample: int
    controller: str
    scenario_yaml: str


def _number(metrics: dict, key: str):
    value = metrics.get(key)
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def outcome_cells(metrics: dict, status: str, message: str) -> dict:
    """The outcome columns of results.csv from a run's metrics."""
    return {
        "status": status, "success": status == RunStatus.CONVERGED,
        "t_conv_s": _number(metrics, "time_to_converge_s"),
        "final_error_px": _number(metrics, "final_feature_error_px"),
        "min_margin_px": _number(metrics, "min_border_margin_px"),
        "max_retreat_m": _number(metrics, "max_camera_retreat_m"),
        "max_goal_distance_m": _number(metrics, "max_goal_distance_m"),
        "peak_v_mps": _number(metrics, "peak_camera_linear_speed_mps"),
        "peak_omega_radps": _number(metrics, "peak_camera_angular_speed_radps"),
        **replan_cells(metrics),
        "message": message,
    }


def replan_cells(metrics: dict) -> dict:
    """``replans``: the run's re-plans (logged branch switches; 0 for the baselines, which
    track no branch); ``replans_after_t_conv``: those after the convergence time (empty when
    the run did not converge). Empty when the run ended before reporting metrics."""
    if "branch_switches" not in metrics:
        return {"replans": None, "replans_after_t_conv": None}
    times = [float(e["time_s"]) for e in metrics["branch_switches"]]
    t_conv = _number(metrics, "time_to_converge_s")
    return {"replans": len(times),
            "replans_after_t_conv": None if t_conv is None else sum(t > t_conv for t in times)}


def error_result(task: RunTask, message: str, worker: str) -> dict:
    """The result of a task that did not run to an ending (its row has status ``error``)."""
    return {"sample": task.sample, "controller": task.controller,
            "outcome": outcome_cells({}, RunStatus.ERROR.value, message),
            "timing": {"sample": task.sample, "controller": task.controller, "wall_s": None, "worker": worker}}


def run_task(task: RunTask) -> dict:
    """Run ``task``: {"sample", "controller", "outcome": {...}, "timing": {...}}."""
    warm_up()  # a worker's first task loads (or compiles) the kernels before its clock starts
    t0 = time.perf_counter()
    timing = {"sample": task.sample, "controller": task.controller, "worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        s = load_scenario(task.scenario_yaml)
        s.controller = task.controller  # checked with the rest by run(): an invalid one raises ScenarioError
        result = run(s, progress=False, catch_signals=False)
        m = result.metrics
        status, message = result.status.value, result.message
        outcome = outcome_cells(m, status, message)  # the status is run()'s (runs/status.py), never re-labelled
        timing.update(sim_time_s=m.get("sim_time_s"), integrator_steps=m.get("integrator_steps"),
                      derivative_evaluations=m.get("derivative_evaluations"))
    except Exception as err:  # a failing sample never stops the campaign
        where = traceback.extract_tb(err.__traceback__)[-1] if err.__traceback__ else None
        at = f" ({os.path.basename(where.filename)}:{where.lineno})" if where else ""
        outcome = outcome_cells({}, RunStatus.ERROR.value, f"{type(err).__name__}: {err}{at}")
    timing["wall_s"] = time.perf_counter() - t0
    return {"sample": task.sample, "controller": task.controller, "outcome": outcome, "timing": timing}


__all__ = ["RunTask", "error_result", "outcome_cells", "run_task"]
