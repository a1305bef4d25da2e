"""IiwaPositionCommander: commanded camera twist → safe joint position commands for a real iiwa."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ..kinds import StrKind
from ..robot.iiwa_model import JointLimits
from ..robot.joint_velocity import camera_jacobian, joint_velocity_bounds, solve_joint_velocity
from .lcm_inbox import LINK


class CommanderMode(StrKind):
    WAITING = "waiting"  # no status yet: nothing is commanded
    START_GUARD = "start_guard"  # statuses arrive; no command within the driver's start guard
    RUNNING = "running"  # commands follow the twist
    HOLDING = "holding"  # commands hold the last measured position; the run ends


class HoldReason(StrKind):
    NONE = "none"
    STATUS_TIMEOUT = "status_timeout"  # no status for status_timeout_s: hardware_timeout
    IMAGE_TIMEOUT = "image_timeout"  # no image for image_timeout_s: features_lost
    STOP_REQUESTED = "stop_requested"  # SIGINT / SIGTERM, or the run's end


MODES = list(CommanderMode)
REASONS = list(HoldReason)


class IiwaPositionCommander(LeafSystem):
    """Every control period h (``period_s``) turns the commanded camera twist into the next
    joint position command, with the safety rules a real arm needs:

    - nothing is commanded before the first status, nor within ``start_guard_s`` of it
      (drake-iiwa-driver aborts on a command within 250 ms); the first command is the
      measured position;
    - q̇ solves J(q) q̇ = s V (J: the camera frame's Jacobian at the commanded posture,
      paper order [v; ω]) within the joint-velocity limits × ``velocity_fraction`` and the
      position limits shrunk by ``margin_rad`` (as CameraTwistToJointVelocity), with the
      null-space pull to ``q_nominal``; the change of q̇ is then scaled uniformly to
      |Δq̇_i| ≤ ``acceleration_limit`` · h;
    - the command q_k+1 = q_k + Δt q̇ (Δt: the clock time since the previous command, h
      when on time, at most 3h) stays within ``reach_periods`` × h × the model's
      velocity limit of the measured position (default 2: the measurement is up to one
      period old when it is read, and the command takes one period to apply — so the command
      is one period of the velocity limit beyond where the arm can be): that bound is part
      of the solver's box (the camera then moves in the commanded direction, slower), and a
      final clamp (counted in ``clamped``) and the position limits guarantee it whatever the
      acceleration limit did. The clamp scales the period's whole step (the direction kept);
      a late status that shows the arm behind an earlier command (beyond the bound already)
      holds that joint's command where it is — the step stops — rather than pulling it back;
    - q̇ is solved every ``solve_every``-th period (the scenario's ``robot.control_period_s``,
      as the simulated station converts the twist) and held in between; the clamps and the
      watchdogs run every period;
    - watchdogs: a status older than ``status_timeout_s`` or an image older than
      ``image_timeout_s`` (ages on the drain grid: whole periods, half a period of
      tolerance for the drains' jitter) at the inbox's latch (arrival and latch times from its ``link``, on
      ``clock()``: a slow computation between the latch and this update is not a silent
      robot), or :meth:`request_hold`, switch to HOLDING: the command becomes the last
      measured position and stays there, ``hold_reason`` says why.

    Ports:
      inputs ``camera_twist`` (6: v_c m/s, ω_c rad/s), ``position_measured`` (7, rad, from
      IiwaStatusReceiver), ``link`` (8, the LcmInbox's).
      outputs ``position`` (7, rad: the command), ``publish`` (1: 1 once commands may be
      sent), ``mode`` (1: index in MODES), ``hold_reason`` (1: index in REASONS),
      ``joint_velocity_command`` (7, rad/s), ``desired_state`` (14: the command and q̇, as the
      simulated station's CameraTwistToJointVelocity gives them), ``task_scale`` (1: share of
      the twist realised at the last solve), ``requested_joint_speed_fraction`` (1: max_i
      |q̇_i|/limit_i of the unlimited solution), ``clamped`` (1: commands limited by the
      measured-position clamp so far).
    State: discrete ``mode``, ``hold_reason``, ``q_command`` (7), ``qdot`` (7),
    ``first_status_at`` (1, s of ``clock``), ``clamped`` (1), ``ticks`` (1: running periods),
    ``last_at`` (1, s of ``clock``: the last running period), ``task_scale`` (1),
    ``requested_joint_speed_fraction`` (1). ``publish`` and ``desired_state`` are computed
    from the state; every other output is a state group.

    ``clock()`` is the bus's drain time (:class:`~nfvs_drake.systems.message_bus.MessageBus`):
    the inbox drains just before this update, so every reading within a period is the same
    time, and the commands are a function of the messages and of their drain times.
    """

    def __init__(self, control_plant, camera_frame, limits: JointLimits, *, period_s: float, clock,
                 start_guard_s: float, status_timeout_s: float, image_timeout_s: float, acceleration_limit: float,
                 reach_periods: float = 2.0, solve_every: int = 1, velocity_fraction: float = 1.0,
                 margin_rad: float = 0.05, q_nominal=None, posture_gain: float = 1.0):
        super().__init__()
        self.plant, self.frame, self.limits, self.clock = control_plant, camera_frame, limits, clock
        self._plant_context = control_plant.CreateDefaultContext()
        self.h = float(period_s)
        self.start_guard_s, self.status_timeout_s, self.image_timeout_s = start_guard_s, status_timeout_s, image_timeout_s
        self.a_max = float(acceleration_limit)
        self.reach_periods = float(reach_periods)
        self.solve_every = max(1, int(solve_every))
        self.v_max = limits.velocity_radps * float(velocity_fraction)
        self.margin = float(margin_rad)
        self._inner_lower, self._inner_upper = limits.lower_rad + self.margin, limits.upper_rad - self.margin
        self._reach = limits.velocity_radps * self.h * self.reach_periods  # rad: how far a command may lead the arm
        self.q_nominal = None if q_nominal is None else np.asarray(q_nominal, dtype=float).reshape(7)
        self.posture_gain = float(posture_gain)
        self._hold_request: HoldReason | None = None
        self._twist = self.DeclareVectorInputPort("camera_twist", 6)
        self._q_measured = self.DeclareVectorInputPort("position_measured", 7)
        self._link = self.DeclareVectorInputPort("link", len(LINK))
        self._groups = {name: self.DeclareDiscreteState(BasicVector(np.asarray(value, dtype=float)))
                        for name, value in [("mode", [0.0]), ("hold_reason", [0.0]), ("q_command", np.zeros(7)),
                                            ("qdot", np.zeros(7)), ("first_status_at", [-1.0]), ("clamped", [0.0]),
                                            ("ticks", [0.0]), ("last_at", [-1.0]), ("task_scale", [1.0]),
                                            ("requested_joint_speed_fraction", [0.0])]}
        self.DeclarePeriodicDiscreteUpdateEvent(self.h, 0.0, self._update)
        # The outputs that are a state group are state output ports (no Python call to read one).
        for name, group in [("position", "q_command"), ("mode", "mode"), ("hold_reason", "hold_reason"),
                            ("joint_velocity_command", "qdot"), ("clamped", "clamped"), ("task_scale", "task_scale"),
                            ("requested_joint_speed_fraction", "requested_joint_speed_fraction")]:
            self.DeclareStateOutputPort(name, self._groups[group])
        xd = {self.xd_ticket()}
        self.DeclareVectorOutputPort("desired_state", 14, lambda c, o: o.SetFromVector(
            np.concatenate([self._value(c, "q_command"), self._value(c, "qdot")])), prerequisites_of_calc=xd)
        self.DeclareVectorOutputPort("publish", 1, lambda c, o: o.SetFromVector(
            [1.0 if self._value(c, "mode")[0] >= MODES.index(CommanderMode.RUNNING) else 0.0]),
            prerequisites_of_calc=xd)

    def _value(self, context, name) -> np.ndarray:
        return context.get_discrete_state(self._groups[name]).value()

    def state(self, context) -> dict:
        """The discrete state by group name (copies), with ``mode`` / ``hold_reason`` as names."""
        x = {name: self._value(context, name).copy() for name in self._groups}
        x["mode"], x["hold_reason"] = MODES[int(x["mode"][0])], REASONS[int(x["hold_reason"][0])]
        return x

    def request_hold(self, reason: HoldReason = HoldReason.STOP_REQUESTED) -> None:
        """Hold at the next control period (thread- and signal-safe: only sets a flag)."""
        self._hold_request = HoldReason(reason)

    def _update(self, context, discrete_state):
        # Drake hands the update the current discrete state: only the groups that change are written.
        xd = context.get_discrete_state()
        groups = self._groups
        mode = start = MODES[int(xd.value(groups["mode"])[0])]
        link = self._link.Eval(context)
        now = self.clock()
        if mode == CommanderMode.HOLDING:
            return  # the hold command stays
        if link[LINK["status_count"]] < 1:
            return  # WAITING: nothing to command from
        q_meas = np.array(self._q_measured.Eval(context), dtype=float)
        new = {}
        if mode == CommanderMode.WAITING:
            new["first_status_at"] = [link[LINK["first_status_at"]]]
            mode = CommanderMode.START_GUARD
        reason = self._watchdog(link, now) if mode == CommanderMode.RUNNING else None
        if mode == CommanderMode.START_GUARD:
            new["q_command"], new["qdot"] = q_meas, np.zeros(7)
            first = new["first_status_at"][0] if "first_status_at" in new else xd.value(groups["first_status_at"])[0]
            if now - first >= self.start_guard_s:
                mode = CommanderMode.RUNNING  # this period's command is the measured position
                new["last_at"] = [now]
        elif reason is not None:
            mode, new["hold_reason"] = CommanderMode.HOLDING, [REASONS.index(reason)]
            new["q_command"], new["qdot"] = q_meas, np.zeros(7)
        else:
            ticks, last_at = xd.value(groups["ticks"])[0], xd.value(groups["last_at"])[0]
            solve = int(ticks) % self.solve_every == 0
            # The command advances by the clock time since the last one (h when on time): a
            # late period (a slow computation) then neither stalls the arm nor, followed by a
            # quick catch-up, sends it several periods' motion at once.
            dt = min(max(now - last_at, 0.0), 3 * self.h) if last_at >= 0 else self.h  # np.clip's values
            new["q_command"], new["qdot"], clamped, solved = self._step(
                xd.value(groups["q_command"]).copy(), xd.value(groups["qdot"]).copy(), q_meas,
                self._twist.Eval(context) if solve else None, dt)
            if solved is not None:
                new["task_scale"], new["requested_joint_speed_fraction"] = [solved.task_scale], [
                    float(np.max(np.abs(solved.requested) / self.limits.velocity_radps))]
            if clamped:
                new["clamped"] = xd.value(groups["clamped"]) + 1.0
            new["ticks"], new["last_at"] = [ticks + 1.0], [now]
        if mode != start:
            new["mode"] = [MODES.index(mode)]
        for name, value in new.items():
            discrete_state.set_value(groups[name], value)

    def _watchdog(self, link, now: float) -> HoldReason | None:
        # Ages at the latch, when the inbox had just drained the bus: a late computation in
        # this process (between the latch and this update) is not the robot falling silent.
        latched = link[LINK["latched_at"]]
        if self._hold_request is not None:
            return self._hold_request
        # Ages are read on the drain grid (every period h): a message's arrival is stamped with
        # the drain that took it, so an age is a whole number of periods plus the drains'
        # jitter. Half a period of tolerance makes "older than n periods" mean n whole periods
        # whatever µs of jitter the clock shows (in lockstep the grid is exact; without it a real-
        # time run held one period earlier than lockstep did on the same silence).
        grid = 0.5 * self.h
        if latched - link[LINK["status_received_at"]] > self.status_timeout_s + grid:
            return HoldReason.STATUS_TIMEOUT
        if link[LINK["image_count"]] < 1 or latched - link[LINK["image_received_at"]] > self.image_timeout_s + grid:
            return HoldReason.IMAGE_TIMEOUT
        return None

    def _step(self, q, qdot_previous, q_meas, V, dt: float):
        """(q_next, q̇, clamped, solution) of one control period of clock time ``dt`` (see the
        class docstring); ``V`` None: keep q̇ (between solves), only the clamps apply (solution None)."""
        lim = self.limits
        reach = self._reach
        if V is None:
            return (*self._clamp(q, q + dt * qdot_previous, q_meas, reach, dt), None)
        lo, hi = joint_velocity_bounds(q, lim.lower_rad, lim.upper_rad, self.v_max, self.margin, 0.25)
        # The reach rule as a velocity box, so that the solver keeps the twist's direction (it
        # scales the whole motion down) rather than a clip bending it joint by joint.
        lo_reach, hi_reach = (q_meas - reach - q) / self.h, (q_meas + reach - q) / self.h
        if (lo_reach <= 0.0).all() and (hi_reach >= 0.0).all():  # 0 stays inside: the solver's premise
            lo, hi = np.maximum(lo, lo_reach), np.minimum(hi, hi_reach)
        moving = bool((V != 0.0).any())
        null = self.posture_gain * (self.q_nominal - q) if self.q_nominal is not None and moving else None
        sol = solve_joint_velocity(camera_jacobian(self.plant, self._plant_context, self.frame, q), V, lo, hi,
                                   qdot_null=null)
        change = sol.qdot - qdot_previous
        worst = float(np.max(np.abs(change)))
        step = min(1.0, self.a_max * self.h / worst) if worst > 0 else 1.0
        return (*self._clamp(q, q + dt * (qdot_previous + step * change), q_meas, reach, dt), sol)

    def _clamp(self, q, q_next, q_meas, reach, dt: float):
        lim = self.limits
        # np.minimum(np.maximum(·)) is np.clip's arithmetic, without its Python wrapper's cost
        inside = np.minimum(np.maximum(q_next, self._inner_lower), self._inner_upper)
        lo, hi = q_meas - reach, q_meas + reach
        bounded = np.minimum(np.maximum(inside, lo), hi)
        clamped = bool((bounded != inside).any())
        if clamped:
            bounded = self._scaled_step(q, inside, lo, hi)
        q_next = np.minimum(np.maximum(bounded, lim.lower_rad), lim.upper_rad)  # never beyond a limit, whatever was measured
        return q_next, (q_next - q) / dt if dt > 0 else np.zeros_like(q), clamped

    @staticmethod
    def _scaled_step(q, q_next, lo, hi) -> np.ndarray:
        """The reach clamp: the largest share α ∈ [0, 1] of the step q → ``q_next`` that keeps
        every joint within [lo, hi] (the measured position ± the reach), or where the previous
        command ``q`` is already beyond that box (a late status: the arm is farther along than it
        shows) within its own side of it — the whole step scaled, so the camera keeps its
        direction, slower or stopped, and a stale measurement never pulls the command back
        (clipping joint by joint bent the motion and reversed it: the target left the view)."""
        step = q_next - q
        upper, lower = np.maximum(hi, q) - q, np.minimum(lo, q) - q  # room ahead (≥ 0) and behind (≤ 0)
        share = np.ones_like(q)
        ahead, behind = step > 0, step < 0
        share[ahead] = upper[ahead] / step[ahead]
        share[behind] = lower[behind] / step[behind]
        return q + float(np.clip(np.min(share), 0.0, 1.0)) * step


__all__ = ["CommanderMode", "HoldReason", "IiwaPositionCommander", "MODES", "REASONS"]
