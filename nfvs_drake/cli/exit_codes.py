"""Exit codes of ``nfvs-drake`` (also printed by ``--help`` and listed in docs/troubleshooting.md)."""

from __future__ import annotations

CONVERGED = 0  # run: the run converged; montecarlo: every run of the campaign done; other commands: done
NOT_CONVERGED = 1  # run: it ran but ended with another status (features_left_fov, timeout, ...)
BAD_INPUT = 2  # bad input or environment: a scenario field, a flag, an unwritable output
HARDWARE_TIMEOUT = 3  # run --hardware: the robot's status stopped or never came (hardware_timeout)
HARDWARE_FEATURES_LOST = 4  # run --hardware: the images stopped or the target was lost (features_lost)
INTERRUPTED = 130  # Ctrl-C (SIGINT) or SIGTERM; the partial results are written first

# (code, meaning): the one list that --help, the CLI reference page and the manual show.
MEANINGS = (
    (CONVERGED, "run: the run converged; montecarlo: every run done; compare, diagrams, scenarios, list: done"),
    (NOT_CONVERGED, "run: it ran but did not converge (metrics.json says how it ended)"),
    (BAD_INPUT, "bad input or environment: the message names the field, flag or file"),
    (HARDWARE_TIMEOUT, "run --hardware: hardware_timeout (the robot's status stopped; the arm was told to hold)"),
    (HARDWARE_FEATURES_LOST, "run --hardware: features_lost (the images stopped or the target was lost)"),
    (INTERRUPTED, "interrupted (Ctrl-C or SIGTERM); the results up to then are written"),
)

HELP = "exit codes:\n" + "".join(f"  {code:<4d}{meaning}\n" for code, meaning in MEANINGS) + """
Errors are one or two lines; add --debug for a Python traceback (for a bug report)."""

__all__ = ["BAD_INPUT", "CONVERGED", "HARDWARE_FEATURES_LOST", "HARDWARE_TIMEOUT", "HELP", "INTERRUPTED",
           "MEANINGS", "NOT_CONVERGED"]
