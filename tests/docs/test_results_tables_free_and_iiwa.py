"""The method page's and the iiwa page's results tables equal what the code computes now
(deterministic runs, to the digits printed): a change in the results fails here until
``python -m nfvs_drake.cli.manual_tables method_tasks iiwa_tasks`` rewrites the pages."""

import pytest

from helpers import DOCS
from nfvs_drake.cli.manual_tables import TABLES, page_blocks


@pytest.mark.parametrize("name", ["method_tasks", "iiwa_tasks"])
def test_the_table_is_what_the_runs_give(name):
    page, producer = TABLES[name]
    assert page_blocks((DOCS / page).read_text())[name] == producer(), \
        f"docs/{page} is stale: python -m nfvs_drake.cli.manual_tables {name}"
