"""Running scenarios: the simulator loop with its monitor, the run status, and metrics."""

from .simulation import RunResult, collect_logs, run
from .status import RunStatus, classify_run

__all__ = ["RunResult", "RunStatus", "classify_run", "collect_logs", "run"]
