"""The fused free-flying loops (FreeFlyingServoLoop for NF, FreeFlyingBaselineLoop for IBVS,
PBVS and 2.5D) against the modular diagram they stand for (free-flying station + servo
controller joined by port name), with the continuous and the sampled (noisy) ideal camera:
the same runs, sample for sample — trajectories, every logged signal, branch switches,
statuses and metrics."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from nfvs_drake.builders import FusedServoLoop, ServoLoop, build_fused_loop, build_loop, fused_loop_applies, ports
from nfvs_drake.core.normal_estimator_model import STATE_SIZE
from nfvs_drake.runs import run
from nfvs_drake.scenarios import apply_overlay, get_scenario
from nfvs_drake.systems import frame_noise

# A board tilted 35° on which the first image's nearest-to-prior decomposition is the wrong
# one: one branch switch and a re-plan (the tilt35_wrong case of test_branch_and_statuses).
TILTED_WRONG_FIRST = """{name: tilt35_wrong, duration_s: 3.0,
  target: {pose: {rotation: !Rpy {deg: [29.1937165357866, 19.30613671421965, 0.0]}}},
  initial_camera_in_goal: {translation: [-0.013592331219376613, -0.019296612866379174, 0.044932944173096775],
                           rotation: !Rpy {deg: [-4.613709846615127, 0.17688766428700567, -6.0915235366881575]}}}"""
CALIBRATED_LIMITED = """{duration_s: 3.0, calibration: {focal_length_error: [0.03, -0.02],
  principal_point_offset_px: [3.0, -2.0]}, speed_limits: {planner_v_max_mps: 0.25, planner_omega_max_radps: 0.5,
  twist_v_max_mps: 0.1, twist_omega_max_radps: 0.3}}"""
# What the noisy campaigns use around a sampled camera (the paper's gains do not suit 30 Hz frames).
ROBOT_LIMITS = """{gains: {k2: 4.0e-05}, speed_limits: {planner_v_max_mps: 0.15, planner_omega_max_radps: 0.4,
  z1_star_max_m: 0.6, twist_v_max_mps: 0.3, twist_omega_max_radps: 0.8}}"""


def _limited(name, overlay):
    """Built-in ``name`` with the campaigns' robot-like limits (ROBOT_LIMITS), then ``overlay``."""
    return apply_overlay(apply_overlay(get_scenario(name), ROBOT_LIMITS), overlay)


def _noisy_tilted():
    s = apply_overlay(apply_overlay(get_scenario("task4"), TILTED_WRONG_FIRST), ROBOT_LIMITS)
    return apply_overlay(s, "{duration_s: 1.5, camera: {pixel_noise_px: 0.2, noise_seed: 3}}")


CASES = {
    "task4": lambda: get_scenario("task4"),
    "branch switch and re-plan": lambda: apply_overlay(get_scenario("task4"), TILTED_WRONG_FIRST),
    "calibration error, time scaling, saturation": lambda: apply_overlay(get_scenario("task4"), CALIBRATED_LIMITED),
    "self-occlusion ending": lambda: get_scenario("rot180"),
    "no phi hold, short": lambda: apply_overlay(get_scenario("task3"), "{duration_s: 0.5, planner_phi_hold: 0.0}"),
    "sampled noisy camera, branch switches": _noisy_tilted,
    "workspace bound ending, periodic log": lambda: apply_overlay(
        get_scenario("rot160"), "{workspace_max_distance_m: 0.45, log_period_s: 0.02}"),
    "sampled camera, no noise": lambda: _limited("task1", "{duration_s: 3.0, camera: {sampled: true}}"),
    # The baselines (FreeFlyingBaselineLoop): the noise sweep's cells, a continuous camera with
    # saturation, and a sampled board with a lens.
    "ibvs, sampled noisy camera": lambda: _limited(
        "task4", "{controller: ibvs, camera: {pixel_noise_px: 0.5, noise_seed: 5, frame_rate_hz: 30.0}}"),
    "pbvs, continuous, saturated": lambda: apply_overlay(get_scenario("task2"), "{controller: pbvs, duration_s: 4.0,"
                                                         " speed_limits: {twist_v_max_mps: 0.05}}"),
    "2.5d, sampled noisy camera with a lens": lambda: _limited(
        "task1", "{controller: 2.5d, duration_s: 3.0, camera: {sampled: true, pixel_noise_px: 0.3,"
                 " distortion_model: plumb_bob, distortion_coefficients: [-0.2, 0.05, 0.0, 0.0, 0.0]}}"),
    "ibvs, noisy camera with the Kalman filter": lambda: _limited(
        "task4", "{controller: ibvs, duration_s: 4.0, measurement_filter: {kind: kalman},"
                 " camera: {pixel_noise_px: 0.5, noise_seed: 2, frame_rate_hz: 30.0}}"),
    # Tag boards: the N-point fit, frames refused (dropped tags, a noisy fit) held with the camera
    # stopped — the modular FrameSampleHold and TwistHold.
    "nf, noisy board with tag dropout": lambda: _limited(
        "task4", "{duration_s: 3.0, target: {kind: apriltag_board}, camera: {sampled: true, pixel_noise_px: 0.5,"
                 " noise_seed: 4, tag_dropout: 0.3}}"),
    "ibvs, noisy board with tag dropout": lambda: _limited(
        "task4", "{controller: ibvs, duration_s: 3.0, target: {kind: apriltag_board}, camera: {sampled: true,"
                 " pixel_noise_px: 1.0, noise_seed: 6, tag_dropout: 0.3}}"),
    "pbvs, noisy board with tag dropout and the Kalman filter": lambda: _limited(
        "task4", "{controller: pbvs, duration_s: 3.0, target: {kind: apriltag_board}, measurement_filter: {kind: kalman},"
                 " camera: {sampled: true, pixel_noise_px: 0.5, noise_seed: 8, tag_dropout: 0.3}}"),
    # NF with the Kalman filter: the filter's update reads the twist after a re-plan and before the
    # branch decision of its step start (the modular phases).
    "nf, noisy camera with the Kalman filter, branch switches": lambda: apply_overlay(
        _noisy_tilted(), "{duration_s: 2.5, measurement_filter: {kind: kalman}}"),
    "nf, noisy board with tag dropout and the Kalman filter": lambda: _limited(
        "task4", "{duration_s: 3.0, target: {kind: apriltag_board}, measurement_filter: {kind: kalman},"
                 " camera: {sampled: true, pixel_noise_px: 0.5, noise_seed: 9, tag_dropout: 0.3}}"),
    "ibvs desired interaction, goal depths": lambda: apply_overlay(
        get_scenario("rot160"), "{controller: ibvs, duration_s: 3.0, baseline: {ibvs_interaction: desired,"
                                " ibvs_depth: goal}}"),
}
TIMING = {"wall_time_s", "realtime_factor"}


@pytest.fixture(scope="module", params=sorted(CASES))
def both(request):
    s = CASES[request.param]()
    return run(s, progress=False), run(s, progress=False, build=build_loop)


def test_run_simulates_the_fused_loop_where_it_applies(both):
    fused, modular = both
    assert isinstance(fused.loop, FusedServoLoop) and isinstance(modular.loop, ServoLoop)


def test_the_fused_loop_logs_exactly_what_the_modular_loop_logs(both):
    fused, modular = both
    assert fused.logs.keys() == modular.logs.keys()
    for name, values in modular.logs.items():
        assert fused.logs[name].shape == values.shape, name
        assert np.array_equal(fused.logs[name], values, equal_nan=True), name


def test_the_fused_loop_ends_and_scores_as_the_modular_loop(both):
    fused, modular = both
    assert (fused.status, fused.message) == (modular.status, modular.message)
    assert fused.metrics.keys() == modular.metrics.keys()
    for key, value in modular.metrics.items():
        if key not in TIMING:
            assert fused.metrics[key] == value or (value != value and fused.metrics[key] != fused.metrics[key]), key


def test_the_cases_cover_a_switch_saturation_and_a_failure(both):
    fused, _ = both
    name = fused.scenario.name
    if name == "tilt35_wrong" and fused.scenario.camera.pixel_noise_px == 0:
        assert len(fused.metrics["branch_switches"]) == 1 and fused.status == "converged"
    camera = fused.scenario.camera
    points = fused.scenario.target.kind == "points" and fused.scenario.camera.distortion_model == "none"
    if fused.scenario.measures_at_frame_rate() and points:  # held frames at 30 Hz, frame k with noise(k)
        measured, true, t = fused.logs["measured_features"], fused.logs["features"], fused.logs["t"]
        np.testing.assert_array_equal(measured[0], true[0] + frame_noise(camera.noise_seed, 0, camera.pixel_noise_px))
        checked = 0
        for i in range(1, len(t)):  # after t_k (steps end at the frame times) the camera holds frame k
            k = int(np.ceil(t[i] * camera.frame_rate_hz - 1e-9)) - 1
            at_t_k = np.flatnonzero(np.isclose(t, k / camera.frame_rate_hz, rtol=0.0, atol=1e-9))
            expected = true[at_t_k[-1]] + frame_noise(camera.noise_seed, k, camera.pixel_noise_px)
            assert np.array_equal(measured[i], expected), (i, t[i], k)
            checked += 1
        assert checked > 20
        if camera.pixel_noise_px > 0 and fused.scenario.controller == "nf":  # the filter smooths one away
            filtered = fused.scenario.measurement_filter.kind != "none"
            assert len(fused.metrics["branch_switches"]) > (0 if filtered else 1)
    if camera.tag_dropout > 0:  # frames were refused: the camera stood still on them
        stopped = np.all(fused.logs["applied_camera_twist"] == 0.0, axis=1)
        assert 3 <= stopped.sum() < len(stopped) // 2, stopped.sum()
    if name == "rot180":
        assert fused.status == "self_occlusion"
    if fused.scenario.workspace_max_distance_m > 0:
        assert fused.status == "workspace_exceeded" and np.allclose(np.diff(fused.logs["t"])[:-1], 0.02)
    limits = fused.scenario.speed_limits
    if limits.twist_v_max_mps == 0.1:  # CALIBRATED_LIMITED: time-scaled, the twist saturated at times
        assert np.min(fused.logs["time_scaling"]) < 1.0
        v = np.linalg.norm(fused.logs["applied_camera_twist"][:, :3], axis=1)
        assert limits.twist_v_max_mps * (1 - 1e-9) < np.max(v) <= limits.twist_v_max_mps * (1 + 1e-9)


@pytest.mark.parametrize("overlay", ["{}", "{controller: ibvs}", "{controller: 2.5d}",
                                     "{controller: pbvs, measurement_filter: {kind: kalman}, camera: {sampled: true}}",
                                     "{measurement_filter: {kind: kalman}, camera: {sampled: true}}"])
def test_the_fused_loop_exports_the_modular_loop_s_port_names(overlay):
    s = apply_overlay(get_scenario("task4"), overlay)
    fused, modular = build_fused_loop(s, log=False), build_loop(s, log=False)
    names = {fused.diagram.get_output_port(i).get_name() for i in range(fused.diagram.num_output_ports())}
    expected = {modular.diagram.get_output_port(i).get_name() for i in range(modular.diagram.num_output_ports())}
    assert expected <= names and names - expected == {FusedServoLoop.record_port_name}
    for name in expected:
        assert fused.diagram.GetOutputPort(name).size() == modular.diagram.GetOutputPort(name).size(), name
    # At initialisation both give the same values on every port (the planner's plan of the first image).
    contexts = []
    for loop in (fused, modular):
        sim = Simulator(loop.diagram)
        sim.Initialize()
        contexts.append((loop.diagram, sim.get_context()))
    for name in expected:
        values = [d.GetOutputPort(name).Eval(c) for d, c in contexts]
        assert np.array_equal(values[0], values[1], equal_nan=True), name


@pytest.mark.parametrize("overlay, reason", [
    ("{robot: {kind: iiwa}}", "iiwa"), ("{controller: ibvs, baseline: {ibvs_depth: 'true'}}", "ground truth"),
    ("{camera: {kind: rendered}}", "rendered camera"),
])
def test_other_loops_are_modular_and_the_fused_builder_says_so(overlay, reason):
    s = apply_overlay(get_scenario("task4"), overlay)
    assert not fused_loop_applies(s)
    with pytest.raises(ValueError, match="build it with build_loop"):
        build_fused_loop(s)


def test_a_fused_run_keeps_its_branch_log_and_handles():
    s = apply_overlay(get_scenario("task4"), TILTED_WRONG_FIRST)
    loop = build_fused_loop(s)
    sim = Simulator(loop.diagram)
    sim.Initialize()
    sim.AdvanceTo(0.05)
    log = loop.branch_log(sim.get_context())
    assert len(log.switches) == 1 and log.switches[0].reason == "drift"
    assert loop.planner.log_record_layout and loop.controller.log_record_layout and loop.detector is None
    assert loop.diagram.GetOutputPort(ports.FEATURES_VALID).Eval(sim.get_context())[0] == 1.0


def _state(context):
    """Every state variable of a root Context: continuous, then each discrete group, in order."""
    discrete = context.get_discrete_state()
    return np.concatenate([context.get_continuous_state_vector().CopyToVector()]
                          + [discrete.get_vector(i).value() for i in range(discrete.num_groups())])


@pytest.mark.parametrize("sampled", [False, True], ids=["continuous", "sampled noisy"])
def test_the_fused_and_modular_states_agree_at_every_instant_around_a_re_plan(sampled):
    """Beyond the logged signals: the discrete states the events keep (the normal the planner
    plans with, switches seen, the branch in use, the switch count, the planner's n* at the
    last decision; the held frame and Υ_d when sampled) — each step's two events and the
    frame updates in the modular order."""
    s = _noisy_tilted() if sampled else apply_overlay(get_scenario("task4"), TILTED_WRONG_FIRST)
    sims, loops = [], (build_fused_loop(s, log=False), build_loop(s, log=False))
    for loop in loops:
        sim = Simulator(loop.diagram)
        sim.get_mutable_context().SetAccuracy(s.simulator.accuracy)
        sim.get_mutable_integrator().set_target_accuracy(s.simulator.accuracy)
        sim.Initialize()
        sims.append(sim)
    for t in (0.0, 0.005, 0.0155, 0.0156, 0.0157, 0.02, 1 / 30, 0.1, 1.0):
        for sim in sims:
            sim.AdvanceTo(t)
        fused, modular = (_state(sim.get_context()) for sim in sims)
        k = 11 + STATE_SIZE  # planner (n*, seen) and controller (branch, count, plan seen, n* estimator)
        if sampled:  # the modular groups: the station's frame hold, planner, controller, the Υ_d hold
            # (the fused loop keeps the frame hold's ``valid`` last; the Υ_d hold's is always 1)
            fused = np.concatenate([fused[:14], fused[14 + k:14 + k + 9], fused[14 + k + 16:], fused[14:14 + k],
                                    fused[14 + k + 9:14 + k + 16]])
            assert modular[14 + 10 + k + 7] == 1.0, t
            modular = np.delete(modular, 14 + 10 + k + 7)
        assert fused.shape == modular.shape == (14 + k + (17 if sampled else 0),)
        assert np.array_equal(fused, modular, equal_nan=True), t
        # and the witness that ends a step when the branch in use becomes invalid
        witness = [loops[0].system._branch_margin(loops[0].system.GetMyContextFromRoot(sims[0].get_context())),
                   loops[1].controller._branch_margin(loops[1].controller.GetMyContextFromRoot(sims[1].get_context()))]
        assert witness[0] == witness[1] and (t == 0.0 or sampled or witness[0] != 1.0), t


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.asarray(a).shape == np.asarray(b).shape and np.array_equal(a, b, equal_nan=True)
    return a == b or (a != a and b != b)


@pytest.mark.parametrize("case", ["branch switch and re-plan", "sampled noisy camera, branch switches",
                                  "nf, noisy camera with the Kalman filter, branch switches",
                                  "nf, noisy board with tag dropout"])
def test_the_compiled_step_end_evaluation_is_the_python_one_bit_for_bit(monkeypatch, case):
    """At every evaluation of a run that the compiled path answers (``loop_kernel.nf_evaluation``):
    the same LoopEvaluation as the Python path (each kernel called from Python, the decomposition
    made afresh) — every field, the planner's and the law's, the two records, ẋ — and the
    decomposition it leaves in the estimator's memo for the witness and the decision."""
    from nfvs_drake.systems.free_flying_servo_loop import FreeFlyingServoLoop
    from nfvs_drake.systems.servo_loop_state import CAMERA
    evaluate, checked = FreeFlyingServoLoop.evaluate, []

    def checking(self, context):
        before = self._memo
        e = evaluate(self, context)
        if e.x_dot is None or (before is not None and before[1] is e):
            return e
        constants, memo, recent = self._kernel_constants, self._memo, dict(self.controller.estimator._recent)
        self._kernel_constants, self._memo = None, None
        self.controller.estimator._recent.clear()
        try:
            py = evaluate(self, context)
        finally:
            self._kernel_constants, self._memo = constants, memo
            self.controller.estimator._recent.update(recent)
        for name in ("x", "points_C", "features", "measured", "filtered", "nstate", "valid", "applied", "n_star"):
            assert _same(getattr(e, name), getattr(py, name)), name
        for field in ("upsilon_d", "upsilon_d_dot", "features", "phi", "scale", "v_cd", "omega_cd", "gamma_d", "stall"):
            assert _same(getattr(e.plan, field), getattr(py.plan, field)), field
        for field in type(e.law).__slots__:
            assert _same(getattr(e.law, field), getattr(py.law, field)), field
        assert _same(self._planner_record(e), self._planner_record(py))
        assert _same(self._controller_record(e), self._controller_record(py))
        x_dot = np.concatenate([self.camera.state_derivative(py.x[CAMERA], py.applied), py.plan.upsilon_d_dot,
                                [py.law.z1_hat_dot]])
        assert _same(e.x_dot, x_dot)
        memo, fresh = self.controller.estimator.decomposition(e.filtered), \
            self.controller.estimator.plausible_decomposition(e.filtered)
        for field in ("G", "H", "alphas", "gamma"):
            assert _same(getattr(memo, field), getattr(fresh, field)), field
        assert len(memo.solutions) == len(fresh.solutions)
        for a, b in zip(memo.solutions, fresh.solutions):
            assert all(_same(getattr(a, f), getattr(b, f)) for f in ("R", "t", "n_star", "margin"))
        checked.append(context.get_time())
        return e

    monkeypatch.setattr(FreeFlyingServoLoop, "evaluate", checking)
    r = run(CASES[case](), progress=False)
    assert r.status.value in ("converged", "timeout") and len(checked) > 100, r.message
