"""How zrp's dynamics scale with the number of joints, against Pinocchio, in one run.

Random revolute chains of n = 1, 2, 4, ..., 128, 192 joints (``zrp.examples.random_chain``: at
most 1 m long and about 1.5 kg whatever n) and the same random states for every engine. Per
state, microseconds:

=========================================  ==============================================
zrp (one batched call, both cores)         Pinocchio
=========================================  ==============================================
``inverse_dynamics``                       ``rnea`` per state from Python; ``rneaInParallel``
``mass_matrix``                            ``crba`` per state from Python
``forward_dynamics`` auto, paper, articulated ``aba`` per state from Python; ``abaInParallel``
=========================================  ==============================================

``*InParallel`` is Pinocchio's own threaded batch (C++, 2 threads, no Python per state).
Pinocchio's model is the arm's URDF (``zrp.converters.pinocchio_model``: unaligned revolute
joints). Costs are CPU time per state (all threads of the process, see :class:`Timer`), the
best of ``--repeat`` rounds in which the engines take turns; the throughput ratios of the
targets divide each cost by the threads it runs on (zrp's batches of 4096 states or more and
the *InParallel 2, the loops 1), i.e. they are the ratios an idle 2-core machine would show if
both threaded engines scale perfectly; the per-core ratios are printed beside them. The load
average is printed at the start and the end. Prints the tables, the targets met or missed,
single-state call medians (6 joints, wall-clock) and the agreement of the timed results, and
writes a log-log plot of the cost against n.

Usage: ``python benchmarks/bench_scaling.py [--states 8192] [--repeat 5] [--out FILE.png]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

# Pinocchio's *InParallel run OpenMP threads; let them sleep, not spin, when they wait (a
# spinning thread burns the CPU time measured here, and more so on a loaded machine).
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from bench_dynamics import latency, machine  # noqa: E402
from zrp.validation.compare import relative_errors  # noqa: E402
from zrp.validation.states import random_states  # noqa: E402

import zrp  # noqa: E402
from zrp.examples import random_chain  # noqa: E402

SIZES = (1, 2, 4, 8, 16, 32, 64, 128, 192)
THREADS = 2
# zrp column / Pinocchio column -> the least ratio asked for
TARGETS = {("fd_auto", "aba"): 2.0, ("fd_auto", "aba_par"): 1.0, ("id", "rnea"): 3.0,
           ("id", "rnea_par"): 1.0, ("H", "crba"): 1.0}
SINGLE_TARGETS_US = {"inverse_dynamics": 3.0, "forward_dynamics": 5.0}
# A Python loop over states or a slow method is timed on a subset lasting about this long
# (seconds): its cost per state does not depend on how many states it is given.
LOOP_SECONDS = 0.05
# zrp's mass matrices of a batch are n^2 numbers a state: batches are cut to this many bytes
# (a batch of 8192 at n = 192 would be 2.4 GB of fresh memory: its first-touch page faults,
# not the recursion; arrays up to 32 MB come back from the allocator's heap)
H_BYTES = 16e6
COLUMNS = {
    "id": "zrp ID", "rnea": "rnea loop", "rnea_par": "rneaInPar",
    "H": "zrp H", "crba": "crba loop",
    "fd_auto": "zrp FD auto", "fd_paper": "FD paper", "fd_articulated": "FD artic.",
    "aba": "aba loop", "aba_par": "abaInPar",
}


class Timer:
    """Best-of timings of named calls: CPU time of the process (all its threads), in
    microseconds per state.

    CPU time, not wall-clock time: on a machine shared with other work, a call of a few
    milliseconds is stretched by whatever else runs, and best-of-N wall-clock times of the
    engines then measure the neighbours more than the code. The CPU time a call consumes is
    what it costs; divided by the cores it runs on, it is its wall-clock time on an idle
    machine (zrp's batches and Pinocchio's *InParallel both use 2 threads; the Python loops
    one).
    """

    def __init__(self):
        self.best: dict[str, float] = {}
        self.threads: dict[str, int] = {}

    def run(self, name: str, fn, states: int, threads: int) -> None:
        t0 = time.process_time()
        fn()
        us = (time.process_time() - t0) * 1e6 / states
        self.best[name] = min(self.best.get(name, np.inf), us)
        self.threads[name] = threads


def subset(fn, states: int) -> int:
    """How many states make a call of ``fn(k)`` cost about LOOP_SECONDS (at least 8)."""
    t0 = time.process_time()
    fn(8)
    per_state = (time.process_time() - t0) / 8
    return int(min(states, max(8, LOOP_SECONDS / max(per_state, 1e-9))))


def bench_size(n: int, states: int, repeat: int, seed: int) -> tuple[dict, dict, list[str]]:
    """Timings (us per state) and agreement for random chains of n joints."""
    import pinocchio as pin
    import zrp.converters
    arm = random_chain(n, seed=seed + n)
    model, _ = zrp.converters.pinocchio_model(arm)
    data = model.createData()
    q, qd, qdd = random_states(arm, states, seed)
    tau = zrp.inverse_dynamics(arm, q, qd, qdd)
    pq = [np.ascontiguousarray(x) for x in q]
    pqd = [np.ascontiguousarray(x) for x in qd]
    pqdd = [np.ascontiguousarray(x) for x in qdd]
    ptau = [np.ascontiguousarray(x) for x in tau]
    notes = []
    # Pinocchio's batches: one column per state
    Q, QD, QDD, TAU = (np.asfortranarray(x.T) for x in (q, qd, qdd, tau))
    out = np.asfortranarray(np.zeros((n, states)))
    pool = pin.ModelPool(model, THREADS)
    # pin 4.1.0's *InParallel crash (segfault) on a one-joint model's 1 x N batch
    parallel = n > 1
    if not parallel:
        notes.append("n = 1: pinocchio's rneaInParallel/abaInParallel crash on a one-joint "
                     "model's 1 x N batch (pin 4.1.0); not timed")

    def rnea(k):
        for i in range(k):
            pin.rnea(model, data, pq[i], pqd[i], pqdd[i])

    def crba(k):
        for i in range(k):
            pin.crba(model, data, pq[i])

    def aba(k):
        for i in range(k):
            pin.aba(model, data, pq[i], pqd[i], ptau[i])

    # compile (or load the numba cache) before timing
    for method in ("paper", "articulated"):
        zrp.forward_dynamics(arm, q[:2], qd[:2], tau[:2], method=method)
    zrp.mass_matrix(arm, q[:2])
    k_loop = {name: subset(f, states) for name, f in (("rnea", rnea), ("crba", crba),
                                                       ("aba", aba))}
    k_paper = subset(lambda k: zrp.forward_dynamics(arm, q[:k], qd[:k], tau[:k], method="paper"),
                   states)
    if k_paper < states:
        notes.append(f"n = {n}: FD paper timed on {k_paper} states"
                     + (" (one core: batches below 4096 states are not split)"
                        if k_paper < 4096 else ""))
    k_H = int(min(states, max(8, H_BYTES / (8.0 * n * n))))
    if k_H < states:
        notes.append(f"n = {n}: zrp H timed on {k_H} states ({H_BYTES / 1e6:.0f} MB of H"
                     + (", one core" if k_H < 4096 else "") + ")")
    timer = Timer()
    for _ in range(repeat):
        timer.run("id", lambda: zrp.inverse_dynamics(arm, q, qd, qdd), states, cores(states))
        timer.run("rnea", lambda: rnea(k_loop["rnea"]), k_loop["rnea"], 1)
        if parallel:
            timer.run("rnea_par", lambda: pin.rneaInParallel(THREADS, pool, Q, QD, QDD, out),
                      states, THREADS)
        timer.run("H", lambda: zrp.mass_matrix(arm, q[:k_H]), k_H, cores(k_H))
        timer.run("crba", lambda: crba(k_loop["crba"]), k_loop["crba"], 1)
        timer.run("fd_auto", lambda: zrp.forward_dynamics(arm, q, qd, tau), states,
                  cores(states))
        timer.run("fd_articulated",
                  lambda: zrp.forward_dynamics(arm, q, qd, tau, method="articulated"), states,
                  cores(states))
        timer.run("fd_paper", lambda: zrp.forward_dynamics(arm, q[:k_paper], qd[:k_paper],
                                                         tau[:k_paper], method="paper"), k_paper,
                  cores(k_paper))
        timer.run("aba", lambda: aba(k_loop["aba"]), k_loop["aba"], 1)
        if parallel:
            timer.run("aba_par", lambda: pin.abaInParallel(THREADS, pool, Q, QD, TAU, out),
                      states, THREADS)

    # agreement on the first timed states, as the harness measures it
    k = min(states, 20)
    H = zrp.mass_matrix(arm, q[:k])
    pin_qdd = np.array([pin.aba(model, data, pq[i], pqd[i], ptau[i]) for i in range(k)])
    agreement = {}
    for method in ("articulated", "paper"):
        mine = zrp.forward_dynamics(arm, q[:k], qd[:k], tau[:k], method=method)
        agreement[f"FD {method} vs aba"] = float(relative_errors(mine, pin_qdd, weight=H)[0].max())
    pin_H = np.array([pin.crba(model, data, pq[i]) for i in range(k)])
    pin_H = np.triu(pin_H) + np.swapaxes(np.triu(pin_H, 1), 1, 2)
    agreement["H vs crba"] = float((np.abs(H - pin_H).max(axis=(1, 2))
                                    / np.abs(pin_H).max(axis=(1, 2))).max())
    pin_tau = np.array([pin.rnea(model, data, pq[i], pqd[i], pqdd[i]) for i in range(k)])
    agreement["ID vs rnea"] = float(relative_errors(tau[:k], pin_tau, scale=np.abs(H).max())[0]
                                    .max())
    return {k: (v, timer.threads[k]) for k, v in timer.best.items()}, agreement, notes


def cores(states: int) -> int:
    """Threads a zrp batch of this many states runs on (see zrp._jit.run_batch)."""
    from zrp import _jit

    return min(THREADS, _jit.workers()) if states >= _jit.PARALLEL_MIN else 1


def single_state() -> dict[str, float]:
    """Median single-state call times (us) on the paper's arm (6 joints), zrp and Pinocchio."""
    import pinocchio as pin
    import zrp.converters
    from zrp.converters.urdf import pinocchio_configuration

    arm = zrp.examples.puma_type().to_si()
    model, _ = zrp.converters.pinocchio_model(arm)
    data = model.createData()
    q, qd, qdd = (x[0] for x in random_states(arm, 1, seed=1))
    tau = zrp.inverse_dynamics(arm, q, qd, qdd)
    pq = pinocchio_configuration(model, q)  # continuous joints: (cos q, sin q)
    return {
        "inverse_dynamics": latency(lambda: zrp.inverse_dynamics(arm, q, qd, qdd))[0],
        "forward_dynamics": latency(lambda: zrp.forward_dynamics(arm, q, qd, tau))[0],
        "pinocchio.rnea": latency(lambda: pin.rnea(model, data, pq, qd, qdd))[0],
        "pinocchio.aba": latency(lambda: pin.aba(model, data, pq, qd, tau))[0],
    }


def plot(results: dict[int, dict], path: Path, load: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sizes = sorted(results)
    panels = (("inverse dynamics", ("id", "rnea", "rnea_par")),
              ("mass matrix", ("H", "crba")),
              ("forward dynamics", ("fd_auto", "fd_paper", "aba", "aba_par")))
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), sharey=True)
    for ax, (title, names) in zip(axes, panels, strict=True):
        for name in names:
            xs = [n for n in sizes if name in results[n]]
            style = "-o" if name.startswith(("id", "H", "fd")) else "--s"
            ax.loglog(xs, [results[n][name][0] for n in xs], style, ms=4, label=COLUMNS[name])
        ax.set_title(title)
        ax.set_xlabel("joints n")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("CPU us per state")
    fig.suptitle(f"zrp vs Pinocchio, random revolute chains ({load})", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--states", type=int, default=8192,
                        help="states per size (zrp splits batches of 4096 or more over cores)")
    parser.add_argument("--repeat", type=int, default=5, help="best of this many rounds")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sizes", type=lambda s: tuple(int(x) for x in s.split(",")),
                        default=SIZES, help="comma-separated numbers of joints")
    parser.add_argument("--out", default=str(HERE / "scaling.png"), help="the plot (PNG)")
    args = parser.parse_args(argv)
    if args.states < 8 or args.repeat < 1:
        parser.error("--states must be at least 8 and --repeat positive")

    import numba
    import pinocchio

    print(f"zrp {zrp.__version__} scaling benchmark; numpy {np.__version__}, numba "
          f"{numba.__version__}, pinocchio {pinocchio.__version__}")
    start = machine()
    print(f"machine: {start}")
    print(f"{args.states} states per n, best of {args.repeat}; CPU us per state (all threads of "
          "the process; see Timer); ratio = Pinocchio / zrp")
    results, agreement, notes = {}, {}, []
    for n in args.sizes:
        results[n], agreement[n], extra = bench_size(n, args.states, args.repeat, args.seed)
        notes.extend(extra)
        print(f"  n = {n} done", file=sys.stderr, flush=True)

    header = "| n | " + " | ".join(COLUMNS.values()) + " |"
    print("\n" + header)
    print("|" + "---|" * (len(COLUMNS) + 1))
    for n, r in results.items():
        cells = [f"{r[k][0]:.3g}" if k in r else "-" for k in COLUMNS]
        print(f"| {n} | " + " | ".join(cells) + " |")
    print("threads: zrp batches of 4096 states or more and Pinocchio's *InParallel 2, the "
          "Python loops 1 (the notes say which zrp figures are one-thread)")
    print("\nthroughput ratios against the targets, Pinocchio / zrp, on an idle machine: each "
          "cost divided by the threads it runs on (2 for zrp's batches and *InParallel, 1 for "
          "the loops); in brackets the ratio per core (CPU time against CPU time)")
    print("| n | " + " | ".join(f"{COLUMNS[p]} / {COLUMNS[z]} (>= {v:g})"
                                 for (z, p), v in TARGETS.items()) + " |")
    print("|" + "---|" * (len(TARGETS) + 1))
    missed = []
    for n, r in results.items():
        cells = []
        for (z, p), v in TARGETS.items():
            if p not in r:
                cells.append("-")
                continue
            per_core = r[p][0] / r[z][0]
            ratio = per_core * r[z][1] / r[p][1]
            if ratio < v:
                missed.append(f"n = {n}: {COLUMNS[p]} / {COLUMNS[z]} = {ratio:.2f} < {v:g}")
            cells.append(f"{ratio:.2f} ({per_core:.2f})" + ("" if ratio >= v else " MISSED"))
        print(f"| {n} | " + " | ".join(cells) + " |")
    worst = {k: max(a[k] for a in agreement.values()) for k in next(iter(agreement.values()))}
    print("\nagreement on the timed states (worst over n; FD through the mass matrix, as the "
          "harness compares): " + "; ".join(f"{k} {v:.1e}" for k, v in worst.items()))
    single = single_state()
    print("single-state calls, median (us), the paper's arm (6 joints): "
          + "; ".join(f"{k} {v:.2f}" for k, v in single.items()))
    for name, bar in SINGLE_TARGETS_US.items():
        if single[name] >= bar:
            missed.append(f"single-state {name} {single[name]:.2f} us >= {bar:g} us")
    for note in notes:
        print(f"note: {note}")
    end = machine()
    print(f"machine at the end: {end}")
    load = f"load average {os.getloadavg()[0]:.1f}" if hasattr(os, "getloadavg") else ""
    plot(results, Path(args.out), load)
    print(f"wrote {args.out}")
    print("targets: " + ("all met" if not missed else "MISSED: " + "; ".join(missed)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
