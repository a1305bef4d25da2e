"""The stored campaign results behind the campaigns page are what the code gives now: each
campaign's first samples (one per cell: variant, noise level), re-run here, reproduce its
stored rows in every column of results.csv (timings are kept apart, in timings.csv), so a
change in the results fails until ``python -m nfvs_drake.cli.manual_tables --campaigns``
re-runs and stores them."""

import csv

import pytest

from helpers import EXAMPLES
from nfvs_drake.cli import main
from nfvs_drake.cli.manual_tables import CAMPAIGN_RESULTS, CAMPAIGNS, first_samples


def _rows(path):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return sorted(rows, key=lambda r: (r["variant"], r["pixel_noise_px"], r["controller"], r["sample"]))


@pytest.mark.parametrize("name", CAMPAIGNS)
def test_the_first_samples_reproduce_the_stored_rows(name, tmp_path):
    stored = _rows(CAMPAIGN_RESULTS / name / "first_samples.csv")
    samples = len({r["sample"] for r in stored})
    assert stored and samples == first_samples(stored)  # one sample per cell, every cell
    out = tmp_path / name
    assert main(["montecarlo", str(EXAMPLES / "campaigns" / f"{name}.yaml"), "--samples", str(samples), "--out",
                 str(out), "--quiet"]) == 0
    assert _rows(out / "results.csv") == stored, \
        f"campaign {name} gives other results now: python -m nfvs_drake.cli.manual_tables --campaigns"
