
from . import (
           baseline_kernel,
           blas_products,
           board_fit_kernel,
           board_view_kernel,
           camera_kernel,
           candidates_kernel,
           feature_rate_kernel,
           homography_kernel,
           lapack_calls,
           lapack_routines,
           loop_kernel,
           marker_kernel,
           planner_kernel,
           rotation_kernels,
           tracking_kernel,
)
from .jit import kernels_enabled
from .warm import ensure_compiled, warm_up

__all__ = ["baseline_kernel", "blas_products", "board_fit_kernel", "board_view_kernel", "camera_kernel",
           "candidates_kernel", "feature_rate_kernel", "homography_kernel", "lapack_calls", "lapack_routines",
           "loop_kernel", "marker_kernel", "kernels_enabled", "planner_kernel", "rotation_kernels", "tracking_kernel",
           "ensure_compiled", "warm_up"]
