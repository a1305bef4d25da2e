"""nfvs-drake: navigation-function-based visual servo control (Chen, Dawson, Dixon &
Chitrakaran, Automatica 2007) as Drake systems."""

__version__ = "0.1.0"
