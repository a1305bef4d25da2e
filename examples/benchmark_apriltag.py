"""Benchmark of the lab measurement chain: prints figures, asserts nothing.

    python examples/benchmark_apriltag.py [--poses 200]

1. Rendered AprilTag corners against the analytic projection (the apriltag_free board, 200
   random views of the whole board, 0.3-0.6 m, up to 45 deg off its normal): RMS / max error
   and detection time per 512 x 512 frame (render time apart).
2. The same views remapped through a plumb_bob lens (k1 = -0.35), detected and undistorted.
3. The loop with a distorting lens, with and without undistortion: lab_board with
   examples/calibration/lab_camera_ros.yaml (ideal camera) and apriltag_free with the lens
   (rendered, remapped).
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from helpers import random_board_view  # noqa: E402  (the tests' view sampler)
from nfvs_drake.builders import FreeCameraScene  # noqa: E402
from nfvs_drake.core.kernels import warm_up  # noqa: E402
from nfvs_drake.core.lens_distortion import distort_pixels, full_coefficients  # noqa: E402
from nfvs_drake.runs import run  # noqa: E402
from nfvs_drake.scenarios import get_scenario, validate  # noqa: E402
from nfvs_drake.vision.apriltag_detection import TagBoardDetector  # noqa: E402
from nfvs_drake.vision.undistortion import DistortionWarp  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
LENS = full_coefficients("plumb_bob", [-0.35, 0.2, 0.0012, -0.0009, 0.0])


def _views(s, corners_W, n, seed):
    rng = np.random.default_rng(seed)
    return [random_board_view(rng, s, corners_W) for _ in range(n)]


def corners(poses: int) -> None:
    s = get_scenario("apriltag_free")
    layout = s.target.board.layout()
    X_WT = s.target.pose.GetDeterministicValue()
    corners_W = X_WT.multiply(np.column_stack([layout.corners_xy(), np.zeros(4 * layout.count)]).T).T
    scene = FreeCameraScene(s)
    det, undist = TagBoardDetector(layout), TagBoardDetector(layout, s.A(), LENS)
    warp = DistortionWarp(s.A(), LENS, s.camera.width, s.camera.height)
    for label, detector, lens in (("pinhole", det, False), ("remapped lens, undistorted", undist, True)):
        errors, detect_s, render_s, library_s, tags = [], [], [], [], 0
        library = TagBoardDetector(layout)
        for X, p in _views(s, corners_W, poses, 2026):
            if lens and np.abs(distort_pixels(s.A(), LENS, p) - p).max() > 40:
                continue
            t0 = time.perf_counter()
            frame = scene.render(X)
            frame = warp(frame) if lens else frame
            t1 = time.perf_counter()
            d = detector.detect(frame)
            detect_s.append(time.perf_counter() - t1)
            gray = np.ascontiguousarray(cv2.cvtColor(np.ascontiguousarray(frame[:, :, :3]), cv2.COLOR_RGB2GRAY))
            t2 = time.perf_counter()
            library._detector.detect(gray)
            library_s.append(time.perf_counter() - t2)
            render_s.append(t1 - t0)
            ok = d.extra["corner_valid"] > 0.5
            tags += int(d.extra["tags_seen"][0])
            errors.append((d.extra["corners"].reshape(-1, 2) - p)[ok])
        e = np.concatenate(errors)
        r = np.sqrt(np.sum(e ** 2, axis=1))
        print(f"{label}: {len(detect_s)} views, {tags}/{layout.count * len(detect_s)} tags, corner error RMS "
              f"{np.sqrt(np.mean(r ** 2)):.3f} px, max {r.max():.3f} px, mean ({e[:, 0].mean():+.3f}, "
              f"{e[:, 1].mean():+.3f}) px; detection {1e3 * np.median(detect_s):.2f} ms median "
              f"({1e3 * np.percentile(detect_s, 95):.2f} ms p95) per {s.camera.width}x{s.camera.height} frame, of "
              f"which the AprilTag library {1e3 * np.median(library_s):.2f} ms; "
              f"render{' + remap' if lens else ''} {1e3 * np.median(render_s):.1f} ms")


def loops() -> None:
    for name, lens in (("lab_board", None), ("apriltag_free", LENS)):
        for undistort in (True, False):
            s = copy.deepcopy(get_scenario(name))
            if lens is None:
                s.camera.calibration_file = str(REPO / "examples/calibration/lab_camera_ros.yaml")
            else:
                s.camera.distortion_model, s.camera.distortion_coefficients = "plumb_bob", list(LENS[:5])
            s.camera.undistort = undistort
            validate(s)
            r = run(s, progress=False)
            m = r.metrics
            print(f"{name} with a lens ({s.camera.distortion_model} {s.camera.distortion_coefficients[:2]}), "
                  f"undistort {undistort}: {r.status}, final true error {m['final_feature_error_px']:.3f} px, "
                  f"t_conv {m['time_to_converge_s']}, wall {m['wall_time_s']:.1f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=200)
    args = parser.parse_args()
    warm_up()
    corners(args.poses)
    loops()


if __name__ == "__main__":
    main()
