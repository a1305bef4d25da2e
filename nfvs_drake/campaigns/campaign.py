"""A Monte Carlo campaign from spec to summary: the folder, the samples, the runs (on an
engine), the tables, the summary and the figures.

``DIR`` holds ``campaign.yaml`` (the resolved spec: a rerun with another spec is refused),
``samples/NNNN.yaml`` (each sample a complete scenario, re-runnable with ``nfvs-drake run``),
``samples.csv`` (what was drawn, and the rejected draws by reason), ``results.csv`` (one row
per sample and controller, appended as runs finish, sorted when the campaign completes),
``timings.csv``, ``summary.md`` / ``summary.csv`` and the figures. Rerunning the same
command on the same ``DIR`` runs only the missing (sample, controller) pairs.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

from pydrake.common.yaml import yaml_load_typed

from ..report.campaign_figures import save_campaign_figures
from ..runs.interruption import StopRequest
from .results_table import (
    RESULT_COLUMNS,
    SAMPLE_COLUMNS,
    TIMING_COLUMNS,
    AppendOnlyTable,
    parameter_cells,
    sample_cells,
    write_table,
)
from .runner import RunTask
from .sampling import Sample, arm_check_for, draw_sample
from .spec import CampaignSpec
from .spec_io import CampaignSpecError, base_scenario, dump_spec, spec_differences
from .statistics import controller_summary, group_label, summary_csv, summary_groups, summary_markdown, wilson_interval


@dataclasses.dataclass
class CampaignOutcome:
    """What :func:`run_campaign` did."""

    out_dir: Path
    complete: bool  # every (sample, controller) has a result
    runs_total: int
    runs_done_before: int  # found in DIR when the campaign started (resume)
    runs_done_now: int
    summaries: list[dict]
    stop_signal: str | None = None  # the signal that interrupted it


def prepare_folder(spec: CampaignSpec, out: Path) -> None:
    """Create ``out`` for ``spec``, or check that it holds the same campaign (only
    ``samples`` may grow); raises CampaignSpecError naming the differing fields."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "samples").mkdir(exist_ok=True)
    record = out / "campaign.yaml"
    if record.exists():
        try:
            old = yaml_load_typed(schema=CampaignSpec, filename=str(record), defaults=CampaignSpec())
        except Exception as err:
            raise CampaignSpecError(f"{record} cannot be read ({err}); use another --out") from None
        diff = spec_differences(old, spec)
        if [d for d in diff if d != "samples"] or spec.samples < old.samples:
            fields = ", ".join(diff)
            raise CampaignSpecError(
                f"{out} holds a campaign with a different spec (fields: {fields}); rerun it with the spec in "
                f"{record}, or choose another --out (only 'samples' may grow, from {old.samples})")
    tmp = record.with_name("campaign.yaml.partial")
    tmp.write_text("# The spec of the campaign in this folder (written by nfvs-drake montecarlo).\n"
                   + dump_spec(spec), encoding="utf-8")
    tmp.replace(record)


def draw_samples(spec: CampaignSpec, out: Path, progress: bool) -> list[Sample]:
    """Every sample of ``spec``, written to ``out/samples`` and ``out/samples.csv``."""
    bases = {v.name: base_scenario(spec, v) for v in spec.variants} or {"": base_scenario(spec)}
    checks = {name: arm_check_for(spec, b) for name, b in bases.items()}
    samples = []
    for i in range(spec.samples):
        variant = spec.variant_of(i)
        name = variant.name if variant else ""
        sample = draw_sample(spec, bases[name], i, checks[name])
        path = out / "samples" / f"{i:04d}.yaml"
        if not path.exists() or path.read_text(encoding="utf-8") != sample.scenario_yaml:
            path.write_text(sample.scenario_yaml, encoding="utf-8")
        samples.append(sample)
    write_table(out / "samples.csv", SAMPLE_COLUMNS, [sample_cells(s.parameters) for s in samples])
    if progress:
        print(f"[{spec.name}] {len(samples)} samples drawn (seed {spec.seed}) in {out / 'samples'}",
              file=sys.stderr, flush=True)
    return samples


class Progress:
    """Completed / total, success so far per controller, elapsed time and ETA (stderr)."""

    def __init__(self, spec: CampaignSpec, total: int, done: int, rows: list[dict], enabled: bool):
        self.spec, self.total, self.done, self.enabled = spec, total, done, enabled
        self.start_done, self.t0, self.last = done, time.perf_counter(), 0.0
        self.ok = {group_label({"variant": v, "controller": c}): [0, 0]
                   for v in ([x.name for x in spec.variants] or [""]) for c in spec.controllers}
        for r in rows:
            self.count(r, r["success"] in ("1", True))

    def count(self, row: dict, success: bool) -> None:
        label = group_label({"variant": row.get("variant", ""), "controller": row["controller"]})
        if label in self.ok:
            self.ok[label][0] += int(success)
            self.ok[label][1] += 1

    def update(self, row: dict, success: bool) -> None:
        self.done += 1
        self.count(row, success)
        now = time.perf_counter()
        if self.enabled and (now - self.last >= 2.0 or self.done == self.total):
            self.last = now
            print(self.line(now), file=sys.stderr, flush=True)

    def line(self, now: float) -> str:
        elapsed = now - self.t0
        rate = (self.done - self.start_done) / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        ok = "  ".join(f"{c} {100 * k / n:.1f} % ({k}/{n})" for c, (k, n) in self.ok.items() if n)
        return (f"[{self.spec.name}] {self.done}/{self.total} runs ({100 * self.done / self.total:.0f} %)  "
                f"success so far: {ok}  elapsed {_duration(elapsed)}  ETA {_duration(eta)}")


def _duration(seconds: float) -> str:
    if seconds != seconds:
        return "–"
    m, s = divmod(int(round(seconds)), 60)
    return f"{m} min {s:02d} s" if m else f"{s} s"


def _order(spec: CampaignSpec):
    rank = {c: i for i, c in enumerate(spec.controllers)}
    return lambda r: (int(r["sample"]), rank.get(r["controller"], len(rank)), r["controller"])


def _sorted_once(spec: CampaignSpec, rows: list[dict]) -> list[dict]:
    """``rows`` by sample and controller; a run recorded twice keeps its first row."""
    out, seen = [], set()
    for r in sorted(rows, key=_order(spec)):
        if (r["sample"], r["controller"]) not in seen:
            seen.add((r["sample"], r["controller"]))
            out.append(r)
    return out


def finish(spec: CampaignSpec, out: Path, results: AppendOnlyTable, timings: AppendOnlyTable, samples: list[dict],
           complete: bool, progress: bool) -> list[dict]:
    """Sort the tables (when complete), write the summary and the figures; the summaries.
    ``samples``: the rows of samples.csv."""
    rows = results.rows()
    if complete:
        rows = _sorted_once(spec, rows)
        results.write_all(rows)
        timings.write_all(_sorted_once(spec, timings.rows()))
    rows = [r for r in rows if int(r["sample"]) < spec.samples]
    summaries = [controller_summary(rows, c, v, s) for v, s, c in summary_groups(spec)]
    (out / "summary.csv").write_text(summary_csv(summaries), encoding="utf-8")
    (out / "summary.md").write_text(summary_markdown(spec.name, spec.description, summaries, samples, spec.samples,
                                                     complete, spec.success_threshold_px), encoding="utf-8")
    try:  # the tables are written; a figure that fails must not lose the campaign's ending
        save_campaign_figures(spec.name, rows, spec.controllers, out, wilson_interval, summaries=summaries)
    except Exception as err:
        print(f"[{spec.name}] warning: the figures could not be drawn ({type(err).__name__}: {err}); the "
              "tables are complete", file=sys.stderr, flush=True)
    if progress:
        print(f"[{spec.name}] wrote {out / 'results.csv'}, {out / 'summary.md'} and the figures",
              file=sys.stderr, flush=True)
    return summaries


def run_campaign(spec: CampaignSpec, out_dir, engine, *, progress: bool = True,
                 stop: StopRequest | None = None) -> CampaignOutcome:
    """Run (or resume) ``spec`` in ``out_dir`` on ``engine`` (LocalEngine or DaskEngine)."""
    out = Path(out_dir)
    stop = stop if stop is not None else StopRequest()
    prepare_folder(spec, out)
    samples = draw_samples(spec, out, progress)
    results = AppendOnlyTable(out / "results.csv", RESULT_COLUMNS)
    timings = AppendOnlyTable(out / "timings.csv", TIMING_COLUMNS)
    existing = results.rows()
    done = {(int(r["sample"]), r["controller"]) for r in existing}
    tasks = [RunTask(s.parameters.sample, c, s.scenario_yaml) for s in samples for c in spec.controllers
             if (s.parameters.sample, c) not in done]
    total = len(samples) * len(spec.controllers)
    before = total - len(tasks)
    by_index = {s.parameters.sample: s.parameters for s in samples}
    tracker = Progress(spec, total, before, [r for r in existing if int(r["sample"]) < spec.samples], progress)
    if progress:
        print(f"[{spec.name}] {total} runs ({len(samples)} samples × {len(spec.controllers)} controllers), "
              f"{before} already in {out}; running {len(tasks)} on {engine.describe()}", file=sys.stderr, flush=True)
    finished = 0

    def on_result(result: dict) -> None:
        nonlocal finished
        row = parameter_cells(by_index[result["sample"]], result["controller"])
        row.update(result["outcome"])
        results.append(row)
        timings.append(result["timing"])
        finished += 1
        tracker.update(row, bool(result["outcome"]["success"]))

    if tasks:
        engine.run(tasks, on_result, stop)
    complete = before + finished >= total
    summaries = finish(spec, out, results, timings, [sample_cells(s.parameters) for s in samples], complete, progress)
    return CampaignOutcome(out_dir=out, complete=complete, runs_total=total, runs_done_before=before,
                           runs_done_now=finished, summaries=summaries, stop_signal=stop.signal_name)


__all__ = ["CampaignOutcome", "draw_samples", "finish", "prepare_folder", "run_campaign"]
