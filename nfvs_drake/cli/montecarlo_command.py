"""``nfvs-drake montecarlo``: run or resume a campaign (``nfvs_drake.campaigns``)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..campaigns import CampaignEngineError, DaskEngine, LocalEngine, load_spec, run_campaign
from ..campaigns.statistics import group_label
from ..runs.interruption import stop_signals
from . import exit_codes
from .errors import UserError
from .run_command import prepare_output_folder


def montecarlo_command(args) -> int:
    spec = load_spec(args.spec, samples=args.samples, seed=args.seed)
    if args.dask_scheduler and args.workers != 1:
        raise UserError("--workers and --dask-scheduler exclude each other: the cluster's workers run the samples")
    engine = DaskEngine(args.dask_scheduler) if args.dask_scheduler else LocalEngine(args.workers)
    out = Path(args.out)
    prepare_output_folder(out, "--out")  # as the other commands: created and writable, or one line naming --out
    with stop_signals(True) as stop:
        try:
            outcome = run_campaign(spec, out, engine, progress=not args.quiet, stop=stop)
        except CampaignEngineError as err:
            raise UserError(str(err)) from None
    for s in outcome.summaries:
        rate = "–" if s["success_rate"] is None else f"{100 * s['success_rate']:.1f} %"
        print(f"{group_label(s):>5}: success {rate} ({s['successes']}/{s['runs']}), 95 % interval "
              f"[{100 * s['wilson_low']:.1f} %, {100 * s['wilson_high']:.1f} %]")
    if not outcome.complete:
        done = outcome.runs_done_before + outcome.runs_done_now
        why = f" by {outcome.stop_signal}" if outcome.stop_signal else ""
        print(f"interrupted{why}: {done}/{outcome.runs_total} runs are in {out / 'results.csv'}; run the same "
              "command again to finish the campaign", file=sys.stderr)
        return exit_codes.INTERRUPTED
    print(f"wrote {out / 'summary.md'}")
    return exit_codes.CONVERGED


__all__ = ["montecarlo_command"]
