"""The compiled kernels (numba) against the readable numpy reference they restate:
≤ 1e-12 relative on random states, at θ ≈ 0 and θ ≈ π, and on near-degenerate
homographies; the systems fall back to the reference where the kernel leaves a case to it."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from helpers import random_rotation, random_views
from nfvs_drake.builders import build_loop, build_run_loop
from nfvs_drake.builders.servo_controller import make_planner
from nfvs_drake.core import rotations
from nfvs_drake.core.camera_model import intrinsic_matrix, project_points, project_points_or_nan
from nfvs_drake.core.homography_estimator import HomographyEstimator
from nfvs_drake.core.kernels import camera_kernel, loop_kernel, rotation_kernels, tracking_kernel, warm_up
from nfvs_drake.core.pose_image_map import PoseImageMap
from nfvs_drake.core.time_scaling import SpeedLimits
from nfvs_drake.core.tracking_law import TrackingGains, tracking_law
from nfvs_drake.runs import run
from nfvs_drake.scenarios import get_scenario
from nfvs_drake.systems import controller as controller_module
from nfvs_drake.systems.camera_kinematics import _quat_to_matrix
from nfvs_drake.vision.marker_detection import MarkerDetector
from nfvs_drake.vision.target_board import MARKER_COLORS

A = intrinsic_matrix()


def _rel(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b))))


def _thetas(rng):
    out = [rng.normal(size=3) * s for s in (1e-7, 1e-5, 1e-3, 0.3, 1.0, 2.0) for _ in range(20)]
    for gap in (0.0, 1e-9, 1e-6, 1e-4, 2e-3):  # θ ≈ π from below
        for _ in range(10):
            mu = rng.normal(size=3)
            out.append((np.pi - gap) * mu / np.linalg.norm(mu))
    return out


def test_rotation_kernels_match_the_reference_near_0_and_pi():
    rng = np.random.default_rng(3)
    for th in _thetas(rng):
        R_ref = rotations.rotation_from_axis_angle(th)
        assert _rel(rotation_kernels.rotation_from_axis_angle(th), R_ref) <= 1e-12
        assert _rel(rotation_kernels.l_omega_inverse(th), rotations.l_omega_inverse(th)) <= 1e-12
        assert _rel(rotation_kernels.axis_angle_from_rotation(R_ref), rotations.axis_angle_from_rotation(R_ref)) <= 1e-12
        assert rotation_kernels.is_rotation(R_ref)
    assert not rotation_kernels.is_rotation(np.diag([1.0, 1.0, -1.0]))


def _solution_sets_agree(a, b, tol):
    assert len(a.solutions) == len(b.solutions)
    for sa in a.solutions:  # the same set, whatever the order
        sb = min(b.solutions, key=lambda s: np.linalg.norm(s.n_star - sa.n_star))
        assert _rel(sa.n_star, sb.n_star) <= tol and _rel(sa.R, sb.R) <= tol and _rel(sa.t, sb.t) <= tol
        assert abs(sa.margin - sb.margin) <= tol  # the visibility margin, for the same pixels


def _pair(goal_pixels, n_prior):
    compiled = HomographyEstimator(goal_pixels, A, n_prior)
    reference = HomographyEstimator(goal_pixels, A, n_prior)
    reference._compiled = False
    assert compiled._compiled
    return compiled, reference


def test_homography_kernel_matches_the_reference_on_random_views():
    for tgt, _, _, _, p in random_views(A, 300, seed=11, rotation_scale=0.6):
        comp, ref = _pair(tgt.goal_pixels, tgt.n_star)
        a, b = comp.estimate(p), ref.estimate(p)
        assert min(_rel(a.G, b.G), _rel(a.G, -b.G)) <= 1e-12  # G's sign is arbitrary
        assert _rel(a.H, b.H) <= 1e-12 and _rel(a.alphas, b.alphas) <= 1e-12
        assert _rel(a.R, b.R) <= 1e-12 and _rel(a.n_star, b.n_star) <= 1e-12
        _solution_sets_agree(a, b, 1e-12)


@pytest.mark.parametrize("translation", [1e-2, 1e-3, 1e-4])
def test_homography_kernel_near_a_pure_rotation(translation):
    """Small translations: σ1² − σ3² shrinks with ‖t‖ and the decomposition's own condition
    grows like 1/(σ1² − σ3²); the two implementations agree to round-off times that."""
    rng = np.random.default_rng(5)
    for tgt, *_ in random_views(A, 40, seed=7):
        R = random_rotation(rng, 0.4)
        x_f = rng.normal(size=3)
        P, p = tgt.view(R, translation * x_f / np.linalg.norm(x_f))
        if p is None:
            continue
        comp, ref = _pair(tgt.goal_pixels, tgt.n_star)
        a, b = comp.estimate(p), ref.estimate(p)
        assert _rel(a.H, b.H) <= 1e-12 and _rel(a.R, b.R) <= 1e-12 / translation


def test_homography_kernel_leaves_a_pure_rotation_and_bad_input_to_the_reference():
    tgt, *_ = random_views(A, 1, seed=2)[0]
    comp, ref = _pair(tgt.goal_pixels, tgt.n_star)
    _, p = tgt.view(rotations.rotation_from_axis_angle([0.1, -0.2, 0.3]), np.zeros(3))
    a, b = comp.estimate(p), ref.estimate(p)
    assert _rel(a.R, b.R) <= 1e-12 and np.allclose(a.t, 0) and len(a.solutions) == 1
    bad = tgt.goal_pixels.copy()
    bad[2] = 0.5 * (bad[0] + bad[1])  # three collinear points
    with pytest.raises(ValueError, match="collinear"):
        comp.estimate(bad)
    with pytest.raises(ValueError, match="NaN"):
        comp.estimate(np.full(8, np.nan))


@pytest.mark.parametrize("limits", [None, SpeedLimits(0.05, 0.2, 1.0)])
def test_planner_kernel_matches_the_reference(limits):
    s = get_scenario("task4")
    comp = make_planner(s, limits)
    ref = make_planner(s, limits)
    ref._compiled = False
    assert comp._compiled
    rng = np.random.default_rng(1)
    pim = PoseImageMap(s.A(), s.goal_features(), s.n_star_prior)
    goal_upsilon = np.r_[s.goal_features()[:2], 0.0, 0.0, 0.0, 0.0]
    checked = 0
    for scale in (1e-6, 1e-3, 0.05, 0.3):
        for _ in range(40):
            y = goal_upsilon + rng.normal(size=6) * scale * np.array([100, 100, 1, 1, 1, 1])
            try:
                pim.features(y)
            except ValueError:
                continue
            try:
                b = ref.evaluate(y, s.n_star_prior)
            except ValueError:  # outside the image: the kernel must raise too
                with pytest.raises(ValueError):
                    comp.evaluate(y, s.n_star_prior)
                continue
            a = comp.evaluate(y, s.n_star_prior)
            assert _rel(a.features, b.features) <= 1e-12
            # Υ̇_d and the twists are k1 (LᵀL)⁻¹Lᵀ∇φ: within 1e-6 of the goal ∇φ is made of
            # p̄_d − p̄* ≈ 1e-4 px, whose round-off (≈ 1e-13 px) is a 1e-9 relative change,
            # so there the two codes agree to ≈ 1e-12 absolute only (cond(LᵀL) ≈ 2e5).
            tol = 1e-12 if scale >= 1e-3 else 1e-11
            for field in ("upsilon_d_dot", "v_cd", "omega_cd"):
                assert _rel(getattr(a, field), getattr(b, field)) <= tol, (field, scale)
            for field in ("phi", "scale", "gamma_d"):
                assert abs(getattr(a, field) - getattr(b, field)) <= 1e-12 * max(1.0, abs(getattr(b, field))), field
            # The stall measure is a ratio of ∇φ terms that vanish at the goal: within 1e-6
            # of it, round-off in p̄_d − p̄* (1e-13 px) is amplified; both are ≈ equal there.
            tol = 1e-12 if scale >= 1e-3 else 1e-9
            assert abs(a.stall - b.stall) <= tol, (scale, a.stall, b.stall)
            checked += 1
    assert checked > 100


def test_tracking_kernel_matches_the_reference(monkeypatch):
    """tracking_kernel.evaluate (eqs. 36–42 compiled) on the branch the reference chose, against
    the numpy reference tracking_law (decomposed by the reference too)."""
    gains = TrackingGains(K_v=(1.0, 1.2, 0.8), K_omega=(0.3, 0.4, 0.5), k2=0.04)
    rng = np.random.default_rng(9)
    for tgt, _, _, _, p in random_views(A, 100, seed=13, rotation_scale=0.8):
        y_d = np.r_[p[0, 0] + rng.normal() * 5, p[0, 1], rng.normal(size=4) * 0.2]
        yd_dot = rng.normal(size=6)
        monkeypatch.setenv("NFVS_DRAKE_KERNELS", "numpy")
        ref = HomographyEstimator(tgt.goal_pixels, A, tgt.n_star)
        monkeypatch.delenv("NFVS_DRAKE_KERNELS")
        assert not ref.compiled
        b = tracking_law(ref, p.reshape(8), y_d, yd_dot, 0.37, gains)
        est = b.homography
        a = tracking_kernel.evaluate(A, ref.A_inv, p.reshape(8), float(est.alphas[0]), np.ascontiguousarray(est.R),
                                     y_d, yd_dot, 0.37, gains.K_omega_array, gains.K_v_array, gains.k2)
        for field in ("v_c", "omega_c", "e_v", "e_omega", "upsilon"):
            assert _rel(getattr(a, field), getattr(b, field)) <= 1e-12, field
        assert abs(a.z1_hat_dot - b.z1_hat_dot) <= 1e-12 * max(1.0, abs(b.z1_hat_dot))


def _controller_record(p, y_d, yd_dot, n_ref, tgt, gains, limits):
    """The controller's log record and ż1* for one input (kernels as the environment says)."""
    c = controller_module.AdaptiveHomographyController(A, tgt.goal_pixels.reshape(8), tgt.n_star, gains, 0.37, *limits)
    ctx = c.CreateDefaultContext()
    for name, value in (("features", p), ("upsilon_d", y_d), ("upsilon_d_dot", yd_dot), ("n_star", n_ref)):
        c.GetInputPort(name).FixValue(ctx, value)
    return c.GetOutputPort("log_record").Eval(ctx), c.EvalTimeDerivatives(ctx).CopyToVector()


@pytest.mark.parametrize("limits", [(None, None), (0.05, 0.2)])
def test_controller_s_compiled_law_matches_the_reference(monkeypatch, limits):
    """The controller's one-call path (tracking_kernel.evaluate_branch: branch choice, law,
    saturation) against the reference (homography, select_solution, tracking_law,
    saturate_twist), with the branch chosen by either candidate's normal."""
    gains = TrackingGains(K_v=(1.0, 1.2, 0.8), K_omega=(0.3, 0.4, 0.5), k2=0.04)
    rng = np.random.default_rng(21)
    saturated = branches = 0
    for tgt, _, _, _, p in random_views(A, 60, seed=17, rotation_scale=0.8):
        sols = HomographyEstimator(tgt.goal_pixels, A, tgt.n_star).estimate(p).solutions
        y_d = np.r_[p[0, 0] + rng.normal() * 5, p[0, 1], rng.normal(size=4) * 0.2]
        yd_dot = rng.normal(size=6)
        for sol in sols:
            n_ref = sol.n_star + rng.normal(size=3) * 0.01
            a, da = _controller_record(p.reshape(8), y_d, yd_dot, n_ref, tgt, gains, limits)
            monkeypatch.setenv("NFVS_DRAKE_KERNELS", "numpy")
            b, db = _controller_record(p.reshape(8), y_d, yd_dot, n_ref, tgt, gains, limits)
            monkeypatch.delenv("NFVS_DRAKE_KERNELS")
            assert _rel(a, b) <= 1e-12 and _rel(da, db) <= 1e-12
            saturated += bool(b[20] < 1.0)  # record: twist 6, e_v 3, e_ω 3, Υ 6, α1, γ, saturation, n*, ẑ1*
            branches += bool(np.allclose(b[21:24], sol.n_star))
    assert branches >= 60 and (saturated > 10 if limits[0] else saturated == 0)


def test_warm_up_loads_the_cached_kernels_quickly():
    warm_up()  # compiled or loaded once per process; a second call costs nothing
    assert warm_up() == 0.0
    assert project_points(A, np.array([[0.0, 0.0, 1.0]])).shape == (1, 2)


def _kernel_signatures() -> dict:
    from numba.core.registry import CPUDispatcher

    from nfvs_drake.core import kernels
    modules = [getattr(kernels, n) for n in ("blas_products", "board_fit_kernel", "camera_kernel", "candidates_kernel",
                                             "homography_kernel", "loop_kernel", "marker_kernel", "planner_kernel",
                                             "rotation_kernels", "small_linalg", "tracking_kernel")]
    return {f"{m.__name__}.{n}": set(map(str, getattr(m, n).signatures)) for m in modules for n in dir(m)
            if isinstance(getattr(m, n), CPUDispatcher)}


def test_the_warm_up_compiles_every_specialisation_the_loops_use():
    """The one announced compile (or cache load) covers the runs: a kernel called with other
    array types (a read-only view, column-major) would compile again, silently, mid-run."""
    import importlib
    warm = importlib.import_module("nfvs_drake.core.kernels.warm")
    warm._call_every_kernel()
    before = _kernel_signatures()
    rendered = get_scenario("iiwa_task4")
    rendered.camera.kind = "rendered"
    noisy = get_scenario("task4")
    noisy.camera.pixel_noise_px = 0.3
    for s, duration, build in ((get_scenario("task4"), 0.3, build_run_loop), (get_scenario("task4"), 0.3, build_loop),
                               (get_scenario("iiwa_task1"), 0.1, build_loop), (rendered, 0.1, build_loop),
                               (noisy, 0.3, build_loop), (noisy, 0.3, build_run_loop)):
        run(s, progress=False, duration=duration, build=build)
    added = {k: v - before.get(k, set()) for k, v in _kernel_signatures().items() if v - before.get(k, set())}
    assert not added


def test_camera_kernel_matches_the_reference():
    rng = np.random.default_rng(4)
    points = rng.normal(size=(4, 3)) * 0.05
    for _ in range(200):
        q = rng.normal(size=4) * rng.uniform(0.8, 1.2)  # not quite unit: the state drifts
        x = np.r_[q, rng.normal(size=3) * 0.3]
        R = _quat_to_matrix(q / np.linalg.norm(q))
        P_ref = (points - x[4:]) @ R
        P, feats = camera_kernel.view(x, points, A)
        assert _rel(P, P_ref) <= 1e-12
        ok = P_ref[:, 2] > 0
        ref = project_points(A, P_ref[ok]).reshape(-1) if ok.any() else np.zeros(0)
        assert _rel(feats.reshape(4, 2)[ok].reshape(-1), ref) <= 1e-12 if ok.any() else True
        assert np.all(np.isnan(feats.reshape(4, 2)[~ok]))
        tw = rng.normal(size=6)
        w = np.r_[0.0, tw[3:]]
        qw, qx, qy, qz = q
        quat_w = 0.5 * np.array([qw * w[0] - qx * w[1] - qy * w[2] - qz * w[3], qw * w[1] + qx * w[0] + qy * w[3] - qz * w[2],
                                 qw * w[2] - qx * w[3] + qy * w[0] + qz * w[1], qw * w[3] + qx * w[2] - qy * w[1] + qz * w[0]])
        ref_dot = np.r_[quat_w + 2.0 * (1.0 - q @ q) * q, R @ tw[:3]]
        assert _rel(camera_kernel.derivative(x, tw), ref_dot) <= 1e-12


def test_arm_camera_kernel_matches_drake_s_transforms():
    """body_view (the arm camera's view) against Drake's RigidTransform product X_WB·X_BC and
    the numpy projection of the reference."""
    rng = np.random.default_rng(8)
    points = rng.normal(size=(4, 3)) * 0.05
    for _ in range(200):
        X_WB = RigidTransform(RotationMatrix(random_rotation(rng, 3.0)), rng.normal(size=3) * 0.5)
        X_BC = RigidTransform(RotationMatrix(random_rotation(rng, 3.0)), rng.normal(size=3) * 0.1)
        X_WC = X_WB.multiply(X_BC)
        R_WC, p_WC, P, feats = camera_kernel.body_view(X_WB.GetAsMatrix4(), X_BC.GetAsMatrix4(), points, A)
        assert _rel(R_WC, X_WC.rotation().matrix()) <= 1e-14 and _rel(p_WC, X_WC.translation()) <= 1e-14
        P_ref = (points - X_WC.translation()) @ X_WC.rotation().matrix()
        assert _rel(P, P_ref) <= 1e-12
        ref = project_points_or_nan(A, P_ref)
        ok = np.isfinite(ref)
        assert np.array_equal(ok, np.isfinite(feats)) and _rel(feats[ok], ref[ok]) <= 1e-12 if ok.any() else True


def _disc_image(rng, centres, radius, occlude=False):
    img = np.full((512, 512, 3), 235, dtype=np.uint8)
    vv, uu = np.mgrid[0:512, 0:512]
    for (u, v), rgb in zip(centres, MARKER_COLORS):
        mask = (uu - u) ** 2 + ((vv - v) / rng.uniform(0.7, 1.0)) ** 2 <= radius ** 2
        img[mask] = (np.array(rgb) * 255 * rng.uniform(0.8, 1.0)).astype(np.uint8)
    if occlude:
        img[: int(centres[0][1]), :] = 235  # cuts marker 1 in half
    return img


def test_marker_kernel_detects_exactly_what_the_reference_does(monkeypatch):
    rng = np.random.default_rng(8)
    det = MarkerDetector(MARKER_COLORS)
    images = []
    for k in range(30):
        centres = [(rng.uniform(40, 470), rng.uniform(40, 470)) for _ in range(4)]
        images.append(_disc_image(rng, centres, rng.uniform(6, 30), occlude=(k % 5 == 0)))
    images.append(_disc_image(rng, [(5, 200), (300, 300), (200, 100), (400, 420)], 20))  # marker 1 at the border
    two = _disc_image(rng, [(100, 100), (300, 300), (200, 400), (400, 100)], 15)
    two[250:270, 250:270] = two[100, 100]  # a second blob of marker 1's colour
    images.append(two)
    compiled = [det.detect(img) for img in images]
    monkeypatch.setenv("NFVS_DRAKE_KERNELS", "numpy")
    reference = [det.detect(img) for img in images]
    kinds = set()
    for a, b in zip(compiled, reference):
        assert a.valid == b.valid and np.array_equal(a.marker_valid, b.marker_valid)
        assert np.array_equal(a.pixel_counts, b.pixel_counts)
        assert a.reasons == b.reasons
        ok = np.isfinite(b.features)
        assert np.array_equal(np.isfinite(a.features), ok)
        assert np.all(np.abs(a.features[ok] - b.features[ok]) <= 1e-9)
        kinds.update(r.split(" (")[0] for r in b.reasons)
    assert {"", "touches the image border", "not a single elliptical blob"} <= kinds


@pytest.mark.parametrize("build", [build_run_loop, build_loop], ids=["fused", "modular"])
def test_logging_costs_no_second_law_evaluation(monkeypatch, build):
    """The monitor and the loggers read the step-end values, which RK3 asks for again at the
    next step's start; the planner's and controller's memos answer that second request, so a
    run evaluates the law at most once per derivative evaluation (a count, not a timing)."""
    calls = {"law": 0}

    def counting(function):
        def counted(*args, **kwargs):
            calls["law"] += 1
            return function(*args, **kwargs)
        return counted

    # Either path of the law: the compiled one (tracking_kernel.evaluate_branch) or the reference.
    monkeypatch.setattr(controller_module, "tracking_law", counting(controller_module.tracking_law))
    monkeypatch.setattr(controller_module.tracking_kernel, "evaluate_branch",
                        counting(controller_module.tracking_kernel.evaluate_branch))
    # The fused loop's derivative and evaluation kernels evaluate the law inside (core/kernels/loop_kernel.py).
    monkeypatch.setattr(loop_kernel, "nf_derivative", counting(loop_kernel.nf_derivative))
    monkeypatch.setattr(loop_kernel, "nf_evaluation", counting(loop_kernel.nf_evaluation))
    r = run(get_scenario("task4"), progress=False, duration=2.0, build=build)
    evals, steps = r.metrics["derivative_evaluations"], r.metrics["integrator_steps"]
    assert r.status.value in ("converged", "timeout")
    # At most one law evaluation per derivative evaluation (without the memo: ≈ evals + steps);
    # the fused loop's kernel leaves the memo with the step-end state, so a rejected step's retry
    # from it costs none (fewer than evals).
    assert steps <= calls["law"] <= evals + 2 < evals + steps


def test_symmetric_jacobi_eigensolver_against_numpy():
    """The 9×9 eigenproblem of the board fit's DLT: eigenvalues to 1e-13 relative, S v = λ v."""
    from nfvs_drake.core.kernels.small_linalg import sym_eig
    rng = np.random.default_rng(11)
    for n in (2, 3, 9):
        for _ in range(30):
            B = rng.normal(size=(n, n)) * rng.uniform(1e-3, 1e3)
            S = B @ B.T
            w, V = sym_eig(S)
            assert np.all(np.diff(w) >= 0)
            assert _rel(w, np.linalg.eigvalsh(S)) < 1e-13
            np.testing.assert_allclose(V.T @ V, np.eye(n), atol=1e-13)
            assert np.abs(S @ V - V * w).max() < 1e-12 * np.abs(w).max()


def test_board_fit_kernel_matches_the_reference_and_leaves_invalid_fits_to_it():
    """The N-point fit (features, inliers, residual, spread, G) of random views — every tag,
    random subsets, outliers, noise — against the numpy reference; every frame the kernel
    does not call valid comes from the reference, with its reason."""
    from nfvs_drake.core.corner_homography import CornerFitSettings, fit_board_homography, fit_board_homography_reference
    from nfvs_drake.core.kernels import board_fit_kernel
    from nfvs_drake.core.tag_board import TagBoardLayout
    rng = np.random.default_rng(5)
    layout = TagBoardLayout.make(3, 4, 0.03, 0.01)
    xy, outer = layout.corners_xy(), layout.corners_xy()[layout.outer_corner_rows()]
    compared = invalid = 0
    for _ in range(300):
        R = random_rotation(rng, 0.7)
        P = np.column_stack([xy, np.zeros(len(xy))]) @ R.T + np.r_[rng.uniform(-0.05, 0.05, 2), rng.uniform(0.3, 0.9)]
        pix = project_points(A, P) + rng.normal(0, rng.choice([0.0, 0.3, 1.0]), (len(xy), 2))
        seen = rng.random(layout.count) < rng.choice([1.0, 0.6, 0.25])
        detected = np.repeat(seen, 4)
        if rng.random() < 0.3:
            pix[rng.integers(len(xy))] += rng.normal(0, 15, 2)  # an outlier
        settings = CornerFitSettings(robust=bool(rng.random() < 0.8))
        ref = fit_board_homography_reference(xy, np.where(detected[:, None], pix, np.nan), detected, outer, settings)
        got = fit_board_homography(xy, np.where(detected[:, None], pix, np.nan), detected, outer, settings)
        status = board_fit_kernel.fit(xy, np.where(detected[:, None], pix, np.nan), detected, outer, 4, 0.3, 2.0,
                                      settings.robust, 2.0, 5)[0]
        assert got.valid == ref.valid and got.reason == ref.reason
        np.testing.assert_array_equal(got.inliers, ref.inliers)
        if ref.valid:
            assert status == 0
            assert _rel(got.features, ref.features) < 1e-12 and _rel(got.G, ref.G) < 1e-12
            assert abs(got.residual_px - ref.residual_px) < 1e-9 and abs(got.spread - ref.spread) < 1e-12
            compared += 1
        else:
            assert status != 0  # the reference's answer, reason and all
            invalid += 1
    assert compared > 150 and invalid > 10


def test_board_pixel_selection_kernel_matches_the_reference(monkeypatch):
    """The detector's tag selection (board ids, Hamming bound, border rule, corner order,
    shoelace areas), compiled against the reference, on random detections with foreign ids,
    bit errors and tags cut by the border."""
    from nfvs_drake.core.tag_board import TagBoardLayout
    from nfvs_drake.vision.apriltag_detection import TagBoardDetector
    rng = np.random.default_rng(2)
    detector = TagBoardDetector(TagBoardLayout.make(2, 3, 0.03, 0.01, first_id=5), max_hamming=1)
    for _ in range(200):
        n = int(rng.integers(0, 9))
        ids = rng.integers(0, 14, n).tolist()
        hamming = rng.integers(0, 3, n).tolist()
        centres = rng.uniform(-10, 522, (n, 1, 2))
        corners = centres + rng.uniform(-25, 25, (n, 4, 2))
        got = detector._select(ids, hamming, corners, 512, 512)
        monkeypatch.setenv("NFVS_DRAKE_KERNELS", "numpy")
        ref = detector._select(ids, hamming, corners, 512, 512)
        monkeypatch.delenv("NFVS_DRAKE_KERNELS")
        np.testing.assert_array_equal(got[0], ref[0])
        np.testing.assert_array_equal(got[1], ref[1])
        np.testing.assert_allclose(got[2], ref[2], rtol=1e-12, atol=1e-9)  # px²: shoelace sums of ~1e5 px² terms


def test_batched_plausible_branches_are_the_estimator_s_solutions_exactly():
    """HomographyEstimator.plausible_branches (one compiled call for many images, the n*
    estimator's finite differences) gives, image by image, the solutions of
    plausible_decomposition bit for bit — or None where that image needs the Python path."""
    compared = 0
    for tgt, _, _, _, p in random_views(A, 40, seed=8, rotation_scale=0.6):
        estimator = HomographyEstimator(tgt.goal_pixels, A, tgt.n_star)
        p = np.asarray(p, dtype=float).reshape(8)
        images = [p] + [p + 0.05 * np.eye(8)[j] for j in range(8)] + [np.full(8, np.nan)]
        for image, got in zip(images, estimator.plausible_branches(images)):
            if got is None:
                continue
            solutions = estimator.plausible_decomposition(image).solutions
            count, ns, ts, margins = got
            assert count == len(solutions)
            compared += 1
            for k, sol in enumerate(solutions):
                assert np.array_equal(ns[k], sol.n_star) and np.array_equal(ts[k], sol.t)
                assert float(margins[k]) == sol.margin
        assert estimator.plausible_branches([np.full(8, np.nan)]) == [None]
    assert compared > 300  # of 360 decomposable images
