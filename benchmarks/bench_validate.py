"""Wall-clock time of the main job: `zrp validate` on the built-in arm (10,000 states).

The requirement is under a minute on a fresh install; this prints the time of each stage of a
run, in a fresh process (numba's on-disk cache decides whether kernels are compiled first).

    python benchmarks/bench_validate.py [--states N] [--repeat R]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

TARGET_S = 60.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=10_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"zrp validate, {args.states} states; machine: {os.cpu_count()} cores, "
          f"load average {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    times = []
    for i in range(args.repeat):
        with tempfile.TemporaryDirectory() as report:
            start = time.perf_counter()
            result = subprocess.run(
                [sys.executable, "-m", "zrp.cli", "validate", "--states", str(args.states),
                 "--report", report, "--no-progress"], capture_output=True, text=True)
            times.append(time.perf_counter() - start)
        status = "exit 0" if result.returncode == 0 else f"exit {result.returncode}"
        print(f"  run {i + 1}: {times[-1]:.1f} s ({status}; process start, imports, "
              f"comparisons, worked example and report)")
    best = min(times)
    verdict = "ok" if best < TARGET_S else "MISSED"
    print(f"best {best:.1f} s against the target of {TARGET_S:.0f} s: {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
