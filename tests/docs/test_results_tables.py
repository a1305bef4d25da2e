"""The manual's results tables cannot drift (nfvs_drake/cli/manual_tables.py): every
generated block is on its page once, the campaign tables equal what their stored
summary.csv gives, and each page's blocks are replaced only between their markers. The
tables of deterministic runs are re-run in tests/docs/test_results_tables_*.py."""

import pytest

from helpers import DOCS
from nfvs_drake.cli import manual_tables
from nfvs_drake.cli.manual_tables import TABLES, page_blocks, with_block

REGENERATE = "python -m nfvs_drake.cli.manual_tables"
CAMPAIGN_TABLES = [name for name in TABLES if name.startswith("campaign_")]


def test_every_generated_table_is_on_its_page_once():
    for name, (page, _) in TABLES.items():
        text = (DOCS / page).read_text()
        assert text.count(f"<!-- generated: {name} -->") == 1 and text.count(f"<!-- end generated: {name} -->") == 1
    on_pages = {n for p in DOCS.glob("*.md") for n in page_blocks(p.read_text())}
    assert on_pages == set(TABLES), "a page has a generated block that no producer makes"


@pytest.mark.parametrize("name", CAMPAIGN_TABLES)
def test_campaign_tables_are_their_stored_summary(name):
    page, producer = TABLES[name]
    assert page_blocks((DOCS / page).read_text())[name] == producer(), \
        f"docs/{page} table {name} is stale: {REGENERATE} {name}"


def test_a_block_is_replaced_between_its_markers_only():
    text = "a\n<!-- generated: x -->\nold\n<!-- end generated: x -->\nb\n<!-- generated: y -->\nkeep\n<!-- end generated: y -->\n"
    new = with_block(text, "x", "| new |\n")
    assert new == text.replace("old\n", "| new |\n") and page_blocks(new) == {"x": "| new |\n", "y": "keep\n"}
    with pytest.raises(ValueError, match="expected one"):
        with_block(text, "z", "")


def test_the_check_fails_on_a_stale_page_and_names_the_table(tmp_path, monkeypatch, capsys):
    page = tmp_path / "campaigns.md"
    text = (DOCS / "campaigns.md").read_text()
    body = page_blocks(text)["campaign_rotation_sweep"]
    page.write_text(with_block(text, "campaign_rotation_sweep", body.replace("97.0 %", "96.0 %", 1)))
    monkeypatch.setattr(manual_tables, "DOCS", tmp_path)
    assert manual_tables.main(["--check", "campaign_rotation_sweep"]) == 1
    assert "campaign_rotation_sweep" in capsys.readouterr().out and "96.0 %" in page.read_text()
    assert manual_tables.main(["campaign_rotation_sweep"]) == 0  # regenerated
    assert page.read_text() == text
    assert manual_tables.main(["--check", "campaign_rotation_sweep"]) == 0


# Phrases that quote a measured speed; only the benchmarks page (and the changelog's history) may.
TIMING = r"wall[- ]time \d|real-time factor \d|\bRTF\b|\d runs in \d|\d+ min \d+ s\b|ms/frame|ms (per|a) frame|" \
         r"× (slower|faster)|ms of CPU|s on 2 workers|runs per second|µs per"


def test_only_the_benchmarks_page_quotes_timings():
    import re

    from helpers import REPO

    for page in [REPO / "README.md", *DOCS.glob("*.md")]:
        if page.name in ("benchmarks.md", "changelog.md"):
            continue
        found = [m.group(0) for m in re.finditer(TIMING, page.read_text())]
        assert not found, f"{page.name} quotes timings {found}: move them to docs/benchmarks.md and link to it"
