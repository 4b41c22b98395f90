"""Wall-clock time and throughput of the main job, ``zrp validate`` on the built-in arm.

Two measurements:

- the default run (10,000 states) as a user starts it, in a fresh process each time (numba's
  on-disk cache decides whether kernels are compiled first); the requirement is under a minute
  on a fresh install;
- ``--throughput``: a run of ``--states`` states (default 100,000) with every installed engine,
  at one worker and at ``--workers`` (default: one per core), each against a hand-written loop
  calling Pinocchio and MuJoCo alone for the same quantities on the same states. It prints
  states per second by engine (the time of its own calls, in whichever process made them) and
  in total (the whole run's wall clock, from loading the models to the worked example), the
  speed-up of the workers, the run's time over the loop's, and the peak memory of the run's
  processes together (this one and its workers), sampled every 0.1 s.

    python benchmarks/bench_validate.py [--states N] [--repeat R]
    python benchmarks/bench_validate.py --throughput [--states N] [--workers N]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

TARGET_S = 60.0


def default_run(states: int, repeat: int) -> None:
    """The command as a user types it, ``repeat`` times."""
    times = []
    for i in range(repeat):
        with tempfile.TemporaryDirectory() as report:
            start = time.perf_counter()
            result = subprocess.run(
                [sys.executable, "-m", "zrp.cli", "validate", "--states", str(states),
                 "--report", report, "--no-progress"], capture_output=True, text=True)
            times.append(time.perf_counter() - start)
        status = "exit 0" if result.returncode == 0 else f"exit {result.returncode}"
        print(f"  run {i + 1}: {times[-1]:.1f} s ({status}; process start, imports, "
              f"comparisons, worked example and report)")
    best = min(times)
    verdict = "ok" if best < TARGET_S else "MISSED"
    print(f"best {best:.1f} s against the target of {TARGET_S:.0f} s: {verdict}")


class PeakMemory:
    """Peak resident memory of this process and its descendants together, sampled."""

    def __init__(self, every_s: float = 0.1):
        import psutil

        self._me = psutil.Process()
        self._every = every_s
        self.peak = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)

    def _sample(self) -> None:
        import psutil

        while not self._stop.is_set():
            total = 0
            for p in [self._me, *self._me.children(recursive=True)]:
                try:
                    total += p.memory_info().rss
                except psutil.Error:  # ended between the listing and the reading
                    pass
            self.peak = max(self.peak, total)
            self._stop.wait(self._every)

    def __enter__(self) -> PeakMemory:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()


def hand_loop(states: int, seed: int) -> float:
    """Seconds of a plain loop computing with Pinocchio and MuJoCo alone what the run compares
    (inverse and forward dynamics, mass matrix, bias forces, hand pose and Jacobian, both
    derivatives) on the run's states, chunk by chunk, each library on the model the run gives
    it (zrp's converters' URDF and MJCF of the arm), keeping every result."""
    import mujoco
    import pinocchio as pin
    from zrp.converters.mjcf import mujoco_model
    from zrp.converters.urdf import pinocchio_configuration, pinocchio_model
    from zrp.validation.mujoco_engine import rigid_body_only
    from zrp.validation.states import state_chunks

    from zrp.examples import puma_type

    arm = puma_type()
    pm, hand = pinocchio_model(arm)
    pd = pm.createData()
    mm, _ = mujoco_model(arm)
    rigid_body_only(mm)
    md = mujoco.MjData(mm)
    body = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_BODY, arm.tip_link)
    n = arm.n
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    full, jacp, jacr = np.zeros((n, n)), np.zeros((3, n)), np.zeros((3, n))
    dq, dv = np.zeros((n, n)), np.zeros((n, n))
    A, minv, eye = np.zeros((2 * n, 2 * n)), np.zeros((n, n)), np.eye(n)
    mm.opt.integrator, mm.opt.timestep = mujoco.mjtIntegrator.mjINT_EULER, 1e-3
    start = time.perf_counter()
    for _, c in state_chunks(arm.to_si(), states, seed):
        N = c.count
        Q = pinocchio_configuration(pm, c.q)
        out = {k: np.empty((N, *s)) for k, s in (
            ("id", (n,)), ("fd", (n,)), ("M", (n, n)), ("h", (n,)), ("R", (3, 3)), ("p", (3,)),
            ("J", (6, n)), ("did", (2, n, n)), ("dfd", (3, n, n)))}
        for i in range(N):  # Pinocchio
            q, v, a, t = Q[i], c.qd[i], c.qdd[i], c.tau[i]
            out["id"][i] = pin.rnea(pm, pd, q, v, a)
            out["fd"][i] = pin.aba(pm, pd, q, v, t)
            out["M"][i] = pin.crba(pm, pd, q)
            out["h"][i] = pin.nonLinearEffects(pm, pd, q, v)
            pin.framesForwardKinematics(pm, pd, q)
            out["R"][i], out["p"][i] = pd.oMf[hand].rotation, pd.oMf[hand].translation
            out["J"][i] = pin.computeFrameJacobian(pm, pd, q, hand, world)
            out["did"][i, 0], out["did"][i, 1], _ = pin.computeRNEADerivatives(pm, pd, q, v, a)
            out["dfd"][i] = pin.computeABADerivatives(pm, pd, q, v, t)
        for i in range(N):  # MuJoCo
            md.qpos[:], md.qvel[:], md.qacc[:] = c.q[i], c.qd[i], c.qdd[i]
            mujoco.mj_inverse(mm, md)
            out["id"][i] = md.qfrc_inverse
            mujoco.mjd_inverseFD(mm, md, 1e-6, False, dq, dv, None, None, None, None, None)
            out["did"][i, 0], out["did"][i, 1] = dq.T, dv.T
            md.qfrc_applied[:] = c.tau[i]
            mujoco.mj_forward(mm, md)
            out["fd"][i] = md.qacc
            out["h"][i] = md.qfrc_bias
            mujoco.mj_fullM(mm, md, full)
            out["M"][i] = full
            out["R"][i], out["p"][i] = md.xmat[body].reshape(3, 3), md.xpos[body]
            mujoco.mj_jac(mm, md, jacp, jacr, md.xpos[body], body)
            out["J"][i, :3], out["J"][i, 3:] = jacp, jacr
            mujoco.mjd_transitionFD(mm, md, 1e-6, True, A, None, None, None)
            mujoco.mj_solveM(mm, md, minv, eye)
            out["dfd"][i, 0], out["dfd"][i, 1] = A[n:, :n] / 1e-3, (A[n:, n:] - eye) / 1e-3
            out["dfd"][i, 2] = minv
            md.qfrc_applied[:] = 0.0
    return time.perf_counter() - start


def throughput(states: int, workers: int, seed: int = 0) -> None:
    """One run at one worker and one at ``workers``, against the hand-written loop."""
    from zrp.validation.run import validate

    loop = hand_loop(states, seed)
    print(f"hand-written loop, Pinocchio and MuJoCo alone, one process: {loop:.1f} s "
          f"({states / loop:,.0f} states/s)")
    rows: dict[str, dict[int, float]] = {}
    totals = {}
    for w in dict.fromkeys((1, workers)):
        with PeakMemory() as memory:
            start = time.perf_counter()
            run = validate([], states=states, seed=seed, progress=False, workers=w)
            took = time.perf_counter() - start
        assert run.passed, run.verdict
        for t in run.throughput:
            rows.setdefault(t.engine, {}).setdefault(w, 0.0)
            rows[t.engine][w] += t.us_per_state
        totals[w] = took
        print(f"{w} worker{'s' * (w > 1)}: {took:.1f} s, {states / took:,.0f} states/s, "
              f"{took / loop:.2f} x the hand-written loop; peak memory of the run's "
              f"processes {memory.peak / 2**20:,.0f} MB")
    print(f"\nstates/s by engine (its own calls' time; at {workers} workers summed over the "
          f"processes that made them)")
    for name, per in rows.items():
        print(f"  {name:28s}" + "".join(f"  {w} worker{'s' * (w > 1)}: {1e6 / us:9,.0f}"
                                         for w, us in per.items()))
    if workers > 1:
        print(f"\n{workers} workers against 1: {totals[1] / totals[workers]:.2f} x faster")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=None)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--throughput", action="store_true")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    from zrp.validation.cluster import cores

    print(f"zrp validate; machine: {os.cpu_count()} cores, load average "
          f"{', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.throughput:
        throughput(args.states or 100_000, args.workers or cores())
    else:
        default_run(args.states or 10_000, args.repeat)
    print(f"load average after: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
