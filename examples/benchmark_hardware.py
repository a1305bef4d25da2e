"""Benchmark of the hardware path: iiwa_task4 with the rendered camera, all in one diagram,
in memq lockstep with the simulated driver, and — where the multicast group is routed to
loopback — as two processes over udpm at real time (`hardware-sim` + `run --hardware`).
Prints the time to converge, the command period, the command → status latency and the image
age when used (p50 / p99). Speed and timing are figures here, never test assertions.

    python examples/benchmark_hardware.py [--realtime-rate HZ FPS] [--duration S]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pydrake.lcm import DrakeLcm

from nfvs_drake.runs import run
from nfvs_drake.runs.hardware_run import run_hardware
from nfvs_drake.runs.hardware_sim_run import LockstepRobot
from nfvs_drake.scenarios import apply_overlay, get_scenario


def _ms(stats) -> str:
    return "n/a" if not stats else f"{stats['p50']:.2f} / {stats['p99']:.2f} ms"


def _report(label: str, m: dict) -> None:
    c = m["commands"]
    print(f"{label}: {m['status']}, true final error {m.get('true_final_feature_error_px', float('nan')):.3f} px, "
          f"t_conv (true) {m.get('true_time_to_converge_s')} s; command period p50/p99 {_ms(c['period_ms'])}, "
          f"jitter {_ms(c['jitter_ms'])}; command→status {_ms(m['command_status_latency_ms'])}; "
          f"image age {_ms(m['image_age_ms'])}; loop CPU {m.get('loop_cpu_fraction')}")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=10.0)
    p.add_argument("--realtime-rate", nargs=2, type=float, metavar=("COMMAND_HZ", "FPS"), default=(100.0, 15.0),
                   help="the two-process run's command rate and camera frame rate (default: 100 Hz, 15 fps)")
    args = p.parse_args()
    s = apply_overlay(get_scenario("iiwa_task4"), "{camera: {kind: rendered}}", "benchmark")
    t0 = time.perf_counter()
    ref = run(s, duration=args.duration, progress=False)
    print(f"all-in-one rendered: {ref.status}, final {ref.metrics['final_feature_error_px']:.3f} px, "
          f"t_conv {ref.metrics['time_to_converge_s']} s ({time.perf_counter() - t0:.1f} s wall)")
    lcm = DrakeLcm("memq://")
    t0 = time.perf_counter()
    lock = run_hardware(s, lcm=lcm, lcm_url="memq://", peer=LockstepRobot(s, lcm), duration=args.duration,
                        progress=False)
    _report(f"memq lockstep ({time.perf_counter() - t0:.1f} s wall)", lock.metrics)
    t_ref, t_hw = ref.metrics["time_to_converge_s"], lock.metrics["true_time_to_converge_s"]
    if t_ref and t_hw:
        print(f"  lockstep t_conv {100 * (t_hw / t_ref - 1):+.1f} % vs all-in-one")
    route = subprocess.run(["ip", "route", "get", "239.241.129.92"], capture_output=True, text=True)
    if " dev lo" not in route.stdout:
        print("two processes: skipped (route 239.241.129.0/24 to lo first: ip link set lo multicast on && "
              "ip route add 239.241.129.0/24 dev lo)")
        return 0
    hz, fps = args.realtime_rate
    rig = ["--set", f"camera.frame_rate_hz: {fps:g}", "--set", f"hardware.command_period_s: {1 / hz:g}"]
    cli = [sys.executable, "-m", "nfvs_drake.cli"]
    with tempfile.TemporaryDirectory() as tmp:
        sim_dir, run_dir = Path(tmp) / "sim", Path(tmp) / "run"
        sim = subprocess.Popen(cli + ["hardware-sim", "iiwa_task4", "--out", str(sim_dir), "--duration",
                                      str(args.duration + 25), "--quiet", *rig], stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
        subprocess.run(cli + ["run", "iiwa_task4", "--hardware", "--arm", "--truth", str(sim_dir), "--out",
                              str(run_dir), "--duration", str(args.duration), "--quiet", *rig],
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        sim.terminate()
        sim.wait()
        _report(f"two processes over udpm ({hz:g} Hz, {fps:g} fps)", json.loads((run_dir / "metrics.json").read_text()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
