"""System tests: the paper's four tasks on the free-flying camera (section 5)."""

import copy

import numpy as np
import pytest

from nfvs_drake.runs import run
from nfvs_drake.scenarios import builtin_scenarios


@pytest.fixture(scope="module")
def results():
    return {name: run(builtin_scenarios()[name], progress=False) for name in ["task1", "task2", "task3", "task4"]}


@pytest.mark.parametrize("name", ["task1", "task2", "task3", "task4"])
def test_task_converges_as_required(results, name):
    m = results[name].metrics
    assert m["status"] == "converged", m["message"]
    assert m["features_always_in_fov"] is True
    assert m["final_feature_error_px"] < 0.5
    assert m["final_rotation_error_rad"] < 1e-3
    assert m["final_translation_error_m"] < 1e-3
    assert m["V1_max_increase"] <= 1e-4
    assert m["V2_max_increase"] <= 1e-4
    assert m["time_to_converge_s"] is not None


@pytest.mark.parametrize("name", ["task1", "task2", "task3", "task4"])
def test_lyapunov_functions_non_increasing_along_the_run(results, name):
    from nfvs_drake.core.tracking_law import lyapunov_v2

    r = results[name]
    s = r.scenario
    V1 = r.logs["phi"][:, 0]
    V2 = lyapunov_v2(r.logs["e_omega"], r.logs["e_v"], s.z1_star_true_m(), r.logs["z1_hat"][:, 0], s.gains.k2)
    assert V1[-1] < 1e-6 * V1[0]
    assert np.all(np.diff(V2) <= 1e-4 * V2[0])
    assert V2[-1] <= V2[0]


def test_actual_image_path_stays_close_to_the_planned_one(results):
    r = results["task4"]
    dev = np.max(np.abs(r.logs["features"] - r.logs["desired_features"]))
    assert dev < 20.0  # px, bounded by eq. (54)


def test_a_feature_leaving_the_image_ends_the_run_cleanly():
    """A grossly wrong depth estimate (ẑ1*(0) = 5 m vs 0.4 m) drives a point out of the image."""
    s = copy.deepcopy(builtin_scenarios()["task4"])
    s.z1_hat_initial_m = 5.0
    s.duration_s = 3.0
    r = run(s, progress=False)
    assert r.status == "features_left_fov"
    assert r.metrics["features_always_in_fov"] is False
    assert r.metrics["fov_event"]["points"]
    assert r.metrics["sim_time_s"] < 3.0
    assert all(np.all(np.isfinite(v)) for v in r.logs.values())
