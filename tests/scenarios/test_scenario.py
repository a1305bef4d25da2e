import copy
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.yaml import yaml_dump_typed

from helpers import REPO
from nfvs_drake.scenarios import (
    ScenarioError,
    apply_overlay,
    builtin_scenarios,
    dump_scenario,
    get_scenario,
    load_scenario,
    overlay_from_assignment,
    transform_from_xyz_rpy,
    validate,
)
from nfvs_drake.scenarios.builtins import max_y_rotation_deg

SCENARIO_DIR = REPO / "examples" / "scenarios"
DATA_DIR = Path(__file__).resolve().parent / "data"


@pytest.mark.parametrize("name", ["task1", "task2", "task3", "task4",
                                  "iiwa_task1", "iiwa_task2", "iiwa_task3", "iiwa_task4",
                                  "rot160", "rot180", "general_large"])
def test_yaml_files_equal_the_builtins(name):
    """examples/scenarios/*.yaml are up to date (regenerate with `nfvs-drake scenarios`)."""
    loaded = load_scenario(SCENARIO_DIR / f"{name}.yaml")
    assert dump_scenario(loaded) == dump_scenario(builtin_scenarios()[name])
    # The files list only what differs from the schema's defaults.
    assert len(yaml_dump_typed(loaded)) > 2 * len(dump_scenario(loaded))


def test_a_file_that_lists_every_field_loads_to_the_same_scenario():
    """A file written with every field spelled out (yaml_dump_typed) loads to the scenario it
    was written from; a former controller name gets the name meant, in one line."""
    full = yaml_dump_typed(builtin_scenarios()["task4"])
    assert dump_scenario(load_scenario(full)) == dump_scenario(builtin_scenarios()["task4"])
    with pytest.raises(ScenarioError, match=r"controller must be one of .*; got 'hbvs'; did you mean '2.5d'\?$"):
        load_scenario(full.replace("controller: nf", "controller: hbvs"))


def test_overlays_change_only_the_fields_they_name():
    base = builtin_scenarios()["iiwa_task2"]
    s = apply_overlay(base, overlay_from_assignment("gains.k1: 2e5"))
    assert s.gains.k1 == 2e5 and base.gains.k1 == 1e4  # the base is not modified
    assert s.gains.K == base.gains.K and s.robot.kind == "iiwa" and s.speed_limits == base.speed_limits
    s = apply_overlay(s, "{goal_camera_pose: {translation: [0.6, 0.0, 0.45]}, robot: {packages: {a: /x}}}")
    np.testing.assert_allclose(s.X_WG().translation(), [0.6, 0.0, 0.45])
    np.testing.assert_allclose(s.X_WG().rotation().matrix(), base.X_WG().rotation().matrix())  # kept
    assert s.robot.packages == {"a": "/x"} and s.robot.control_period_s == base.robot.control_period_s
    assert overlay_from_assignment("gains.K_v: [1, 1, 2]") == "{gains: {K_v: [1, 1, 2]}}"
    with pytest.raises(ScenarioError, match="did you mean 'gains.kappa'"):
        overlay_from_assignment("gains.kapa: 3")
    with pytest.raises(ScenarioError, match="FIELD: VALUE"):
        overlay_from_assignment("gains.k1")
    with pytest.raises(ScenarioError, match="k1 must be positive"):
        apply_overlay(base, overlay_from_assignment("gains.k1: -1"))


def test_iiwa_tasks_are_the_free_flying_tasks_on_the_arm():
    s = builtin_scenarios()
    for i in range(1, 5):
        ff, arm = s[f"task{i}"], s[f"iiwa_task{i}"]
        assert arm.robot.kind == "iiwa" and ff.robot.kind == "free_flying"
        # Same image task: same goal and initial images, same planner gains.
        np.testing.assert_allclose(arm.goal_features(), ff.goal_features(), atol=1e-9)
        np.testing.assert_allclose(arm.initial_features(), ff.initial_features(), atol=1e-9)
        assert arm.gains.k1 == ff.gains.k1 and arm.gains.K == ff.gains.K
        assert arm.speed_limits.planner_limits() is not None and ff.speed_limits.planner_limits() is None


def test_tasks_follow_section5():
    s = {k: v for k, v in builtin_scenarios().items() if k in ("task1", "task2", "task3", "task4")}
    A = s["task1"].A()
    np.testing.assert_allclose(A, [[1267.5, 0, 257], [0, 1267.5, 253], [0, 0, 1]], atol=1e-9)
    assert [t.gains.k1 for t in s.values()] == [4e5, 1e4, 1e6, 2e5]
    assert [t.gains.k2 for t in s.values()] == [0.04, 0.0004, 0.04, 0.004]
    for t in s.values():
        assert t.gains.kappa == 8 and t.gains.K_v == [1, 1, 1] and t.gains.K_omega == [0.3, 0.3, 0.3]
        assert t.image_bounds.border_margin(t.goal_features()) > 100  # well inside 512×512
    X = {k: v.initial_camera_in_goal.GetDeterministicValue() for k, v in s.items()}
    # task 1: pure rotation ≥ 90° about the optical axis
    assert np.allclose(X["task1"].translation(), 0)
    aa = X["task1"].rotation().ToAngleAxis()
    assert aa.angle() >= np.radians(90) - 1e-9 and abs(abs(aa.axis()[2]) - 1) < 1e-12
    # task 2: translation along the optical axis, initial depth ≥ 1.5× goal depth
    assert np.allclose(X["task2"].rotation().matrix(), np.eye(3))
    assert np.allclose(X["task2"].translation()[:2], 0)
    P0 = s["task2"].points_in_camera(s["task2"].X_WC_initial())
    assert np.min(P0[:, 2]) >= 1.5 * 0.4 - 1e-9
    # task 3: pure rotation about camera y, as large as keeps ≥ 10 px margin
    b = s["task3"].image_bounds
    assert np.allclose(X["task3"].translation(), 0)
    assert b.border_margin(s["task3"].initial_features()) >= 10
    t3 = copy.deepcopy(s["task3"])
    bigger = max_y_rotation_deg(t3) + 0.1
    t3.initial_camera_in_goal = transform_from_xyz_rpy([0, 0, 0], [0, bigger, 0])
    assert b.border_margin(t3.initial_features()) < 10
    # task 4: translation and a rotation about an oblique axis
    aa4 = X["task4"].rotation().ToAngleAxis()
    assert np.linalg.norm(X["task4"].translation()) > 0.05 and np.min(np.abs(aa4.axis())) > 0.05


def test_unknown_field_is_a_clear_error(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("name: x\nduration: 3\n")
    with pytest.raises(ScenarioError, match="duration"):
        load_scenario(f)
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario(tmp_path / "missing.yaml")
    with pytest.raises(ScenarioError, match="unknown scenario"):
        get_scenario("task9")


def _modified(**changes):
    s = copy.deepcopy(builtin_scenarios()["task1"])
    for k, v in changes.items():
        obj = s
        *path, last = k.split("__")
        for p in path:
            obj = getattr(obj, p)
        setattr(obj, last, v)
    return s


@pytest.mark.parametrize("changes, match", [
    ({"target__points": [[-0.03, -0.03, 0], [0, 0, 0], [0.03, 0.03, 0], [-0.03, 0.03, 0]]}, "collinear"),
    ({"target__points": [[0, 0, 0], [0.05, 0, 0], [0.05, 0.05, 0]]}, "4 points"),
    ({"target__points": [[0, 0, 0], [0.05, 0, 0.01], [0.05, 0.05, 0], [0, 0.05, 0]]}, "plane"),
    ({"goal_camera_pose__translation": [0.0, 0.0, -0.4]}, "behind"),
    ({"goal_camera_pose__translation": [0.3, 0.0, 0.4]}, "outside image_bounds"),
    ({"gains__K": [1.0] * 7}, "8 positive"),
    ({"gains__k1": -1.0}, "k1"),
    ({"z1_hat_initial_m": 0.0}, "z1_hat"),
    ({"duration_s": 0.0}, "duration"),
    ({"target__kind": "apriltag_board", "target__board__quad_decimate": 0.5}, r"target.board.quad_decimate must be a number >= 1"),
    ({"target__kind": "apriltag_board", "target__board__quad_decimate": float("nan")}, "quad_decimate"),
])
def test_invalid_scenarios_are_rejected_with_a_reason(changes, match):
    with pytest.raises(ScenarioError, match=match):
        validate(_modified(**changes))


def test_a_section_given_by_its_kind_alone_is_shorthand(tmp_path):
    """``robot: iiwa`` (the iiwa page's first line) means ``robot: {kind: iiwa}``, in a file,
    an overlay and a --set; an unknown kind is still refused by name."""
    from nfvs_drake.scenarios import ScenarioError, apply_overlay, get_scenario, load_scenario

    on_arm = apply_overlay(get_scenario("task1"), "robot: iiwa")
    assert str(on_arm.robot.kind) == "iiwa" and on_arm.gains == get_scenario("task1").gains
    assert on_arm.robot.model_url == get_scenario("iiwa_task1").robot.model_url
    path = tmp_path / "arm.yaml"
    path.write_text(dump_scenario(get_scenario("task1")).replace("name: task1", "name: arm") + "robot: iiwa\n")
    assert str(load_scenario(path).robot.kind) == "iiwa" and load_scenario(path).name == "arm"
    with pytest.raises(ScenarioError, match="robot.kind must be one of free_flying, iiwa; got 'ufo'"):
        apply_overlay(get_scenario("task1"), "robot: ufo")
