"""CameraTwistToJointVelocity: commanded camera twist → limited joint commands for the arm."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ..robot.iiwa_model import JointLimits
from ..robot.joint_velocity import camera_jacobian, joint_velocity_bounds, solve_joint_velocity


class CameraTwistToJointVelocity(LeafSystem):
    """Samples the camera twist every ``period_s`` and turns it into joint commands.

    At each sample t_k: J(q_k) is the camera frame's Jacobian (Drake's
    ``CalcJacobianSpatialVelocity`` w.r.t. v, rows [ω; v] in frame C, reordered to the
    paper's [v; ω]) at the commanded posture q_k; q̇_k solves J q̇ = s V within the joint
    velocity limits (× ``velocity_fraction``) and the position limits shrunk by
    ``margin_rad`` (:func:`~nfvs_drake.joint_velocity.solve_joint_velocity`: damped least
    squares, null-space saturation, else uniform scaling); then q_{k+1} = q_k + h q̇_k. The
    box guarantees |q̇_i| ≤ limit_i and keeps q_k inside limit − margin. With ``q_nominal``
    the self-motion of the redundant arm is steered towards that posture in the null space of
    J (gain ``posture_gain`` 1/s), which keeps the joints away from their limits; the pull
    is off while the commanded twist is exactly zero, so a zero twist holds the whole arm.

    The joint reference is a first-order hold: over [t_k, t_k + h) the reference velocity
    goes linearly from q̇_{k−1} to q̇_k (constant reference acceleration (q̇_k − q̇_{k−1})/h),
    so q_d is C¹ and every reference velocity is a convex combination of limited commands
    (within the limits). With Drake's InverseDynamicsController and an exact model the arm
    then follows the reference exactly from rest, at the price of one period of delay — and
    the integrator is not kicked by a velocity step at every sample.

    Ports:
      input ``camera_twist`` (6: v_c m/s, ω_c rad/s in the camera frame).
      outputs ``desired_state`` (14: q_d rad, q̇_d rad/s), ``desired_acceleration`` (7,
      rad/s²), ``joint_velocity_command`` (7, rad/s: q̇_k), ``task_scale`` (1, s ∈ [0, 1]:
      share of the twist realised), ``requested_joint_speed_fraction`` (1: max_i
      |q̇_i|/limit_i of the unlimited damped-least-squares solution — above 1 means the
      limits did work).
    State: discrete groups ``q_k`` (7, rad: the commanded posture at the last sample),
    ``qdot_previous`` (7, rad/s: q̇_{k−1}), ``qdot_k`` (7, rad/s), ``sample_time`` (1, s: t_k),
    ``task_scale`` (1) and ``requested_joint_speed_fraction`` (1), all updated every
    ``period_s``; :meth:`state` returns them by name.
    """

    def __init__(self, control_plant, camera_frame, limits: JointLimits, q_initial, *, period_s: float = 0.005,
                 velocity_fraction: float = 1.0, margin_rad: float = 0.05, limit_time_constant_s: float = 0.25,
                 q_nominal=None, posture_gain: float = 1.0):
        super().__init__()
        if not period_s > 0:
            raise ValueError("period_s must be positive (s)")
        self.plant = control_plant
        self.frame = camera_frame
        self.limits = limits
        self.period = float(period_s)
        self.v_max = limits.velocity_radps * float(velocity_fraction)
        self.margin = float(margin_rad)
        self.tau = max(float(limit_time_constant_s), self.period)
        self._plant_context = control_plant.CreateDefaultContext()
        self.q_nominal = None if q_nominal is None else np.asarray(q_nominal, dtype=float).reshape(7)
        self.posture_gain = float(posture_gain)
        q0 = np.asarray(q_initial, dtype=float).reshape(7)
        if np.any(q0 < limits.lower_rad) or np.any(q0 > limits.upper_rad):
            raise ValueError("the initial joint configuration is outside the joint limits")
        self._twist = self.DeclareVectorInputPort("camera_twist", 6)
        self._groups = {name: self.DeclareDiscreteState(BasicVector(np.asarray(value, dtype=float)))
                        for name, value in [("q_k", q0), ("qdot_previous", np.zeros(7)), ("qdot_k", np.zeros(7)),
                                            ("sample_time", [0.0]), ("task_scale", [1.0]),
                                            ("requested_joint_speed_fraction", [0.0])]}
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)
        deps = {self.xd_ticket(), self.time_ticket()}
        xd = {self.xd_ticket()}
        self.DeclareVectorOutputPort("desired_state", 14, self._calc_desired_state, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort(
            "desired_acceleration", 7,
            lambda c, o: o.SetFromVector((self._group(c, "qdot_k") - self._group(c, "qdot_previous")) / self.period),
            prerequisites_of_calc=xd)
        for name, group, size in [("joint_velocity_command", "qdot_k", 7), ("task_scale", "task_scale", 1),
                                  ("requested_joint_speed_fraction", "requested_joint_speed_fraction", 1)]:
            self.DeclareVectorOutputPort(name, size, lambda c, o, g=group: o.SetFromVector(self._group(c, g)),
                                         prerequisites_of_calc=xd)

    def _group(self, context, name) -> np.ndarray:
        return context.get_discrete_state(self._groups[name]).value()

    def state(self, context) -> dict[str, np.ndarray]:
        """The discrete state by group name (copies)."""
        return {name: self._group(context, name).copy() for name in self._groups}

    def camera_jacobian(self, q) -> np.ndarray:
        """J (6×7) with rows [v; ω] of the camera frame in C (paper order)."""
        return camera_jacobian(self.plant, self._plant_context, self.frame, q)

    def _reference(self, x: dict, t):
        """(q_d, q̇_d) at time t from the state groups ``x`` (first-order hold)."""
        tau = t - x["sample_time"][0]
        a = (x["qdot_k"] - x["qdot_previous"]) / self.period
        return x["q_k"] + tau * x["qdot_previous"] + 0.5 * tau * tau * a, x["qdot_previous"] + tau * a

    def _calc_desired_state(self, context, output):
        # Evaluated at every derivative evaluation (it depends on time): the four groups it needs, uncopied.
        x = {name: self._group(context, name) for name in ("q_k", "qdot_previous", "qdot_k", "sample_time")}
        q, qd = self._reference(x, context.get_time())
        output.SetFromVector(np.concatenate([q, qd]))

    def _update(self, context, discrete_state):
        t = context.get_time()
        q, qd_prev = self._reference(self.state(context), t)
        V = self._twist.Eval(context)
        lo, hi = joint_velocity_bounds(q, self.limits.lower_rad, self.limits.upper_rad, self.v_max, self.margin,
                                       self.tau)
        # A zero twist (e.g. the hold while a marker is lost) stops the arm completely.
        moving = bool(np.any(V != 0.0))
        null = self.posture_gain * (self.q_nominal - q) if self.q_nominal is not None and moving else None
        sol = solve_joint_velocity(self.camera_jacobian(q), V, lo, hi, qdot_null=null)
        requested = float(np.max(np.abs(sol.requested) / self.limits.velocity_radps))
        for name, value in [("q_k", q), ("qdot_previous", qd_prev), ("qdot_k", sol.qdot), ("sample_time", [t]),
                            ("task_scale", [sol.task_scale]), ("requested_joint_speed_fraction", [requested])]:
            discrete_state.get_mutable_vector(self._groups[name]).SetFromVector(value)


__all__ = ["CameraTwistToJointVelocity"]
