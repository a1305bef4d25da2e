"""The manual's build is a check that can fail: ``mkdocs build --strict`` (as ``.ci/run``
runs it, without ``--quiet``, which would hide the warnings ``--strict`` counts) passes on
the manual as it is and fails, naming the target, when a page links to a file that does not
exist. CI and the README's test command gate on every phase (no ``|| echo``)."""

import os
import shutil
import subprocess
import sys

import pytest

from helpers import REPO

mkdocs = pytest.importorskip("mkdocs", reason="the docs extra is not installed: pip install -e '.[docs]'")


def _site_copy(tmp_path):
    """The manual's sources in ``tmp_path`` (the pages, the config, the changelog they include,
    and the figures the hook publishes)."""
    for name in ("mkdocs.yml", "CHANGELOG.md", "README.md"):
        shutil.copy(REPO / name, tmp_path / name)
    for folder in ("docs", "examples/figures", "diagrams"):
        shutil.copytree(REPO / folder, tmp_path / folder, ignore=shutil.ignore_patterns("*.dot", "__pycache__"))
    return tmp_path


def _build(root):
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    return subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(root / "site")],
                          cwd=root, capture_output=True, text=True, env=env, timeout=300)


def test_the_manual_builds_strictly_and_a_broken_link_fails_the_build(tmp_path):
    root = _site_copy(tmp_path)
    good = _build(root)
    assert good.returncode == 0, good.stdout + good.stderr
    page = root / "docs" / "troubleshooting.md"
    page.write_text(page.read_text() + "\nSee [the missing page](no-such-page.md).\n")
    bad = _build(root)
    assert bad.returncode != 0
    assert "no-such-page.md" in bad.stdout + bad.stderr


def test_ci_and_the_readme_gate_on_every_phase():
    ci = (REPO / ".ci" / "run").read_text()
    readme = (REPO / "README.md").read_text()
    assert "mkdocs build --strict" in ci and "--quiet" not in ci
    command = next(line for line in readme.splitlines() if line.startswith("pip install -e '.[test,cluster]'"))
    assert "|| echo" not in command and "||" not in command
    assert command in ci  # CI runs the README's command as written
