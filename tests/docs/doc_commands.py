"""The shell commands the manual shows (README.md and docs/*.md), and what the suite does
with each. A command is a line of a ```bash block (continuations joined, the trailing
comment dropped, ``&&`` chains split, a trailing ``&`` dropped) or an inline code span that
starts with a program a reader would type (``nfvs-drake``, ``python examples/...``,
``pip``, ``pytest``, ``mkdocs``, ``dask``, ``ip``, an ``ENV=value`` prefix).

Every command gets one **kind**:

- ``run``: executed by tests/docs/test_doc_commands.py, in a scratch folder, shortened
  (``--duration``, ``--samples``, ``--scenarios``) where the whole command is a long run;
- ``parse``: checked without running it, because it needs real time on a second process
  (``hardware-sim``, ``run --hardware``), root (``ip``), a cluster (``dask``), the network
  (``pip install``), is the suite itself (``pytest``), or is a benchmark that only prints
  timings: its flags must exist (the CLI's parser, the example script's ``--help``, the
  extras in pyproject.toml, the paths on disk);
- ``synopsis``: a form with placeholders (``SCENARIO``, ``DIR``, ``[--flag ...]``),
  parsed against the CLI with the placeholders filled in.
"""

from __future__ import annotations

import dataclasses
import re
import shlex
from pathlib import Path

from helpers import DOCS, REPO

PAGES = [REPO / "README.md", *sorted(p for p in DOCS.glob("*.md") if p.name != "cli.md")]
PROGRAMS = ("nfvs-drake", "python", "python3.11", "pip", "pytest", "mkdocs", "dask", "ip")
PLACEHOLDERS = {"SCENARIO": "iiwa_task4", "DIR": "out/x", "FILE.lcmlog": "out/x/run.lcmlog", "SPEC.yaml":
                "examples/campaigns/rotation_sweep.yaml", "taskN": "task1", "FILE.pstats": "out/x/p.pstats",
                "F.pstats": "out/x/p.pstats", "FILE.yaml": "lab.yaml", "HZ": "100", "FPS": "15", "N": "2",
                "COMMAND": "run", "FILE": "examples/campaigns/rotation_sweep.yaml", "NAME": "method_tasks"}


@dataclasses.dataclass
class DocCommand:
    page: str
    line: int
    text: str  # as the page shows it (one command of a chain)
    kind: str  # run | parse | synopsis
    reason: str
    source: str  # bash (a line of a ```bash block) | inline (a code span in the text)

    @property
    def argv(self) -> list[str]:
        return shlex.split(self.text)

    def __str__(self) -> str:
        return f"{self.page}:{self.line}: {self.text}"


def _bash_lines(text: str):
    """(line number, command line) of every ```bash block, continuations joined."""
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        if lines[i].strip() == "```bash":
            i += 1
            pending, start = "", None
            while i < len(lines) and lines[i].strip() != "```":
                line = lines[i]
                start = start or i + 1
                if line.rstrip().endswith("\\"):
                    pending += line.rstrip()[:-1] + " "
                else:
                    yield start, pending + line
                    pending, start = "", None
                i += 1
        i += 1


def _strip_comment(line: str) -> str:
    """The command without its trailing ``# comment`` (a ``#`` outside quotes), quoting kept."""
    quote, kept = None, []
    for ch in line:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch == "#":
            break
        kept.append(ch)
    return "".join(kept).strip()


def _inline_spans(text: str):
    for n, line in enumerate(text.splitlines(), start=1):
        for span in re.findall(r"`([^`]+)`", line):
            words = span.split()
            if not words:
                continue
            first = words[0]
            if "=" in first and first.split("=")[0].isupper() and len(words) > 1:  # ENV=value cmd
                first = words[1]
            if first in PROGRAMS and len(words) > 1 or first == "nfvs-drake" or first == "pytest":
                yield n, span


def _is_synopsis(text: str) -> bool:
    return bool(re.search(r"\[|…|\.\.\.|\b(SCENARIO|COMMAND|DIR|SPEC\.yaml|FILE\.\w+|F\.pstats|taskN|HZ|FPS)\b|"
                          r" / |\bN\b|\bout/x/", text))


def classify(text: str) -> tuple[str, str]:
    """(kind, reason) for one command."""
    words = text.split()
    env = [w for w in words if re.match(r"^[A-Z_]+=", w)]
    words = words[len(env):] if env and words[:len(env)] == env else words
    program = words[0] if words else ""
    if "--dask-scheduler" in words:
        return "parse", "needs a running Dask cluster (tests/campaigns run the Dask engine on a local cluster)"
    if program == "nfvs-drake" and len(words) > 1 and words[1] == "hardware-sim" or "--hardware" in words:
        return "parse", "real time against a second process (the real-time tests run the rehearsal)"
    if program == "ip":
        return "parse", "needs root (tests/runs route multicast as .ci/run does)"
    if program == "dask":
        return "parse", "starts a Dask cluster (tests/campaigns run the Dask engine on a local cluster)"
    if program in ("pip", "python3.11") or words[:3] == ["python", "-m", "venv"] or program == ".":
        return "parse", "installs into an environment (needs the package index)"
    if program == "pytest":
        return "parse", "the suite itself"
    if program == "mkdocs":
        return "parse", "builds the manual (tests/docs/test_docs_build.py runs it)"
    if words[:3] == ["python", "-m", "nfvs_drake.cli.manual_tables"]:
        return "parse", "rewrites the manual's pages (tests/docs/test_results_tables*.py run what it runs)"
    if _is_synopsis(text):
        return "synopsis", "a form with placeholders: parsed with them filled in"
    if program == "python" and len(words) > 1 and Path(words[1]).name.startswith(("benchmark_", "check_no_")):
        return "parse", "a benchmark or a before/after recording: prints timings, minutes long"
    if program in ("nfvs-drake", "python"):
        return "run", "executed (shortened where it is a long run)"
    return "parse", "not a project command"


def doc_commands() -> list[DocCommand]:
    """Every shell command of the manual, in page order."""
    found = []
    for page in PAGES:
        text = page.read_text()
        name = page.name if page.parent == REPO else f"docs/{page.name}"
        items = [("bash", n, t) for n, t in _bash_lines(text)] + [("inline", n, t) for n, t in _inline_spans(text)]
        for source, n, raw in items:
            line = _strip_comment(raw)
            for part in (p.strip() for p in line.split("&&")):
                part = part[:-1].strip() if part.endswith(" &") else part
                if not part or part.startswith("nfvs-drake:"):  # an output line quoted, not a command
                    continue
                if source == "inline" and re.fullmatch(r"nfvs-drake [a-z][a-z-]*", part):
                    kind, reason = "parse", "a command named in prose: it must exist"
                else:
                    kind, reason = classify(part)
                found.append(DocCommand(name, n, part, kind, reason, source))
    return found
