"""Every shell command of README.md and docs/ is run or parsed (tests/docs/doc_commands.py
says which and why): a ``run`` command runs here, in a scratch folder, as written or
shortened (the test adds ``--duration``, ``--samples``, or a smaller ``--scenarios`` /
``--tasks`` list where the documented command is a long run) and must succeed; a
``synopsis`` or ``parse`` command is checked against what it names — the CLI's parser, an
example script's own flags, the extras and markers in pyproject.toml, the paths on disk."""

from __future__ import annotations

import collections
import contextlib
import importlib
import io
import re
import runpy
import shlex
import subprocess
import sys
from importlib import metadata

import pytest
from docs.doc_commands import PLACEHOLDERS, DocCommand, doc_commands

from helpers import DOCS, EXAMPLES, REPO
from nfvs_drake.cli import build_parser, main
from nfvs_drake.cli.manual_tables import TABLES
from nfvs_drake.cli.reference import subcommands

COMMANDS = doc_commands()
EXTRAS = set(metadata.metadata("nfvs-drake").get_all("Provides-Extra") or [])


def _unique(kind: str) -> list[DocCommand]:
    """The commands of one kind, each once (the same command with another --out counts once)."""
    seen = {}
    for c in COMMANDS:
        if c.kind == kind:
            seen.setdefault(re.sub(r" --out \S+", "", c.text), c)
    return list(seen.values())


# How a long documented command is shortened here (the rest run as written).
SHORTER = [
    (r"^nfvs-drake run (iiwa_\S+|.*--camera rendered)", ["--duration", "1.0"]),
    (r"^nfvs-drake montecarlo .*noise_sweep", ["--samples", "1"]),
    (r"^nfvs-drake montecarlo ", ["--samples", "2"]),
    (r"^nfvs-drake compare", ["--scenarios", "task2", "--controllers", "nf", "ibvs"]),
    (r"^python examples/reproduce_iiwa\.py", ["--tasks", "iiwa_task2", "--no-rendered"]),
    (r"^python examples/tilted_board_batch\.py", ["--tilts", "20", "--samples", "1"]),
]


def shortened(text: str) -> tuple[list[str], bool]:
    """The argv this test runs for a documented command, and whether it was shortened."""
    argv = shlex.split(text)
    for pattern, extra in SHORTER:
        if re.search(pattern, text):
            return argv + extra, True
    return argv, False


def _filled(text: str) -> list[str]:
    """A synopsis as argv: optional brackets opened, ellipses dropped, placeholders filled."""
    text = text.replace("[", " ").replace("]", " ").replace("…", " ").replace("...", " ")
    text = re.sub(r"\bout/x/scenario\.yaml\b", "examples/scenarios/task1.yaml", text)
    words = []
    for w in shlex.split(text):
        words.append(PLACEHOLDERS.get(w, w))
    return words


def _script_help(script: str) -> str:
    """What ``python examples/X.py --help`` prints (run in this process)."""
    out = io.StringIO()
    argv = sys.argv
    sys.argv = [script, "--help"]
    try:
        with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as stop:
            runpy.run_path(str(REPO / script), run_name="__main__")
        assert stop.value.code == 0
    finally:
        sys.argv = argv
    return out.getvalue()


def _module_help(module: str) -> str:
    """What ``python -m MODULE --help`` prints (run in this process)."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit):
        importlib.import_module(module).main(["--help"])
    return out.getvalue()


def _check_flags_exist(argv: list[str], where: str) -> None:
    """The argv's flags exist: the CLI's parser accepts it, or the example script's --help
    lists each flag."""
    if argv[0] == "nfvs-drake":
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                build_parser().parse_args(argv[1:])
        except SystemExit as stop:
            assert stop.code == 0 and "--help" in argv, f"{where}: the CLI refuses {argv}"
        return
    if argv[:3] == ["python", "-m", "nfvs_drake.cli.manual_tables"]:
        for word in argv[3:]:
            assert word.startswith("--") and word in _module_help(argv[2]) or word in TABLES, f"{where}: {word}?"
        return
    if argv[0] == "python" and argv[1].startswith("examples/"):
        assert (REPO / argv[1]).is_file(), f"{where}: no such script {argv[1]}"
        flags = [w for w in argv[2:] if w.startswith("--")]
        if flags:  # a script without flags is not run just to list them
            text = _script_help(argv[1])
            for flag in flags:
                assert re.search(rf"(?<![\w-]){re.escape(flag)}(?![\w-])", text), f"{where}: {argv[1]} has no {flag}"
        return
    raise AssertionError(f"{where}: no rule to check {argv}")


def _extras(text: str) -> list[str]:
    found = re.search(r"\.\[([a-z,]+)\]", text)
    return found.group(1).split(",") if found else []


def _check_environment_command(c: DocCommand, config) -> None:
    argv = c.argv
    words = [w for w in argv if not re.match(r"^[A-Z_]+=", w)]
    program = words[0]
    if program == "pip":
        for extra in _extras(c.text):
            assert extra in EXTRAS, f"{c}: no extra '{extra}' in pyproject.toml"
    elif program == "pytest":
        markers = " ".join(config.getini("markers"))
        for i, w in enumerate(words[1:], start=1):
            if w == "-m":
                assert words[i + 1] in markers, f"{c}: marker {words[i + 1]} not registered"
            elif not w.startswith("-") and words[i - 1] not in ("-m", "-n"):
                assert (REPO / w).exists(), f"{c}: {w} does not exist"
            elif w == "--nbmake":
                assert "--nbmake" in config.getini("addopts")
        for env in (w.split("=")[0] for w in argv if re.match(r"^[A-Z_]+=", w)):
            assert env in (REPO / "tests" / "conftest.py").read_text(), f"{c}: the suite does not read {env}"
    elif program == "mkdocs":
        assert (REPO / "mkdocs.yml").is_file() and "--strict" in words
    elif program == "dask":
        requires = metadata.requires("nfvs-drake") or []
        assert any(r.startswith("distributed") and "cluster" in r for r in requires), f"{c}: Dask is not in 'cluster'"
    elif program in ("python3.11", ".", "ip"):
        pass  # creating a venv, activating it, routing multicast as root: nothing of ours to check
    else:
        raise AssertionError(f"{c}: no rule to check it")


def test_the_manual_shows_commands_of_every_kind(capsys):
    counts = collections.Counter(c.kind for c in COMMANDS)
    with capsys.disabled():
        print(f"\ndocumented shell commands: {dict(counts)} ({len(_unique('run'))} distinct run here)")
    assert counts["run"] >= 15 and counts["synopsis"] >= 8 and counts["parse"] >= 30
    texts = [c.text for c in COMMANDS]
    for documented in ("nfvs-drake run task4 --out out/task4", "nfvs-drake list",
                       "nfvs-drake run iiwa_task4 --hardware --arm --truth out/sim"):
        assert documented in texts  # the extraction sees the README's commands


@pytest.mark.parametrize("c", _unique("run"), ids=str)
def test_documented_command_runs(c, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "examples").symlink_to(EXAMPLES)
    page = (REPO / c.page).read_text()
    for name in re.findall(r"(?<![\w/])(\w+\.yaml)\b", c.text):  # a file the page itself shows
        if not (tmp_path / name).exists():
            blocks = re.findall(r"```yaml\n(.*?)```", page, flags=re.S)
            assert blocks, f"{c}: {name} is neither in the repository nor shown on {c.page}"
            (tmp_path / name).write_text(blocks[0])
    argv, short = shortened(c.text)
    if argv[0] == "nfvs-drake":
        try:
            code = main(argv[1:])
        except SystemExit as stop:  # --help
            code = stop.code
        assert code in ((0, 1) if short else (0,)), f"{c}: exit code {code}\n{capsys.readouterr().err}"
        if argv[1] == "run" and "--dry-run" not in argv:
            assert list(tmp_path.glob("out/*/metrics.json")), f"{c}: no metrics.json written"
    elif argv[:2] == ["python", "-m"]:  # a module's own entry point, in its own process as written
        done = subprocess.run([sys.executable, *argv[1:]], capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, f"{c}: exit code {done.returncode}\n{done.stderr}"
        pages = {"nfvs_drake.scenarios.field_reference": "scenario-fields.md", "nfvs_drake.cli.reference": "cli.md"}
        if argv[2] in pages:
            assert done.stdout == (DOCS / pages[argv[2]]).read_text()
    elif argv[0] == "python":
        monkeypatch.setattr(sys, "argv", argv[1:])
        try:
            runpy.run_path(str(REPO / argv[1]), run_name="__main__")
        except SystemExit as stop:
            assert stop.code in (0, None), f"{c}: exit code {stop.code}"
    else:
        raise AssertionError(f"{c}: no rule to run it")


@pytest.mark.parametrize("c", _unique("synopsis"), ids=str)
def test_documented_synopsis_parses(c):
    _check_flags_exist(_filled(c.text), str(c))


@pytest.mark.parametrize("c", _unique("parse"), ids=str)
def test_documented_command_that_is_not_run_is_valid(c, pytestconfig):
    argv = c.argv
    if argv[0] in ("nfvs-drake", "python") and not argv[0:3] == ["python", "-m", "venv"]:
        if c.reason.startswith("a command named in prose"):
            assert argv[1] in subcommands(), f"{c}: no command {argv[1]}"
        else:
            _check_flags_exist(_filled(c.text), str(c))
    else:
        _check_environment_command(c, pytestconfig)
