"""CameraKinematics: a free-flying camera driven by its own twist (eq. 14, Appendix A)."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from ..core.camera_model import check_intrinsics, project_points_or_nan
from ..core.camera_pose import points_in_camera, pose_to_vector, unit_pose, vector_to_pose
from ..core.kernels import camera_kernel, kernels_enabled
from .cached_value import declare_object_cache


def _quat_multiply(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ])


def _quat_to_matrix(q) -> np.ndarray:
    """R_WC of a unit quaternion (w, x, y, z) — what RotationMatrix(Quaternion(q)) gives,
    without building pydrake objects per evaluation."""
    w, x, y, z = q
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ])


class CameraKinematics(LeafSystem):
    """Pose X_WC of a free-flying camera and the pinhole image of the target points.

    The input twist (v_c m/s, ω_c rad/s) is expressed in the camera frame C (the paper's F):
    ṗ_WC = R_WC v_c and Ṙ_WC = R_WC [ω_c]ₓ. A point fixed in the world then moves in C as
    ṁ̄ = −v_c + [m̄]ₓ ω_c (Appendix A), and R = R_CG obeys Ṙ = −[ω_c]ₓ R (eq. 14).

    Ports:
      input ``camera_twist`` (6: v_c then ω_c).
      outputs ``features`` (8, px: p_i = A m̄_i / z_i, eq. 8), ``camera_pose`` (7: unit
      quaternion w,x,y,z of R_WC then p_WC in m), ``point_depths`` (4, z_i in m).
    State: continuous (7) quaternion + position; the quaternion is renormalised on read
    and a stabilising term keeps its norm at 1.
    """

    def __init__(self, A, target_points_W, X_WC_initial: RigidTransform):
        super().__init__()
        self.A = check_intrinsics(A)
        self.points_W = np.asarray(target_points_W, dtype=float).reshape(-1, 3)
        self._twist = self.DeclareVectorInputPort("camera_twist", 6)
        self._compiled = kernels_enabled()  # core/kernels/camera_kernel.py; else the numpy below
        self.X_WC_initial = X_WC_initial
        self.DeclareContinuousState(BasicVector(pose_to_vector(X_WC_initial)))
        st = {self.xc_ticket()}
        # features: computed by the port itself (Drake caches it) — the one output every derivative
        # evaluation reads; the depths (read per step) come from the same kernel call made again.
        self.DeclareVectorOutputPort("features", 8, lambda c, o: o.SetFromVector(self._compute_view(c)[1]),
                                     prerequisites_of_calc=st)
        self._view = declare_object_cache(self, "camera view", self._compute_view, st)
        self.DeclareVectorOutputPort("camera_pose", 7, lambda c, o: o.SetFromVector(self._state(c)), prerequisites_of_calc=st)
        self.DeclareVectorOutputPort("point_depths", 4, lambda c, o: o.SetFromVector(self._view.Eval(c)[0][:, 2]),
                                     prerequisites_of_calc=st)

    def _state(self, context):
        return unit_pose(context.get_continuous_state_vector().CopyToVector())

    def _compute_view(self, context):
        return self.view_of_state(context.get_continuous_state_vector().CopyToVector())

    @property
    def compiled(self) -> bool:
        """Whether the compiled camera kernel computes the view and ẋ (else numpy)."""
        return self._compiled

    def view_of_state(self, x):
        """(m̄_i (4, 3) m, p̄ (8,) px) for the state ``x`` (7: quaternion, p_WC): the compiled
        kernel, or numpy."""
        if self._compiled:
            return camera_kernel.view(x, self.points_W, self.A)
        x = unit_pose(x)
        P = (self.points_W - x[4:7]) @ _quat_to_matrix(x[:4])  # m̄_i = R_WCᵀ (p_Wi − p_WC)
        return P, project_points_or_nan(self.A, P)

    def pose(self, context) -> RigidTransform:
        return vector_to_pose(context.get_continuous_state_vector().CopyToVector())

    def features(self, X_WC: RigidTransform) -> np.ndarray:
        """p̄ (8,), px. A point at or behind the camera yields NaN (the run monitor stops
        the simulation before such a value is used)."""
        return project_points_or_nan(self.A, points_in_camera(X_WC, self.points_W))

    def DoCalcTimeDerivatives(self, context, derivatives):
        x = context.get_continuous_state_vector().CopyToVector()
        derivatives.get_mutable_vector().SetFromVector(self.state_derivative(x, self._twist.Eval(context)))

    def state_derivative(self, x, twist) -> np.ndarray:
        """ẋ (7) of eq. (14) for the state ``x`` (7) and the twist (6: v_c m/s, ω_c rad/s)."""
        if self._compiled:
            return camera_kernel.derivative(x, twist)
        q = x[:4]
        v, w = twist[:3], twist[3:]
        R_WC = _quat_to_matrix(q / np.sqrt(q @ q))
        q_dot = 0.5 * _quat_multiply(q, np.concatenate([[0.0], w])) + 2.0 * (1.0 - q @ q) * q
        return np.concatenate([q_dot, R_WC @ v])


__all__ = ["CameraKinematics"]
