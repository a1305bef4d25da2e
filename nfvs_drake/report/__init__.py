"""What people look at: the figure set, camera videos, comparison tables and block-diagram
exports."""
