"""Command line: ``nfvs-drake run | compare | diagrams | scenarios | list``.

Every override of ``run`` is a scenario overlay (``nfvs_drake.scenarios.io``): the named
flags first, then each ``--set-file``, then each ``--set``, in the order given; the result
is validated once before anything is built. Exit codes: ``exit_codes.py``.
"""

from . import exit_codes
from .main import main
from .parser import build_parser
from .run_command import scenario_for_run

__all__ = ["build_parser", "exit_codes", "main", "scenario_for_run"]
