"""Per-call cost of every installed engine, side by side in one run, as the harness calls them.

Each engine is built as ``zrp validate`` builds it (the registry, each library reading the file
itself) and timed on the same random states, one batch call per quantity (zrp batched, the
others once per state from Python); printed in microseconds per state with each engine's ratio
to zrp's (the best of ``--repeat`` timings).

    python benchmarks/bench_engines.py [--states N] [--robot ur5 ...]
"""

from __future__ import annotations

import argparse
import os
import sys

from zrp.converters.robots import robot, robot_path
from zrp.validation.registry import engines
from zrp.validation.run import ModelFile, build_engines, evaluate, load_model
from zrp.validation.states import state_set


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=2000)
    parser.add_argument("--robot", nargs="*", default=["ur5", "panda"])
    parser.add_argument("--repeat", type=int, default=3, help="best of this many timings")
    args = parser.parse_args()
    specs, missing = engines()
    print(f"{args.states} states; {os.cpu_count()} cores, load average "
          f"{', '.join(f'{x:.2f}' for x in os.getloadavg())}; not installed: "
          f"{', '.join(missing) or 'none'}")
    models = [None] + [ModelFile(robot_path(r), robot(r).base_link, robot(r).tip_link)
                       for r in args.robot]
    for arg in models:
        model = load_model(arg)
        built = build_engines(model, specs)
        s = state_set(model.arm.to_si(), args.states, 0)
        times = {}
        for b in built:  # the best of the repeats: the machine's other work only adds time
            runs = [evaluate(b.engine, s)[1] for _ in range(args.repeat)]
            times[b.spec.name] = {t.quantity: min(r[k].us_per_state for r in runs)
                                  for k, t in enumerate(runs[0])}
        quantities = list(times["zrp"])
        print(f"\n{model.name}: us per state (ratio to zrp)")
        print("  " + "quantity".ljust(18) + "".join(k.rjust(18) for k in times))
        for q in quantities:
            ref = times["zrp"][q]
            cells = [f"{t[q]:.2f} ({t[q] / ref:.0f}x)" if q in t else "-"
                     for t in times.values()]
            print("  " + q.ljust(18) + "".join(c.rjust(18) for c in cells))
    return 0


if __name__ == "__main__":
    sys.exit(main())
