"""Per-context logs: Python records kept in a Context's cache, as Drake's VectorLogSink
keeps its log — so they are created empty with every new Context, cloned with it, and
never shared between two simulations of the same diagram."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import ValueProducer


def declare_context_log(system, description: str, make_empty):
    """Declare a cache entry holding ``make_empty()`` (a mutable Python object, e.g. a
    dataclass of lists) that the system's event handlers append to. It has no
    prerequisites, so the framework never recomputes (clears) it. Read and write it with
    :func:`context_log`. Returns the CacheEntry."""
    return system.DeclareCacheEntry(
        description=description,
        value_producer=ValueProducer(allocate=lambda: AbstractValue.Make(make_empty()), calc=lambda c, v: None),
        prerequisites_of_calc={system.nothing_ticket()})


def context_log(cache_entry, context):
    """The log object of ``cache_entry`` in ``context`` (the system's own Context)."""
    return cache_entry.get_mutable_cache_entry_value(context).GetMutableValueOrThrow()


__all__ = ["context_log", "declare_context_log"]
