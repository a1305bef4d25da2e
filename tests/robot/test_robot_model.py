"""The shipped iiwa14 model, its camera frame, inverse kinematics and joint-velocity solver."""

from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from helpers import OFFICIAL_URL, SHARED_MODELS_HINT, official_models_dir
from nfvs_drake.cli import main
from nfvs_drake.robot.camera_pose_ik import UnreachablePoseError, solve_camera_pose
from nfvs_drake.robot.iiwa_model import DEFAULT_IIWA_URL, RobotModelError, add_iiwa, joint_limits
from nfvs_drake.robot.joint_velocity import _pinv, damped_pseudoinverse_solve, joint_velocity_bounds, solve_joint_velocity
from nfvs_drake.systems import CameraTwistToJointVelocity


def make_arm_plant(**kwargs):
    """A finalised stand-alone continuous plant with the arm: (plant, ArmHandles)."""
    plant = MultibodyPlant(0.0)
    handles = add_iiwa(plant, **kwargs)
    plant.Finalize()
    return plant, handles


@pytest.fixture(scope="module")
def arm():
    return make_arm_plant()


def test_default_model_loads_offline_from_the_package(arm):
    plant, h = arm
    assert DEFAULT_IIWA_URL.startswith("package://nfvs_drake_models/")
    assert plant.num_positions() == 7 and plant.num_actuators() == 7
    lim = joint_limits(plant, h.model)
    np.testing.assert_allclose(np.degrees(lim.upper_rad), [170, 120, 170, 120, 170, 120, 175], atol=1e-6)
    np.testing.assert_allclose(np.degrees(lim.velocity_radps), [85, 85, 100, 75, 130, 135, 135], atol=1e-6)
    np.testing.assert_allclose(lim.effort_nm, [320, 320, 176, 176, 110, 40, 40])
    ctx = plant.CreateDefaultContext()
    assert h.link7.CalcPoseInWorld(ctx).translation()[2] == pytest.approx(1.261, abs=1e-9)


def test_bad_model_url_gives_a_clear_error():
    with pytest.raises(RobotModelError, match="cannot load robot model"):
        make_arm_plant(model_url="package://nfvs_drake_models/iiwa14/nonexistent.sdf")
    with pytest.raises(RobotModelError, match="no package.xml"):
        make_arm_plant(extra_packages={"x": "/nonexistent"})


@pytest.mark.skipif(official_models_dir() is None, reason=SHARED_MODELS_HINT)
def test_forward_kinematics_agrees_with_drakes_official_iiwa14(arm):
    plant, h = arm
    ref, hr = make_arm_plant(model_url=OFFICIAL_URL, extra_packages={"drake_models": official_models_dir()})
    lim = joint_limits(plant, h.model)
    c, cr = plant.CreateDefaultContext(), ref.CreateDefaultContext()
    rng = np.random.default_rng(3)
    worst_p = worst_r = 0.0
    for _ in range(150):
        q = rng.uniform(lim.lower_rad, lim.upper_rad)
        plant.SetPositions(c, q)
        ref.SetPositions(cr, q)
        X, Xr = h.link7.CalcPoseInWorld(c), hr.link7.CalcPoseInWorld(cr)
        worst_p = max(worst_p, np.linalg.norm(X.translation() - Xr.translation()))
        worst_r = max(worst_r, X.rotation().inverse().multiply(Xr.rotation()).ToAngleAxis().angle())
        # Same dynamics too: mass matrix (with reflected rotor inertia) and gravity.
        np.testing.assert_allclose(plant.CalcMassMatrix(c), ref.CalcMassMatrix(cr), atol=1e-9)
    assert worst_p < 1e-3 and worst_r < 1e-3
    np.testing.assert_allclose(joint_limits(ref, hr.model).velocity_radps, lim.velocity_radps)


def test_camera_jacobian_rows_match_finite_differences_in_paper_order(arm):
    """[v; ω] of the camera in its own frame: v = R_CW ṗ_WC, [ω]x = R_CW Ṙ_WC."""
    plant, h = arm
    lim = joint_limits(plant, h.model)
    conv = CameraTwistToJointVelocity(plant, h.camera_frame, lim, np.zeros(7))
    ctx = plant.CreateDefaultContext()
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, 7)
        J = conv.camera_jacobian(q)
        qd = rng.normal(size=7)
        eps = 1e-6

        def pose(x):
            plant.SetPositions(ctx, x)
            return h.camera_frame.CalcPoseInWorld(ctx)

        Xp, Xm, X0 = pose(q + eps * qd), pose(q - eps * qd), pose(q)
        R = X0.rotation().matrix()
        v = R.T @ (Xp.translation() - Xm.translation()) / (2 * eps)
        W = R.T @ (Xp.rotation().matrix() - Xm.rotation().matrix()) / (2 * eps)
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        np.testing.assert_allclose(J @ qd, np.r_[v, w], atol=1e-6)
    # Drake's own Jacobian has [ω; v] rows: the reordering is real.
    plant.SetPositions(ctx, q)
    Jd = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, h.camera_frame, np.zeros(3),
                                           plant.world_frame(), h.camera_frame)
    np.testing.assert_allclose(J[:3], Jd[3:])


def test_ik_reaches_a_pose_and_reports_unreachable_ones(arm):
    plant, h = arm
    lim = joint_limits(plant, h.model)
    X = RigidTransform(RollPitchYaw(np.pi, 0, 0.3), [0.6, 0.05, 0.45])
    q = solve_camera_pose(plant, h.camera_frame, X, lim, np.radians([0, 30, 0, -90, 0, 60, 0]))
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    Xq = h.camera_frame.CalcPoseInWorld(ctx)
    assert np.linalg.norm(Xq.translation() - X.translation()) < 1e-4
    assert Xq.rotation().inverse().multiply(X.rotation()).ToAngleAxis().angle() < 1e-3
    assert np.all(q > lim.lower_rad + 0.049) and np.all(q < lim.upper_rad - 0.049)
    with pytest.raises(UnreachablePoseError, match="not reachable"):
        solve_camera_pose(plant, h.camera_frame, RigidTransform(RollPitchYaw(np.pi, 0, 0), [1.5, 0, 0.4]), lim,
                          np.zeros(7), restarts=3)


def test_joint_velocity_solver_exact_when_feasible_and_never_beyond_a_limit(arm):
    plant, h = arm
    lim = joint_limits(plant, h.model)
    conv = CameraTwistToJointVelocity(plant, h.camera_frame, lim, np.zeros(7))
    rng = np.random.default_rng(1)
    counts = {"dls": 0, "sns": 0, "scaled": 0}
    for _ in range(300):
        q = rng.uniform(lim.lower_rad, lim.upper_rad)
        J = conv.camera_jacobian(q)
        V = rng.normal(size=6) * rng.choice([0.01, 0.3, 3.0])
        lo, hi = joint_velocity_bounds(q, lim.lower_rad, lim.upper_rad, lim.velocity_radps, 0.05, 0.25)
        null = rng.normal(size=7) * 0.2
        sol = solve_joint_velocity(J, V, lo, hi, qdot_null=null)
        counts[sol.method] += 1
        assert np.all(sol.qdot >= lo - 1e-12) and np.all(sol.qdot <= hi + 1e-12)
        assert np.all(np.abs(sol.qdot) <= lim.velocity_radps + 1e-12)
        if np.linalg.svd(J, compute_uv=False)[-1] > 0.05:  # away from singularities
            if sol.method in ("dls", "sns"):
                np.testing.assert_allclose(J @ sol.qdot, V, atol=1e-8)  # null-space term does not disturb
            else:
                np.testing.assert_allclose(J @ sol.qdot, sol.task_scale * V, atol=1e-8)  # same direction, slower
                assert 0 <= sol.task_scale < 1
    assert min(counts.values()) > 0, counts  # every branch exercised


def test_damped_least_squares_stays_bounded_at_a_singularity():
    J = np.zeros((6, 7))
    J[:5, :5] = np.eye(5)
    J[5, 5] = 1e-9  # nearly singular direction
    qd = damped_pseudoinverse_solve(J, np.ones(6))
    assert np.all(np.isfinite(qd)) and np.linalg.norm(qd) < 10
    J[5, 5] = 1.0
    np.testing.assert_allclose(J @ damped_pseudoinverse_solve(J, np.ones(6)), np.ones(6), atol=1e-12)
    with pytest.raises(ValueError, match="NaN"):
        solve_joint_velocity(J, np.full(6, np.nan), -np.ones(7), np.ones(7))


def test_the_null_space_projection_from_the_task_svd_is_numpys_pinv_bit_for_bit():
    # the solver reuses the task's SVD for pinv(J): it must be numpy's matrix, not just close to it
    rng = np.random.default_rng(7)
    for k in range(2000):
        J = rng.normal(size=(6, 7)) * rng.choice([1e-9, 1e-3, 1.0, 1e3])
        if k % 5 == 0:
            J[:, 3] = J[:, 2]  # rank-deficient: a singular value under the cutoff
        if k % 9 == 0:
            J[5] = 0.0
        assert np.array_equal(_pinv(*np.linalg.svd(J, full_matrices=False), 1e-6), np.linalg.pinv(J, rcond=1e-6))


def test_drakes_remote_package_without_a_local_folder_is_a_clear_error(capsys):
    with pytest.raises(RobotModelError, match="not downloaded here"):
        make_arm_plant(model_url=OFFICIAL_URL)
    assert main(["run", "iiwa_task1", "--robot-model", OFFICIAL_URL, "--quiet"]) == 2
    assert "--robot-package drake_models=DIR" in capsys.readouterr().err


def test_a_model_file_finds_its_mesh_package_beside_it_or_names_the_flag(capsys, tmp_path):
    """--robot-model FILE alone: the package its meshes use is found in the nearest package.xml
    folder above the file (Drake's official SDF in its checkout), and a copy of the file away
    from its package is refused in one line naming --robot-package, before any download."""
    official = official_models_dir()
    if official is None:
        pytest.skip(SHARED_MODELS_HINT)
    official = Path(official)
    sdf = official / "iiwa_description" / "sdf" / "iiwa14_no_collision.sdf"
    plant, handles = make_arm_plant(model_url=str(sdf))
    assert plant.num_positions() == 7
    lone = tmp_path / "lone" / sdf.name
    lone.parent.mkdir()
    lone.write_text(sdf.read_text())
    with pytest.raises(RobotModelError, match=r"--robot-package drake_models=DIR") as err:
        make_arm_plant(model_url=str(lone))
    assert "\n" not in str(err.value) and "nothing is downloaded" in str(err.value)
    assert main(["run", "iiwa_task1", "--robot-model", str(lone), "--quiet", "--out", str(tmp_path / "o")]) == 2
    assert "--robot-package drake_models=DIR" in capsys.readouterr().err and not (tmp_path / "o").exists()
    # the same copy with the package given explicitly loads
    make_arm_plant(model_url=str(lone), extra_packages={"drake_models": str(official)})


def test_package_lookup_reads_the_nearest_manifest(tmp_path):
    from nfvs_drake.robot.model_packages import package_folder_beside, packages_for_model, referenced_packages

    (tmp_path / "outer").mkdir()
    (tmp_path / "outer" / "package.xml").write_text("<package><name>meshes_pkg</name></package>")
    inner = tmp_path / "outer" / "robot" / "urdf"
    inner.mkdir(parents=True)
    (tmp_path / "outer" / "robot" / "package.xml").write_text("<package>\n <name> other </name></package>")
    model = inner / "arm.urdf"
    model.write_text('<mesh filename="package://meshes_pkg/a.obj"/><mesh filename="package://other/b.obj"/>'
                     '<mesh filename="package://meshes_pkg/c.obj"/>')
    assert referenced_packages(model) == ["meshes_pkg", "other"]
    assert package_folder_beside(model, "other") == (tmp_path / "outer" / "robot").resolve()
    assert package_folder_beside(model, "meshes_pkg") == (tmp_path / "outer").resolve()
    assert packages_for_model(model, {"other": "/given"}, set()) == {"other": "/given",
                                                                    "meshes_pkg": str((tmp_path / "outer").resolve())}
    model.write_text('<mesh filename="package://nowhere/a.obj"/>')
    with pytest.raises(LookupError, match="--robot-package nowhere=DIR"):
        packages_for_model(model, {}, set())
