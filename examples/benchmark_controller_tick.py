"""Benchmark: the CPU time of one control tick of `run --hardware` (the servo controller, the
inbox, the commander and the publisher; the frame detector excluded), in memq lockstep with
the simulated robot so that only the controller's own work is timed. Prints p50 / p99 / mean
per tick (ms of process CPU time) and the detector's share apart. A figure, never a test.

    python examples/benchmark_controller_tick.py [--scenario iiwa_task4] [--duration 6] [--modular]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pydrake.lcm import DrakeLcm

from nfvs_drake.runs import hardware_run
from nfvs_drake.runs.hardware_sim_run import LockstepRobot
from nfvs_drake.scenarios import get_scenario
from nfvs_drake.vision.apriltag_detection import TagBoardDetector
from nfvs_drake.vision.marker_detection import MarkerDetector

_detector_cpu = [0.0]


def _timed(detect):
    def wrapper(self, image):
        t0 = time.process_time()
        try:
            return detect(self, image)
        finally:
            _detector_cpu[0] += time.process_time() - t0
    return wrapper


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="iiwa_task4")
    p.add_argument("--duration", type=float, default=6.0)
    p.add_argument("--modular", action="store_true", help="the modular servo diagram (four systems) instead of the "
                   "fused one (FusedServoController)")
    args = p.parse_args()
    for cls in (MarkerDetector, TagBoardDetector):
        cls.detect = _timed(cls.detect)
    ticks = []

    class TimedSimulator:  # the controller's Simulator, each AdvanceTo (one tick in lockstep) timed
        def __init__(self, simulator):
            self._simulator = simulator

        def AdvanceTo(self, t):  # noqa: N802 (Drake's name)
            d0, c0 = _detector_cpu[0], time.process_time()
            status = self._simulator.AdvanceTo(t)
            ticks.append((time.process_time() - c0, _detector_cpu[0] - d0))
            return status
    advance = hardware_run._advance  # the run's own lockstep loop, on the timed simulator
    hardware_run._advance = lambda simulator, *rest: advance(TimedSimulator(simulator), *rest)
    s = get_scenario(args.scenario)
    lcm = DrakeLcm("memq://")
    result = hardware_run.run_hardware(s, lcm=lcm, lcm_url="memq://", peer=LockstepRobot(s, lcm),
                                       duration=args.duration, progress=False,
                                       fused_servo=not args.modular)
    a = np.asarray(ticks) * 1e3
    own = a[:, 0] - a[:, 1]
    frames = a[:, 1] > 0
    print(f"{args.scenario}, {len(a)} ticks of {1e3 * s.hardware.command_period_s:g} ms ({result.status}):")
    print(f"  controller CPU per tick, detector excluded: p50 {np.percentile(own, 50):.3f} / p99 "
          f"{np.percentile(own, 99):.3f} / mean {own.mean():.3f} ms")
    print(f"  ticks with a new frame ({frames.sum()}): detector p50 {np.percentile(a[frames, 1], 50):.3f} ms")
    print(f"  controller CPU at this rate: {own.mean() / (1e3 * s.hardware.command_period_s):.2f} of a core")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
