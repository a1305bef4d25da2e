"""Exit codes of ``nfvs-drake`` (also printed by ``--help`` and listed in docs/troubleshooting.md)."""

from __future__ import annotations

CONVERGED = 0  # run: the run converged; montecarlo: every run of the campaign done; other commands: done
NOT_CONVERGED = 1  # run: it ran but ended with another status (features_left_fov, timeout, ...)
BAD_INPUT = 2  # bad input or environment: a scenario field, a flag, an unwritable output
INTERRUPTED = 130  # Ctrl-C (SIGINT) or SIGTERM; the partial results are written first

HELP = f"""exit codes:
  {CONVERGED:<4d}run: the run converged; montecarlo: every run done; compare, diagrams, scenarios, list: done
  {NOT_CONVERGED:<4d}run: it ran but did not converge (metrics.json says how it ended)
  {BAD_INPUT:<4d}bad input or environment: the message names the field, flag or file
  {INTERRUPTED:<4d}interrupted (Ctrl-C or SIGTERM); the results up to then are written

Errors are one or two lines; add --debug for a Python traceback (for a bug report)."""

__all__ = ["BAD_INPUT", "CONVERGED", "HELP", "INTERRUPTED", "NOT_CONVERGED"]
