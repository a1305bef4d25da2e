"""Benchmark of the rendered eye-in-hand loop (RgbdSensor 512×512 at 30 Hz + marker detector
on the iiwa): real-time factor and where the wall time goes (not a test; prints figures).

    python examples/benchmark_rendered.py [--tasks iiwa_task4 ...] [--duration 15]

Columns: wall time and real-time factor; wall time in rendering (RgbdSensor evaluation),
in marker detection, in the planner's and the controller's evaluations (from cProfile's
cumulative times), and the rest (Drake's integrator, plant, ID controller, loggers, ...).
Also the stand-alone detector speed on rendered frames (ms per 512×512 frame).
"""

import argparse
import cProfile
import pstats
import time

import numpy as np

from nfvs_drake.builders import FreeCameraScene
from nfvs_drake.runs import run
from nfvs_drake.scenarios import get_scenario
from nfvs_drake.vision.marker_detection import MarkerDetector
from nfvs_drake.vision.target_board import MARKER_COLORS


def _cumulative(stats, function_name, file_suffix=""):
    return sum(v[3] for k, v in stats.stats.items() if k[2] == function_name and k[0].endswith(file_suffix))


def detector_speed(n=100):
    s = get_scenario("iiwa_task4")
    scene = FreeCameraScene(s)
    det = MarkerDetector(MARKER_COLORS)
    frames = [scene.render(s.X_WG()), scene.render(s.X_WC_initial())]
    t_render = time.perf_counter()
    for _ in range(20):
        scene.render(s.X_WG().multiply(s.initial_camera_in_goal.GetDeterministicValue()))
    t_render = (time.perf_counter() - t_render) / 20
    times = []
    for k in range(n):
        t0 = time.perf_counter()
        det.detect(frames[k % 2])
        times.append(time.perf_counter() - t0)
    return 1e3 * np.median(times), 1e3 * np.max(times), 1e3 * t_render


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", nargs="*", default=["iiwa_task1", "iiwa_task2", "iiwa_task3", "iiwa_task4"])
    parser.add_argument("--duration", type=float, help="simulated time (default: the scenario's)")
    args = parser.parse_args()
    med, mx, rend = detector_speed()
    print(f"detector: {med:.2f} ms median, {mx:.2f} ms max per 512x512 frame; render (colour) {rend:.1f} ms/frame")
    print(f"{'task':10s} {'sim':>6s} {'wall':>6s} {'RTF':>5s} {'frames':>6s} {'render':>7s} {'detect':>7s} "
          f"{'planner':>8s} {'control':>8s} {'rest':>6s}  status")
    for name in args.tasks:
        s = get_scenario(name)
        s.camera.kind = "rendered"
        if args.duration:
            s.duration_s = args.duration
        prof = cProfile.Profile()
        prof.enable()
        r = run(s, progress=False)
        prof.disable()
        # A second, unprofiled run gives the honest wall time.
        r2 = run(s, progress=False)
        st = pstats.Stats(prof)
        total = st.total_tt
        timing = r.detector_log
        planner = _cumulative(st, "evaluate_context")
        control = _cumulative(st, "_compute", "systems/controller.py")  # the law, compiled or reference
        rest = total - timing.render_s - timing.detect_s - planner - control
        m = r2.metrics

        def pct(x, total=total):
            return f"{100 * x / total:6.1f}%"

        print(f"{name:10s} {m['sim_time_s']:6.1f} {m['wall_time_s']:6.1f} {m['realtime_factor']:5.2f} "
              f"{timing.frames_timed:6d} {pct(timing.render_s)} {pct(timing.detect_s)} {pct(planner):>8s} "
              f"{pct(control):>8s} {pct(rest)}  {m['status']} (err {m['final_feature_error_px']:.3g} px)")


if __name__ == "__main__":
    main()
