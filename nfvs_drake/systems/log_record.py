"""LogRecord: several of a system's logged signals as one vector output port, ``log_record``.

Logging one signal per output port costs a Python output calculation and a sink per signal
per integrator step (21 sinks were 28 % of task 1's cost). A system that declares its logged
outputs here also gets one ``log_record`` port whose value is the concatenation of those
outputs, in ``layout`` order, computed in one call from the same functions (so the record
holds exactly what the named ports give); the loop logs the record and splits it after the run.
"""

from __future__ import annotations

import numpy as np

LOG_RECORD_PORT = "log_record"


class LogRecord:
    """Declares a system's logged output ports (:meth:`output`) and then, from the same
    functions, its ``log_record`` port (:meth:`declare`)."""

    def __init__(self, system):
        self.system = system
        self.fields: list[tuple[str, int, object]] = []

    def output(self, name: str, size: int, fn, prerequisites) -> None:
        """Declare the vector output port ``name`` (``size``) with value ``fn(context)``
        and record it as the next field of the record."""
        self.system.DeclareVectorOutputPort(name, size, lambda c, o: o.SetFromVector(np.atleast_1d(fn(c))),
                                            prerequisites_of_calc=set(prerequisites))
        self.fields.append((name, int(size), fn))

    @property
    def layout(self) -> list[tuple[str, int]]:
        """(output port name, size) of each field, in record order."""
        return [(name, size) for name, size, _ in self.fields]

    def declare(self, prerequisites) -> None:
        """Declare ``log_record``, the concatenation of the recorded outputs."""
        system = self.system
        fns = [fn for _, _, fn in self.fields]
        total = sum(size for _, size, _ in self.fields)

        def calc(context, output):
            output.SetFromVector(np.concatenate([np.atleast_1d(fn(context)) for fn in fns]))

        system.DeclareVectorOutputPort(LOG_RECORD_PORT, total, calc, prerequisites_of_calc=set(prerequisites))
        system.log_record_layout = self.layout


__all__ = ["LOG_RECORD_PORT", "LogRecord"]
