"""Property-based tests (hypothesis): valid scenario YAML mutated at random — wrong types,
signs, NaN/inf, missing and extra fields, misspellings, degenerate target points — either
loads to a scenario whose numbers are all finite, or raises ScenarioError with a message
that starts with the field it is about. Never any other exception. Likewise random
command-line flags of ``nfvs-drake run`` (with ``--dry-run``): exit 0 or 2, no traceback.
"""

import contextlib
import copy
import io
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from pydrake.common.yaml import yaml_dump, yaml_dump_typed, yaml_load

from nfvs_drake.cli import main
from nfvs_drake.scenarios import ScenarioError, get_scenario, load_scenario

BASES = {name: yaml_load(data=yaml_dump_typed(get_scenario(name))) for name in ("task4", "iiwa_task1", "rot160")}
TOP_FIELDS = set(BASES["task4"])
PREFIX = re.compile(r"^(invalid (overlay|scenario text|scenario file \S+): |scenario '[^']*': )")


def _paths(node, path=()):
    """Every path (tuple of keys / list indices) to a section or value of the YAML tree."""
    yield path
    if isinstance(node, dict):
        for k, v in node.items():
            if k != "_tag":
                yield from _paths(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, path + (i,))


PATHS = sorted({p for base in BASES.values() for p in _paths(base) if p}, key=str)

values = st.one_of(
    st.none(), st.booleans(), st.integers(-10 ** 9, 10 ** 9), st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -1.0, 1e-300, 1e300, -0.0, math.nan, math.inf, -math.inf]),
    st.text(max_size=8), st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
    st.lists(st.lists(st.floats(-1, 1), max_size=3), max_size=5),
    st.dictionaries(st.text(min_size=1, max_size=6), st.integers(), max_size=2))
mutation = st.tuples(st.sampled_from(["replace", "replace", "scale", "delete", "extra", "misspell", "points"]),
                     st.sampled_from(PATHS), values, st.floats(-1e3, 1e3), st.integers(0, 3))


def _parent(tree, path):
    node = tree
    for key in path[:-1]:
        if isinstance(node, dict) and key in node or isinstance(node, list) and isinstance(key, int) and key < len(node):
            node = node[key]
        else:
            return None
    last = path[-1]
    ok = isinstance(node, dict) and last in node or isinstance(node, list) and isinstance(last, int) and last < len(node)
    return node if ok else None


def _mutate(tree, kind, path, value, factor, index):
    if kind == "points":
        pts = copy.deepcopy(BASES["task4"]["target"]["points"])
        if not isinstance(tree.get("target"), dict):
            tree["target"] = {}
        if index == 0:  # three collinear points
            tree["target"]["points"] = [[-0.04, 0.0, 0.0], [0.0, 0.0, 0.0], [0.04, 0.0, 0.0], [0.0, 0.04, 0.0]]
        elif index == 1:  # two points the same
            tree["target"]["points"] = [list(pts[0]), list(pts[0])] + [list(p) for p in pts[2:]]
        elif index == 2:  # off the plane
            tree["target"]["points"] = [[p[0], p[1], 0.01 * factor] for p in pts]
        else:  # all on one spot
            tree["target"]["points"] = [[0.0, 0.0, 0.0]] * 4
        return
    parent = _parent(tree, path)
    if parent is None:
        return
    key = path[-1]
    if kind == "replace":
        parent[key] = value
    elif kind == "scale":
        if isinstance(parent[key], (int, float)) and not isinstance(parent[key], bool):
            parent[key] = parent[key] * factor
    elif kind == "delete" and isinstance(parent, dict):
        del parent[key]
    elif kind == "extra" and isinstance(parent, dict):
        parent[f"{key}_extra" if index else "unexpected"] = value
    elif kind == "misspell" and isinstance(parent, dict) and isinstance(key, str) and len(key) > 2:
        parent[key[:index] + key[index + 1:]] = parent.pop(key)


def _names_a_field(message: str) -> bool:
    text = PREFIX.sub("", message)
    if text.startswith("the scenario has no field"):
        return True
    head = re.split(r"[ .:\[]", text, maxsplit=1)[0]
    return head in TOP_FIELDS


@settings(suppress_health_check=[HealthCheck.too_slow])  # 500 examples: the profile in conftest.py
@given(st.sampled_from(sorted(BASES)), st.lists(mutation, min_size=1, max_size=3))
def test_mutated_scenario_yaml_loads_or_names_the_field(base, mutations):
    tree = copy.deepcopy(BASES[base])
    for m in mutations:
        _mutate(tree, *m)
    text = yaml_dump(tree)
    try:
        s = load_scenario(text)
    except ScenarioError as err:
        event("rejected")
        assert _names_a_field(str(err)), f"message does not lead with a field: {err}\n--- YAML:\n{text}"
        return
    event("loaded")
    # Loaded: nothing non-finite slipped through.
    assert np.all(np.isfinite(s.goal_features())) and np.all(np.isfinite(s.initial_features()))
    assert math.isfinite(s.duration_s) and s.duration_s > 0
    assert all(math.isfinite(v) and v > 0 for v in [s.gains.k1, s.gains.k2, s.gains.kappa, *s.gains.K])


flag_values = st.one_of(st.sampled_from(["0", "-5", "nan", "inf", "1e9", "0.05", "abc", "", "ideal", "rendered",
                                         "iiwa", "free_flying", "nf", "ibvs", "hbvs", "2.5d", "/nonexistent.sdf",
                                         "gains.k1: 2e5", "gains.kapa: 1", "gains: 5", "x", "duration_s: .inf",
                                         "camera.width: 512.5", "a=b", "=", "k1 fast"]),
                        st.text(max_size=10).filter(lambda s: not s.startswith("-")))
flags = st.lists(st.tuples(st.sampled_from(["--duration", "--robot", "--camera", "--controller", "--set",
                                            "--set-file", "--robot-model", "--robot-package", "--video-fps"]),
                           flag_values), max_size=4)


@settings(suppress_health_check=[HealthCheck.too_slow])  # 500 examples: the profile in conftest.py
@given(st.sampled_from(["task1", "task4", "iiwa_task1", "nonexistent", "missing.yaml"]), flags)
def test_random_run_flags_exit_0_or_2_without_traceback(scenario, flag_list):
    argv = ["run", scenario, "--dry-run"] + [x for pair in flag_list for x in pair]
    out_buf, err_buf = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out_buf), contextlib.redirect_stderr(err_buf):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse's errors
            code = exc.code
    out, err = out_buf.getvalue(), err_buf.getvalue()
    assert code in (0, 2), (argv, err)
    assert "Traceback" not in out + err
    if code == 2:  # the error in at most three lines (deprecation notes aside)
        lines = [line for line in err.strip().splitlines() if not line.startswith("note:")]
        assert lines and len(lines) <= 3, err


def test_the_fuzzed_bases_are_valid():
    for text in map(yaml_dump, BASES.values()):
        load_scenario(text)
    with pytest.raises(ScenarioError, match="^invalid scenario text: gains.k1: expected a number"):
        load_scenario("{gains: {k1: fast}}")
