"""A tiny helper to declare a Python-object cache entry on a LeafSystem."""

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import ValueProducer


def declare_object_cache(system, description: str, compute, prerequisites):
    """Declare a cache entry holding ``compute(context)``; returns the CacheEntry.

    Several output ports and the time derivatives of a system can then share one
    evaluation of an expensive computation per context change.
    """

    def calc(context, abstract_value):
        abstract_value.set_value(compute(context))

    return system.DeclareCacheEntry(
        description=description,
        value_producer=ValueProducer(allocate=AbstractValue.Make(object()).Clone, calc=calc),
        prerequisites_of_calc=set(prerequisites),
    )
