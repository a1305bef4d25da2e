"""The manual is executable and up to date: the Python snippets of the README and of every
page in docs/ run as written (each file in order, sharing one namespace), the scenario-field
page matches the schema, the exit codes are documented, and the tutorial notebook is kept
with its outputs cleared (pytest --nbmake executes it)."""

import json
import re

import pytest

from helpers import DOCS, EXAMPLES, REPO
from nfvs_drake.cli import exit_codes, main
from nfvs_drake.scenarios.field_reference import field_reference_markdown

PAGES = [REPO / "README.md", *sorted(DOCS.glob("*.md"))]


def _python_blocks(path):
    return re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.S)


def test_the_manual_has_python_snippets_where_expected():
    counts = {p.name: len(_python_blocks(p)) for p in PAGES}
    assert counts["getting-started.md"] >= 3 and counts["scenarios.md"] >= 1


@pytest.mark.parametrize("page", [p for p in PAGES if _python_blocks(p)], ids=lambda p: p.name)
def test_python_snippets_run_as_written(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # anything a snippet writes lands in the test's folder
    namespace = {}
    for i, code in enumerate(_python_blocks(page)):
        exec(compile(code, f"{page.name} python block {i + 1}", "exec"), namespace)
    if page.name == "getting-started.md":  # what the snippets promise: the goal reached, the handles there
        features = namespace["features"]
        goal = namespace["get_scenario"]("task1").goal_features()
        assert abs(features.data()[:, -1] - goal).max() < 1.0
        assert namespace["q0"].shape == (7,) and namespace["image"].width() == 512
        assert abs(namespace["realised"] - [0.02, 0, 0, 0, 0, 0.1]).max() < 1e-3


def test_the_scenario_field_page_matches_the_schema():
    page = (DOCS / "scenario-fields.md").read_text()
    assert page == field_reference_markdown(), (
        "docs/scenario-fields.md is stale: python -m nfvs_drake.scenarios.field_reference > docs/scenario-fields.md")
    for name in ("gains.kappa", "camera.pixel_noise_px", "robot.camera_mount", "speed_limits.twist_v_max_mps",
                 "workspace_max_distance_m"):
        assert f"| `{name}` |" in page


def test_exit_codes_are_documented_in_help_and_the_manual(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--help"])
    assert stop.value.code == 0
    out = capsys.readouterr().out
    page = (DOCS / "troubleshooting.md").read_text()
    for value in (exit_codes.CONVERGED, exit_codes.NOT_CONVERGED, exit_codes.BAD_INPUT, exit_codes.HARDWARE_TIMEOUT,
                  exit_codes.HARDWARE_FEATURES_LOST, exit_codes.INTERRUPTED):
        assert f"\n  {value}" in out
        assert f"| {value} |" in page


def test_the_readme_is_short_and_starts_with_the_two_quick_start_commands():
    text = (REPO / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    commands = re.findall(r"```bash\n(.*?)```", text, flags=re.S)
    assert commands[0].strip() == ("python3.11 -m venv .venv && . .venv/bin/activate && pip install -e . && "
                                   "nfvs-drake run task4 --out out/task4")
    assert commands[1].strip() == "pip install -e '.[test,cluster]' && pytest && pytest -m realtime -n 0"


def test_the_tutorial_notebook_is_kept_without_outputs():
    nb = json.loads((EXAMPLES / "notebooks" / "tutorial.ipynb").read_text())
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert len(code) >= 5
    for cell in code:
        assert cell.get("outputs") == [] and cell.get("execution_count") is None, "clear the notebook's outputs"
