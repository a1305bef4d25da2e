"""The README's Python snippets run as written (in order, sharing one namespace)."""

import re

from helpers import REPO

README = REPO / "README.md"


def test_readme_python_snippets_run_as_written(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) >= 3
    monkeypatch.chdir(tmp_path)  # anything a snippet writes lands in the test's folder
    namespace = {}
    for i, code in enumerate(blocks):
        exec(compile(code, f"README.md python block {i + 1}", "exec"), namespace)
    # What the snippets promise: the run reached the goal and the handles are there.
    features = namespace["features"]
    goal = namespace["get_scenario"]("task1").goal_features()
    assert abs(features.data()[:, -1] - goal).max() < 1.0
    assert namespace["q0"].shape == (7,) and namespace["image"].width() == 512
    assert abs(namespace["realised"] - [0.02, 0, 0, 0, 0, 0.1]).max() < 1e-3
