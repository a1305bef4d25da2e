"""Fixtures shared by the whole suite, the hypothesis profiles and the check that the suite
writes nothing into the checkout. Plain helpers are in helpers.py."""

import os

import pytest
from hypothesis import settings

from helpers import IIWA_TASKS, REPO
from nfvs_drake.core.camera_model import intrinsic_matrix
from nfvs_drake.runs import run
from nfvs_drake.scenarios import get_scenario

# Hypothesis: no example database in the checkout. By default ("ci", what `pytest` and CI run)
# the search is derandomised — the same examples on every machine and every run, so a
# submission never fails on a case found by chance. NFVS_HYPOTHESIS_EXAMPLES=N runs a random
# hunt of N examples per property (profile "hunt"); what it finds becomes an explicit
# @example(...) of the property test it failed, so that the derandomised run keeps it.
settings.register_profile("ci", database=None, deadline=None, derandomize=True, max_examples=500,
                          print_blob=True)
settings.register_profile("hunt", database=None, deadline=None, derandomize=False, print_blob=True,
                          max_examples=int(os.environ.get("NFVS_HYPOTHESIS_EXAMPLES") or 500))
settings.load_profile("hunt" if os.environ.get("NFVS_HYPOTHESIS_EXAMPLES") else "ci")


def pytest_collection_modifyitems(config, items):
    """``realtime`` tests (two processes at real time) run only when asked for with
    ``-m realtime`` — the second phase of the README's test command, alone on the machine."""
    if "realtime" in (config.option.markexpr or ""):
        return
    skip = pytest.mark.skip(reason="real-time two-process test: it runs alone in the second phase of the test "
                                   "command (`pytest -m realtime -n 0`)")
    for item in items:
        if "realtime" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def A():
    return intrinsic_matrix()


@pytest.fixture(scope="session")
def iiwa_ideal_results():
    """The four iiwa tasks with the ideal camera, run once per test session."""
    return {name: run(get_scenario(name), progress=False) for name in IIWA_TASKS}


# The suite writes only under pytest's tmp_path: a session check fails if any test left a
# file in the repository.
_SKIP_DIRS = {".git", ".venv", "__pycache__", ".pytest_cache", ".hypothesis", "site", ".ruff_cache"}


def _repo_files() -> dict[str, float]:
    files = {}
    for path in REPO.rglob("*"):
        rel = path.relative_to(REPO)
        if any(part in _SKIP_DIRS or part.endswith(".egg-info") for part in rel.parts) or not path.is_file():
            continue
        files[str(rel)] = path.stat().st_mtime
    return files


@pytest.fixture(scope="session", autouse=True)
def checkout_stays_clean():
    before = _repo_files()
    dirs_before = {str(p.relative_to(REPO)) for p in REPO.iterdir()}
    yield
    after = _repo_files()
    changed = sorted(k for k, m in after.items() if k not in before or before[k] != m)
    new_dirs = sorted({str(p.relative_to(REPO)) for p in REPO.iterdir()} - dirs_before - _SKIP_DIRS)
    assert not changed and not new_dirs, f"tests wrote into the checkout (use tmp_path): {changed + new_dirs}"
