import numpy as np
import pytest

from nfvs_drake.core.camera_model import intrinsic_matrix, project_points
from nfvs_drake.core.rotations import rotation_from_axis_angle
from nfvs_drake.runs import run
from nfvs_drake.scenarios import get_scenario


@pytest.fixture
def A():
    return intrinsic_matrix()


def random_rotation(rng, scale=1.0):
    return rotation_from_axis_angle(rng.normal(size=3) * scale)


class PlanarTarget:
    """Ground-truth geometry: a 4-point planar target seen from a goal camera."""

    def __init__(self, rng, A, tilt=0.3):
        self.A = A
        pts = np.array([[-0.05, -0.045, 0], [0.055, -0.04, 0], [0.05, 0.05, 0], [-0.04, 0.055, 0]])
        pts[:, :2] += rng.normal(size=(4, 2)) * 0.005
        self.R_goal = rotation_from_axis_angle(rng.normal(size=3) * tilt)
        self.points_goal = pts @ self.R_goal.T + np.array([0.0, 0.0, 0.5])  # m̄_i* (goal frame)
        n = self.R_goal @ np.array([0.0, 0.0, 1.0])
        if n @ self.points_goal[0] < 0:
            n = -n
        self.n_star = n
        self.d_star = float(n @ self.points_goal[0])
        self.goal_pixels = project_points(A, self.points_goal)

    def view(self, R, x_f):
        """Current-frame points m̄_i = x_f + R m̄_i* (eq. 1) and their pixels."""
        P = self.points_goal @ R.T + x_f
        return P, (project_points(self.A, P) if np.all(P[:, 2] > 0) else None)


def random_views(A, n, seed, rotation_scale=0.25):
    """n random (target, R, x_f, m̄_i, pixels) with every point at least 0.1 m in front."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        tgt = PlanarTarget(rng, A)
        R = random_rotation(rng, rotation_scale)
        x_f = rng.normal(size=3) * np.array([0.05, 0.05, 0.15])
        P, p = tgt.view(R, x_f)
        if p is None or np.any(P[:, 2] < 0.1):
            continue
        out.append((tgt, R, x_f, P, p))
    return out


IIWA_TASKS = ["iiwa_task1", "iiwa_task2", "iiwa_task3", "iiwa_task4"]


@pytest.fixture(scope="session")
def iiwa_ideal_results():
    """The four iiwa tasks with the ideal camera, run once per test session."""
    return {name: run(get_scenario(name), progress=False) for name in IIWA_TASKS}


# ---------------------------------------------------------------------------------------
# The suite writes only under pytest's tmp_path: hypothesis keeps no example database in
# the checkout, and a session check fails if any test left a file in the repository.
# ---------------------------------------------------------------------------------------
import os  # noqa: E402
from pathlib import Path  # noqa: E402

from hypothesis import settings  # noqa: E402

# 500 examples per property test by default; NFVS_HYPOTHESIS_EXAMPLES=5000 for a longer hunt.
settings.register_profile("nfvs", database=None, deadline=None,
                          max_examples=int(os.environ.get("NFVS_HYPOTHESIS_EXAMPLES", "500")))
settings.load_profile("nfvs")

REPO = Path(__file__).resolve().parents[1]
_SKIP_DIRS = {".git", ".venv", "__pycache__", ".pytest_cache", ".hypothesis"}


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
