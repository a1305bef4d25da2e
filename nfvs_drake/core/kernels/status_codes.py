"""The status codes the kernels return, defined once for all of them.

``OK`` means the kernel's result is the answer. Every other code sends the caller to the
numpy reference, which raises with the words for degenerate input or handles the case the
kernel leaves to it (``NEEDS_REFERENCE``)."""

from __future__ import annotations

OK = 0
NOT_FINITE = 1  # an input (or an intermediate value) is NaN or ±inf
NEEDS_REFERENCE = 2  # a case the kernel leaves to the reference (near-singular solve, pure rotation, …)
# homography_kernel.decompose
BAD_PIXELS = 3  # pixels not finite
COINCIDENT = 4  # the 4 points coincide
COLLINEAR = 5  # 3 of the 4 points are collinear
RANK_DEFICIENT = 6  # HᵀH has no positive middle eigenvalue
BEHIND = 7  # a point is behind one of the cameras
# planner_kernel.evaluate
BEHIND_DESIRED = 8  # a point is behind the desired camera
DESIRED_BEHIND_PLANE = 9  # the desired camera is behind the target plane
OUTSIDE_IMAGE = 10  # a desired feature is outside the image (φ undefined)
# tracking_kernel.evaluate_branch
NO_SOLUTION = 11  # no physically valid decomposition
NOT_A_ROTATION = 12  # α_1 ≤ 0 or the branch's R is not a rotation

__all__ = ["BAD_PIXELS", "BEHIND", "BEHIND_DESIRED", "COINCIDENT", "COLLINEAR", "DESIRED_BEHIND_PLANE",
           "NEEDS_REFERENCE", "NOT_A_ROTATION", "NOT_FINITE", "NO_SOLUTION", "OK", "OUTSIDE_IMAGE", "RANK_DEFICIENT"]
