"""The baselines page's comparison table is `nfvs-drake compare`'s output now (every
controller on every default scenario, to the digits printed)."""

from helpers import DOCS
from nfvs_drake.cli.manual_tables import TABLES, page_blocks


def test_the_comparison_table_is_what_compare_gives():
    page, producer = TABLES["baselines_compare"]
    assert page_blocks((DOCS / page).read_text())["baselines_compare"] == producer(), \
        "docs/baselines.md is stale: python -m nfvs_drake.cli.manual_tables baselines_compare"
