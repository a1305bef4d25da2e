"""The manual's generated results tables: which page holds which table, how each is made
from real runs, and the tool that rewrites them. A generated table sits between markers::

    <!-- generated: method_tasks -->
    | task | status | ... |
    <!-- end generated: method_tasks -->

Deterministic runs (the free-flying, iiwa, rendered and comparison tables) are re-run by
the suite, which fails when a page differs from what the code computes now. Campaign
tables are made from the campaign's ``summary.csv`` stored in
``examples/campaigns/results/NAME/`` beside the rows of its first samples, one
per cell (``first_samples.csv``), which the suite re-runs::

    python -m nfvs_drake.cli.manual_tables                 # rewrite every deterministic table
    python -m nfvs_drake.cli.manual_tables --check         # exit 1 and name each stale table
    python -m nfvs_drake.cli.manual_tables --campaigns     # re-run the campaigns (about 40 min on
                                                              # 2 workers), store, rewrite their tables
"""

from __future__ import annotations

import argparse
import copy
import csv
import re
import shutil
import sys
import tempfile
from pathlib import Path

from ..report import result_tables as tables
from ..report.comparison import compare, markdown_table, notes
from ..runs import run
from ..scenarios import get_scenario
from .main import main as cli_main

REPO = Path(__file__).resolve().parents[2]
DOCS = REPO / "docs"
CAMPAIGN_RESULTS = REPO / "examples" / "campaigns" / "results"
CAMPAIGNS = ("rotation_sweep", "board_noisy", "noise_sweep")
_BLOCK = re.compile(r"(<!-- generated: (?P<name>[a-z0-9_]+) -->\n)(?P<body>.*?)(<!-- end generated: (?P=name) -->)", re.S)


def _runs(names, **overrides):
    out = {}
    for name in names:
        s = copy.deepcopy(get_scenario(name))
        for key, value in overrides.items():
            section, field = key.split(".")
            setattr(getattr(s, section), field, value)
        out[name] = run(s, progress=False)
    return out


def method_tasks() -> str:
    return tables.method_table({n: r.metrics for n, r in _runs(["task1", "task2", "task3", "task4"]).items()})


IIWA_TASKS = ["iiwa_task1", "iiwa_task2", "iiwa_task3", "iiwa_task4"]


def iiwa_tasks() -> str:
    return tables.iiwa_table({n: r.metrics for n, r in _runs(IIWA_TASKS).items()})


def rendered_tasks() -> str:
    ideal, rendered = _runs(IIWA_TASKS), _runs(IIWA_TASKS, **{"camera.kind": "rendered"})
    return tables.rendered_table({n: (rendered[n], ideal[n]) for n in IIWA_TASKS})


def baselines_compare() -> str:
    with tempfile.TemporaryDirectory() as folder:
        rows = compare(out_dir=folder, progress=False)
    return markdown_table(rows) + notes(rows)


def campaign_summary(name: str) -> list[dict]:
    """The stored ``summary.csv`` rows of campaign ``name``."""
    with open(CAMPAIGN_RESULTS / name / "summary.csv", newline="") as fh:
        return list(csv.DictReader(fh))


# name -> (page, producer); the producer computes the table's Markdown from real results.
TABLES = {
    "method_tasks": ("method.md", method_tasks),
    "iiwa_tasks": ("iiwa.md", iiwa_tasks),
    "rendered_tasks": ("rendered.md", rendered_tasks),
    "baselines_compare": ("baselines.md", baselines_compare),
    "campaign_rotation_sweep": ("campaigns.md",
                                lambda: tables.controller_campaign_table(campaign_summary("rotation_sweep"))),
    "campaign_board_noisy": ("campaigns.md", lambda: tables.variant_campaign_table(campaign_summary("board_noisy"))),
    "campaign_noise_sweep_success": ("campaigns.md",
                                     lambda: tables.noise_grid_table(campaign_summary("noise_sweep"), "success")),
    "campaign_noise_sweep_error": ("campaigns.md",
                                   lambda: tables.noise_grid_table(campaign_summary("noise_sweep"), "final_error")),
}


def page_blocks(text: str) -> dict[str, str]:
    """``{table name: body}`` of the generated blocks in a page's text."""
    return {m.group("name"): m.group("body") for m in _BLOCK.finditer(text)}


def with_block(text: str, name: str, body: str) -> str:
    """``text`` with the body of generated block ``name`` replaced (ValueError if absent)."""
    found = [m for m in _BLOCK.finditer(text) if m.group("name") == name]
    if len(found) != 1:
        raise ValueError(f"expected one '<!-- generated: {name} -->' block, found {len(found)}")
    m = found[0]
    return text[:m.start("body")] + body + text[m.end("body"):]


def regenerate(names, write: bool, log=print) -> list[str]:
    """Compute the tables ``names``; rewrite their pages when ``write``. Returns the names
    whose page differed from the computed table."""
    stale = []
    for name in names:
        page, producer = TABLES[name]
        path = DOCS / page
        text = path.read_text()
        body = producer()
        if page_blocks(text).get(name) != body:
            stale.append(name)
            if write:
                path.write_text(with_block(text, name, body))
        log(f"{name:30s} docs/{page}: {'stale' if name in stale else 'up to date'}"
            f"{', rewritten' if write and name in stale else ''}")
    return stale


def run_campaigns(names, workers: int) -> None:
    """Run each campaign in full and store its summary.csv and its first samples' rows."""
    for name in names:
        with tempfile.TemporaryDirectory() as folder:
            out = Path(folder) / name
            code = cli_main(["montecarlo", str(REPO / "examples" / "campaigns" / f"{name}.yaml"), "--out", str(out),
                             "--workers", str(workers), "--quiet"])
            if code != 0:
                raise SystemExit(f"campaign {name} ended with exit code {code}")
            store_campaign(name, out)


def first_samples(rows: list[dict]) -> int:
    """How many leading samples cover every cell (variant, noise level) of a campaign's rows:
    a campaign deals its samples out to its variants in turn."""
    cells = {(r["variant"], r["pixel_noise_px"]) for r in rows}
    seen = set()
    for n, sample in enumerate(sorted({int(r["sample"]) for r in rows}), start=1):
        seen |= {(r["variant"], r["pixel_noise_px"]) for r in rows if int(r["sample"]) == sample}
        if seen == cells:
            return n
    return 0


def store_campaign(name: str, out: Path) -> None:
    """Copy a finished campaign folder's summary.csv and the rows of its first samples, as many
    as cover every cell (:func:`first_samples`)."""
    target = CAMPAIGN_RESULTS / name
    target.mkdir(parents=True, exist_ok=True)
    shutil.copy(out / "summary.csv", target / "summary.csv")
    with open(out / "results.csv", newline="") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
        fields = reader.fieldnames
    n = first_samples(rows)
    rows = [r for r in rows if int(r["sample"]) < n]
    with open(target / "first_samples.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m nfvs_drake.cli.manual_tables", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("tables", nargs="*", metavar="TABLE",
                        help=f"tables to make (default: all): {', '.join(TABLES)}")
    parser.add_argument("--check", action="store_true", help="only compare; exit 1 if a page is stale")
    parser.add_argument("--campaigns", action="store_true",
                        help="first re-run the campaigns in full and store their summaries (long)")
    parser.add_argument("--workers", type=int, default=2, help="campaign worker processes")
    parser.add_argument("--from-folder", nargs=2, metavar=("CAMPAIGN", "DIR"),
                        help="store a finished campaign folder's results instead of running it")
    args = parser.parse_args(argv)
    unknown = [t for t in args.tables if t not in TABLES]
    if unknown:
        parser.error(f"unknown table {unknown[0]!r}; the tables are {', '.join(TABLES)}")
    if args.from_folder:
        store_campaign(args.from_folder[0], Path(args.from_folder[1]))
    if args.campaigns:
        run_campaigns(CAMPAIGNS, args.workers)
    stale = regenerate(args.tables or list(TABLES), write=not args.check)
    return 1 if args.check and stale else 0


if __name__ == "__main__":
    sys.exit(main())

__all__ = ["CAMPAIGNS", "TABLES", "page_blocks", "regenerate", "store_campaign", "with_block"]
