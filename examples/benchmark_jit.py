"""What the compiled kernels cost to get (a script that prints figures, never a test).

Runs ``nfvs-drake run task4`` twice in fresh processes with an empty numba cache folder
(``NUMBA_CACHE_DIR``): the first run compiles the kernels (and says so, once), the second
loads them from the cache. Prints both wall times, the difference to a run with the numpy
reference (``NFVS_DRAKE_KERNELS=numpy``), and whether the one-line note appeared.

    python examples/benchmark_jit.py
"""

import os
import subprocess
import sys
import tempfile
import time

NOTE = "compiling kernels, first run only"


def timed_run(env, out):
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "nfvs_drake.cli", "run", "task4", "--quiet", "--out", out],
                          env=env, capture_output=True, text=True)
    return time.perf_counter() - t0, proc.returncode, NOTE in proc.stderr


def main():
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": os.path.join(tmp, "numba")}
        cold = timed_run(env, os.path.join(tmp, "cold"))
        warm = timed_run(env, os.path.join(tmp, "warm"))
        ref = timed_run({**env, "NFVS_DRAKE_KERNELS": "numpy"}, os.path.join(tmp, "numpy"))
    for label, (wall, code, note) in (("cold (compiles)", cold), ("warm (cached)", warm), ("numpy reference", ref)):
        print(f"{label:16s} wall {wall:6.1f} s  exit {code}  note printed: {note}")
    print(f"compile cost ≈ {cold[0] - warm[0]:.1f} s, once per machine; warm run − numpy run = "
          f"{warm[0] - ref[0]:+.1f} s (importing numba and loading the kernels, once per process, against the "
          "faster simulation; a process running many scenarios pays the load once)")


if __name__ == "__main__":
    main()
