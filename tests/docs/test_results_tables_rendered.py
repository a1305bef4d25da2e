"""The rendered page's table is what the rendered iiwa tasks give now (RgbdSensor frames,
the marker detector, to the digits printed)."""

from helpers import DOCS
from nfvs_drake.cli.manual_tables import TABLES, page_blocks


def test_the_rendered_table_is_what_the_rendered_runs_give():
    page, producer = TABLES["rendered_tasks"]
    assert page_blocks((DOCS / page).read_text())["rendered_tasks"] == producer(), \
        "docs/rendered.md is stale: python -m nfvs_drake.cli.manual_tables rendered_tasks"
