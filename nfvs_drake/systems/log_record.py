"""LogRecord: several of a system's logged signals as one vector output port, ``log_record``.

Logging one signal per output port costs a Python output calculation and a sink per signal
per integrator step (see docs/benchmarks.md for what that cost). A system that declares its logged
outputs here also gets one ``log_record`` port whose value is the concatenation of those
outputs, in ``layout`` order, computed in one call from the same functions (so the record
holds exactly what the named ports give); the loop logs the record and splits it after the run.

A field may read a shared ``source`` (a cache entry, e.g. the system's law evaluation): its
function then receives ``source.Eval(context)``, and the record evaluates each source once
rather than once per field.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import ContinuousStateIndex

LOG_RECORD_PORT = "log_record"


class LogRecord:
    """Declares a system's logged output ports (:meth:`output`) and then, from the same
    functions, its ``log_record`` port (:meth:`declare`)."""

    def __init__(self, system):
        self.system = system
        self.fields: list[tuple[str, int, object, object]] = []  # (name, size, fn, source or None)

    def output(self, name: str, size: int, fn, prerequisites, source=None) -> None:
        """Declare the vector output port ``name`` (``size``) and record it as the next field
        of the record. Its value is ``fn(context)``, or ``fn(source.Eval(context))`` when a
        ``source`` cache entry is given."""
        if source is None:
            def calc(c, o):
                o.SetFromVector(np.atleast_1d(fn(c)))
        elif size == 1:
            def calc(c, o):
                o.SetFromVector(np.atleast_1d(fn(source.Eval(c))))
        else:  # fn returns an array of ``size``
            def calc(c, o):
                o.SetFromVector(fn(source.Eval(c)))
        self.system.DeclareVectorOutputPort(name, size, calc, prerequisites_of_calc=set(prerequisites))
        self.fields.append((name, int(size), fn, source))

    def state_output(self, name: str, size: int, state_index) -> None:
        """Declare ``name`` as Drake's output port of a state group (``ContinuousStateIndex(0)``
        or a ``DiscreteStateIndex``: computed in C++, no Python call) and record that state
        as the next field of the record."""
        self.system.DeclareStateOutputPort(name, state_index)
        if isinstance(state_index, ContinuousStateIndex):
            fn = _continuous_state
        else:
            index = int(state_index)

            def fn(c):
                return c.get_discrete_state(index).value()
        self.fields.append((name, int(size), fn, None))

    @property
    def layout(self) -> list[tuple[str, int]]:
        """(output port name, size) of each field, in record order."""
        return [(name, size) for name, size, _, _ in self.fields]

    def declare(self, prerequisites) -> None:
        """Declare ``log_record``, the concatenation of the recorded outputs (every field is
        declared by then). The system keeps this record as ``log_record`` (see :meth:`fill`)."""
        self.sources = []  # distinct sources, in order of first use: each evaluated once per record
        for _, _, _, source in self.fields:
            if source is not None and all(source is not s for s in self.sources):
                self.sources.append(source)
        rows = record_slices(self.layout)
        self._plan = [(rows[name], name, fn, -1 if source is None else next(i for i, s in enumerate(self.sources)
                                                                             if s is source))
                      for name, _, fn, source in self.fields]  # (rows, name, fn, index of its source or -1)
        self.size = sum(size for _, size, _, _ in self.fields)
        sources = self.sources

        def calc(context, output):
            output.SetFromVector(self.fill([s.Eval(context) for s in sources], lambda name, fn: fn(context)))

        self.system.DeclareVectorOutputPort(LOG_RECORD_PORT, self.size, calc, prerequisites_of_calc=set(prerequisites))
        self.system.log_record_layout = self.layout
        self.system.log_record = self

    def fill(self, source_values, state_value) -> np.ndarray:
        """The record from the values of ``sources`` (in their order) and, for a state field,
        ``state_value(name, fn)`` (``fn`` reads it from a Context) — what ``log_record`` gives,
        for a caller that holds these values without a Context of the system (the fused loop)."""
        record = np.empty(self.size)
        for at, name, fn, index in self._plan:
            record[at] = state_value(name, fn) if index < 0 else fn(source_values[index])
        return record


def record_slices(layout) -> dict[str, slice]:
    """Field name -> its rows in a ``log_record`` of ``layout`` ((name, size) pairs, as
    :attr:`LogRecord.layout` and a system's ``log_record_layout`` give them)."""
    slices, offset = {}, 0
    for name, size in layout:
        slices[name] = slice(offset, offset + size)
        offset += size
    return slices


def _continuous_state(context):
    return context.get_continuous_state_vector().CopyToVector()


__all__ = ["LOG_RECORD_PORT", "LogRecord", "record_slices"]
