"""nfvs-drake: navigation-function-based visual servo control (Chen, Dawson, Dixon &
Chitrakaran, Automatica 2007) as Drake systems.

Layers (imports point down only): ``core`` (the paper's math) → ``vision``, ``robot`` →
``systems`` (LeafSystems) → ``scenarios`` → ``builders`` (stations, servo controller, loop)
→ ``runs`` (simulation, status, metrics) → ``report`` → ``cli``. See docs/architecture.md.
"""

__version__ = "0.4.0"
