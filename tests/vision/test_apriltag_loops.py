"""The AprilTag built-ins close the loop on rendered images (free-flying and on the iiwa), the
board tolerates an occluded outer tag, and the printable target is at true scale."""

import re

import cv2
import numpy as np
import pupil_apriltags
import pytest
from pydrake.geometry import Box
from pydrake.math import RigidTransform

from nfvs_drake.builders import FreeCameraScene, build_loop
from nfvs_drake.cli.main import main
from nfvs_drake.runs import RunStatus, run
from nfvs_drake.scenarios import get_scenario
from nfvs_drake.vision.apriltag_detection import TagBoardDetector


@pytest.mark.parametrize("name", ["apriltag_free", "iiwa_apriltag"])
def test_the_rendered_apriltag_builtins_converge(name):
    s = get_scenario(name)
    s.duration_s = 6.0
    r = run(s, progress=False)
    assert r.status == RunStatus.CONVERGED, r.message
    assert r.metrics["final_feature_error_px"] < 1.0  # (15 s runs end at 0.045 px: docs/benchmarks.md)
    loop = build_loop(s, log=False)
    names = {loop.diagram.get_output_port(i).get_name() for i in range(loop.diagram.num_output_ports())}
    assert {"camera.corners", "camera.corner_valid", "camera.residual_px", "camera.tags_seen"} <= names


def test_an_occluded_outer_tag_is_predicted_from_the_others():
    s = get_scenario("apriltag_free")
    layout = s.target.board.layout()
    X_WT = s.target.pose.GetDeterministicValue()
    over_tag0 = X_WT.multiply(RigidTransform(np.r_[layout.tag_center(0), 0.02]))
    scene = FreeCameraScene(s, occluders=[(over_tag0, Box(0.05, 0.05, 0.002), [0.2, 0.3, 0.8, 1.0])])
    det = TagBoardDetector(layout).detect(scene.render(s.X_WG()))
    assert det.valid and det.extra["tags_seen"][0] == 3
    assert list(det.marker_valid) == [True, True, True, False]  # outer corner O_4 is tag 0's
    np.testing.assert_allclose(det.features, s.goal_features(), atol=0.3)


def test_the_printable_target_is_at_true_scale_with_the_scenarios_tags(tmp_path, capsys):
    pdf = tmp_path / "board.pdf"
    assert main(["target", "lab_board", "--out", str(pdf)]) == 0
    box = [float(v) for v in re.search(rb"/MediaBox \[([^\]]+)\]", pdf.read_bytes()).group(1).split()]
    # 200 mm board + 2 × 15 mm paper margin wide, + 35 mm text band high; PDF points are 1/72 inch
    assert box[2] - box[0] == pytest.approx(230.0 / 25.4 * 72, abs=0.5)
    assert box[3] - box[1] == pytest.approx(265.0 / 25.4 * 72, abs=0.5)
    png = tmp_path / "board.png"
    assert main(["target", "lab_board", "--out", str(png)]) == 0
    img = cv2.imread(str(png), cv2.IMREAD_GRAYSCALE)
    px_per_mm = img.shape[1] / 230.0
    found = {d.tag_id: d for d in pupil_apriltags.Detector(families="tag36h11").detect(np.ascontiguousarray(img))}
    assert sorted(found) == [0, 1, 2, 3]
    side = np.linalg.norm(found[0].corners[0] - found[0].corners[1]) / px_per_mm
    assert side == pytest.approx(70.0, abs=1.0)  # the lab board's 70 mm tags
    assert found[0].center[0] < found[1].center[0] and found[0].center[1] < found[2].center[1]  # row-major from top left
    assert main(["target", "lab_board", "--out", str(tmp_path / "board.txt")]) == 2
    assert "--out" in capsys.readouterr().err


def test_board_points_are_derived_and_a_contradicting_file_is_refused():
    from nfvs_drake.scenarios import ScenarioError, dump_scenario, load_scenario, validate

    s = get_scenario("apriltag_free")
    assert load_scenario(dump_scenario(s)).target.points == s.target.points  # a dumped board reloads
    s.target.board.tag_size_m = 0.03  # in Python the points follow the board
    validate(s)
    np.testing.assert_allclose(np.abs(s.target.points)[:, :2], 0.0348)
    with pytest.raises(ScenarioError, match="remove target.points"):
        load_scenario("target: {kind: apriltag_board, points: [[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], [0, 0.1, 0]]}\n"
                      "goal_camera_pose: {translation: [0, 0, 0.4], rotation: !Rpy {deg: [180, 0, 0]}}\n")


def test_points_beside_a_board_are_refused_on_every_path(capsys, tmp_path):
    """A board overlay that also sets target.points (in one file, in a --set, or points kept
    from before the kind became a board) is refused as the same file alone is; an overlay that
    only changes the board keeps its derived points."""
    from nfvs_drake.scenarios import ScenarioError, apply_overlay, apply_overlay_file

    points = "[[0.06, 0.05, 0], [-0.05, 0.05, 0], [-0.05, -0.05, 0], [0.05, -0.05, 0]]"
    overlay = tmp_path / "board.yaml"
    overlay.write_text(f"target:\n  kind: apriltag_board\n  points: {points}\n")
    with pytest.raises(ScenarioError, match="remove target.points"):
        apply_overlay_file(get_scenario("task1"), overlay)
    with pytest.raises(ScenarioError, match="remove target.points"):
        apply_overlay(get_scenario("apriltag_free"), f"target: {{points: {points}}}")
    custom = apply_overlay(get_scenario("task1"), f"target: {{points: {points}}}")
    with pytest.raises(ScenarioError, match="remove target.points"):
        apply_overlay(custom, "target: {kind: apriltag_board}")
    smaller = apply_overlay(get_scenario("apriltag_free"), "target: {board: {tag_size_m: 0.03}}")
    np.testing.assert_allclose(np.abs(smaller.target.points)[:, :2], 0.0348)
    for args in (["--set-file", str(overlay)], ["--set", f"target.points: {points}", "--set",
                                                 "target.kind: apriltag_board"]):
        assert main(["run", "task1", *args, "--dry-run"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "remove target.points" in err
