"""Throughput of zrp's batched dynamics against Pinocchio and MuJoCo called per state.

On the paper's arm (Tables 1, 2) and on the UR5 of example-robot-data, on the same random
states, this times

====================================  ===============================================
zrp (one batched call)                per state from Python
====================================  ===============================================
``inverse_dynamics``                  ``pinocchio.rnea``, ``mujoco.mj_inverse``
``mass_matrix``                       ``pinocchio.crba``
``bias_forces``                       ``pinocchio.nonLinearEffects``
``mass_matrix_and_bias``              ``crba`` + ``nonLinearEffects``
``mass_matrix`` + ``bias_forces``     ``crba`` + ``nonLinearEffects``
``forward_dynamics``                  ``pinocchio.aba``, ``mujoco.mj_forward``
``inverse_dynamics_derivatives``      ``pinocchio.computeRNEADerivatives``
``forward_dynamics_derivatives``      ``pinocchio.computeABADerivatives``
====================================  ===============================================

and prints microseconds per state, the ratios (engine time / zrp time: how many times zrp's
throughput is the engine's), zrp on all cores and on one, the latency of single-state zrp
calls, and how closely the engines agree on these states (a timing of wrong answers is
worthless). Every number is the best of ``--repeat`` runs. Run it on a quiet machine: the
load average is printed because other processes on the cores slow every column.

Models: the paper's arm in SI; Pinocchio's model of it from ``zrp.converters.pinocchio_model``
(its URDF), MuJoCo's from ``zrp.converters.mujoco_model`` (its MJCF, exact inertias restored;
Table 2's link 4 violates the triangle inequality, which MuJoCo's compiler refuses as
written). The UR5: zrp's arm from ``zrp.converters.load_robot("ur5")`` (``from_urdf``, base_link
to tool0), Pinocchio's from ``pinocchio.buildModelFromUrdf`` and MuJoCo's from its URDF
importer, both reading the vendor URDF. MuJoCo runs rigid-body dynamics only (contacts,
limits, damping, armature off: ``zrp.validation.mujoco_engine.rigid_body_only``).

Usage: ``python benchmarks/bench_dynamics.py [--states 100000] [--repeat 3] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from zrp.validation.states import random_states  # noqa: E402

import zrp  # noqa: E402
from zrp.derivatives import (  # noqa: E402
    forward_dynamics_derivatives,
    inverse_dynamics_derivatives,
)
from zrp.direct_dynamics import (  # noqa: E402
    bias_forces,
    forward_dynamics,
    mass_matrix,
    mass_matrix_and_bias,
)
from zrp.inverse_dynamics import inverse_dynamics  # noqa: E402

# Targets (ratios on a 2-core machine, batches of 100,000 states).
TARGETS = {"inverse_dynamics/rnea": 3.0, "forward_dynamics/aba": 2.0, "mass_matrix/crba": 1.0,
           "inverse_dynamics_derivatives/computeRNEADerivatives": 3.0,
           "forward_dynamics_derivatives/computeABADerivatives": 2.0}
# Single-state medians, 6 joints, microseconds.
SINGLE_STATE_TARGETS_US = {"inverse_dynamics": 3.0, "forward_dynamics": 5.0}


def best_time(fn: Callable[[], object], repeat: int) -> float:
    """Best wall-clock time of ``repeat`` calls, seconds."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def latency(fn: Callable[[], object], calls: int = 2000) -> tuple[float, float]:
    """(median, best) of single calls, microseconds."""
    fn()
    times = np.empty(calls)
    for i in range(calls):
        t0 = time.perf_counter()
        fn()
        times[i] = time.perf_counter() - t0
    return float(np.median(times) * 1e6), float(times.min() * 1e6)


@contextmanager
def one_core():
    """Run the block pinned to one core (zrp then uses one thread)."""
    if not hasattr(os, "sched_setaffinity"):
        yield
        return
    saved = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(saved)})
    try:
        yield
    finally:
        os.sched_setaffinity(0, saved)


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """Worst over states of max |a - b| / max |b| (trailing axes: one state)."""
    axes = tuple(range(1, a.ndim))
    return float((np.abs(a - b).max(axis=axes) / np.abs(b).max(axis=axes)).max())


# -- the engines, per state from Python -------------------------------------------------------


class Pinocchio:
    """Pinocchio's rnea, crba, nonLinearEffects and aba, one call per state."""

    def __init__(self, model, q_config: Callable[[np.ndarray], np.ndarray]):
        import pinocchio as pin

        self.pin = pin
        self.model = model
        self.data = model.createData()
        self.q_config = q_config

    def rows(self, q, *others):
        """Per-state rows, made before timing (the loops time the engine calls alone)."""
        return [list(self.q_config(q))] + [list(x) for x in others]

    def rnea(self, q, qd, qdd, out=None):
        pin, m, d = self.pin, self.model, self.data
        for i, (a, b, c) in enumerate(zip(q, qd, qdd, strict=True)):
            tau = pin.rnea(m, d, a, b, c)
            if out is not None:
                out[i] = tau

    def crba(self, q):
        pin, m, d = self.pin, self.model, self.data
        for a in q:
            pin.crba(m, d, a)

    def nle(self, q, qd):
        pin, m, d = self.pin, self.model, self.data
        for a, b in zip(q, qd, strict=True):
            pin.nonLinearEffects(m, d, a, b)

    def crba_nle(self, q, qd):
        pin, m, d = self.pin, self.model, self.data
        for a, b in zip(q, qd, strict=True):
            pin.crba(m, d, a)
            pin.nonLinearEffects(m, d, a, b)

    def aba(self, q, qd, tau, out=None):
        pin, m, d = self.pin, self.model, self.data
        for i, (a, b, c) in enumerate(zip(q, qd, tau, strict=True)):
            qdd = pin.aba(m, d, a, b, c)
            if out is not None:
                out[i] = qdd

    def rnea_derivatives(self, q, qd, qdd, out=None):
        """d tau / d q, d tau / d qd per state (``out``: two (N, n, n) arrays)."""
        pin, m, d = self.pin, self.model, self.data
        for i, (a, b, c) in enumerate(zip(q, qd, qdd, strict=True)):
            dq, dv, _ = pin.computeRNEADerivatives(m, d, a, b, c)
            if out is not None:  # views of d: copied before the next call
                out[0][i], out[1][i] = dq, dv

    def aba_derivatives(self, q, qd, tau, out=None):
        """d qdd / d q, d qdd / d qd, M^-1 per state (``out``: three (N, n, n) arrays)."""
        pin, m, d = self.pin, self.model, self.data
        for i, (a, b, c) in enumerate(zip(q, qd, tau, strict=True)):
            dq, dv, minv = pin.computeABADerivatives(m, d, a, b, c)
            if out is not None:
                out[0][i], out[1][i], out[2][i] = dq, dv, minv


class Mujoco:
    """MuJoCo's mj_inverse and mj_forward, one call per state (qpos, qvel, ... set each time)."""

    def __init__(self, model):
        import mujoco

        self.mj = mujoco
        self.model = model
        self.data = mujoco.MjData(model)
        self.q0 = model.qpos0.copy()

    def inverse(self, q, qd, qdd, out=None):
        mj, m, d = self.mj, self.model, self.data
        for i in range(len(q)):
            d.qpos[:] = q[i] + self.q0
            d.qvel[:] = qd[i]
            d.qacc[:] = qdd[i]
            mj.mj_inverse(m, d)
            if out is not None:
                out[i] = d.qfrc_inverse

    def forward(self, q, qd, tau, out=None):
        mj, m, d = self.mj, self.model, self.data
        for i in range(len(q)):
            d.qpos[:] = q[i] + self.q0
            d.qvel[:] = qd[i]
            d.qfrc_applied[:] = tau[i]
            mj.mj_forward(m, d)
            if out is not None:
                out[i] = d.qacc


# -- the arms ------------------------------------------------------------------------------------


def paper_arm():
    """(name, zrp arm, Pinocchio, MuJoCo or None, notes) for the paper's arm, SI."""
    arm = zrp.examples.puma_type().to_si()
    notes = []
    from zrp.converters.urdf import pinocchio_configuration

    model, _ = zrp.converters.pinocchio_model(arm)
    pinocchio = Pinocchio(model, lambda q: pinocchio_configuration(model, q))
    try:
        from zrp.validation.mujoco_engine import rigid_body_only

        mj_model = zrp.converters.mujoco_model(arm).model
        rigid_body_only(mj_model)
        mujoco = Mujoco(mj_model)
    except (ImportError, AttributeError) as exc:
        mujoco = None
        notes.append(f"MuJoCo skipped: zrp.converters.mujoco_model unavailable ({exc})")
    return "paper's arm (Tables 1, 2)", arm, pinocchio, mujoco, notes


def ur5():
    """(name, zrp arm, Pinocchio, MuJoCo, notes) for the UR5 of example-robot-data."""
    import pinocchio as pin
    from zrp.converters.robots import robot
    from zrp.validation.mujoco_engine import from_file


    path = zrp.converters.robot_path("ur5")
    arm = zrp.converters.load_robot("ur5")
    model = pin.buildModelFromUrdf(str(path))
    r = robot("ur5")
    mj_model = from_file(path, joint_names=arm.joint_names, tip_link=r.tip_link,
                         base_link=r.base_link).mj_model
    # URDF has no gravity: Pinocchio and MuJoCo default to 9.81, zrp's import to 9.80665
    model.gravity = pin.Motion(np.asarray(arm.gravity, float), np.zeros(3))
    mj_model.opt.gravity[:] = arm.gravity
    notes = [f"gravity {arm.gravity.tolist()} m/s^2 set in all three engines"]
    return f"UR5 ({path.name})", arm, Pinocchio(model, lambda q: q), Mujoco(mj_model), notes


# -- one arm -------------------------------------------------------------------------------------


def bench_arm(name, arm, pinocchio: Pinocchio, mujoco: Mujoco | None, notes, states: int,
              repeat: int, seed: int) -> dict[str, float]:
    q, qd, qdd = random_states(arm, states, seed)
    tau = inverse_dynamics(arm, q, qd, qdd)
    # compile (or load the numba cache) before timing
    forward_dynamics(arm, q[:2], qd[:2], tau[:2])
    mass_matrix_and_bias(arm, q[:2], qd[:2])
    mass_matrix(arm, q[:2])
    bias_forces(arm, q[:2], qd[:2])
    inverse_dynamics_derivatives(arm, q[:2], qd[:2], qdd[:2])
    forward_dynamics_derivatives(arm, q[:2], qd[:2], tau[:2])

    zrp_calls = {
        "inverse_dynamics": lambda: inverse_dynamics(arm, q, qd, qdd),
        "mass_matrix": lambda: mass_matrix(arm, q),
        "bias_forces": lambda: bias_forces(arm, q, qd),
        "mass_matrix_and_bias": lambda: mass_matrix_and_bias(arm, q, qd),
        "mass_matrix + bias_forces": lambda: (mass_matrix(arm, q),
                                              bias_forces(arm, q, qd)),
        "forward_dynamics": lambda: forward_dynamics(arm, q, qd, tau),
        "inverse_dynamics_derivatives": lambda: inverse_dynamics_derivatives(arm, q, qd, qdd),
        "forward_dynamics_derivatives": lambda: forward_dynamics_derivatives(arm, q, qd, tau),
    }
    us = 1e6 / states
    ours = {k: best_time(f, repeat) * us for k, f in zrp_calls.items()}
    with one_core():
        ours_1 = {k: best_time(f, repeat) * us for k, f in zrp_calls.items()}

    pq, pqd, pqdd, ptau = pinocchio.rows(q, qd, qdd, tau)
    engines = {
        ("inverse_dynamics", "pinocchio.rnea"): lambda: pinocchio.rnea(pq, pqd, pqdd),
        ("mass_matrix", "pinocchio.crba"): lambda: pinocchio.crba(pq),
        ("bias_forces", "pinocchio.nonLinearEffects"): lambda: pinocchio.nle(pq, pqd),
        ("mass_matrix_and_bias", "crba + nonLinearEffects"): lambda: pinocchio.crba_nle(pq, pqd),
        ("mass_matrix + bias_forces", "crba + nonLinearEffects"):
            lambda: pinocchio.crba_nle(pq, pqd),
        ("forward_dynamics", "pinocchio.aba"): lambda: pinocchio.aba(pq, pqd, ptau),
        ("inverse_dynamics_derivatives", "pinocchio.computeRNEADerivatives"):
            lambda: pinocchio.rnea_derivatives(pq, pqd, pqdd),
        ("forward_dynamics_derivatives", "pinocchio.computeABADerivatives"):
            lambda: pinocchio.aba_derivatives(pq, pqd, ptau),
    }
    if mujoco is not None:
        engines[("inverse_dynamics", "mujoco.mj_inverse")] = lambda: mujoco.inverse(q, qd, qdd)
        engines[("forward_dynamics", "mujoco.mj_forward")] = lambda: mujoco.forward(q, qd, tau)
    theirs = {k: best_time(f, repeat) * us for k, f in engines.items()}

    # agreement on the first states (the same states as timed)
    k = min(states, 2000)
    checks = []
    tau_pin = np.empty((k, arm.n))
    pinocchio.rnea(pq[:k], pqd[:k], pqdd[:k], out=tau_pin)
    checks.append(("tau", "pinocchio.rnea", rel_diff(tau[:k], tau_pin)))
    qdd_pin = np.empty((k, arm.n))
    pinocchio.aba(pq[:k], pqd[:k], ptau[:k], out=qdd_pin)
    qdd_zrp = forward_dynamics(arm, q[:k], qd[:k], tau[:k])
    checks.append(("qdd", "pinocchio.aba", rel_diff(qdd_zrp, qdd_pin)))
    n = arm.n
    d_pin = [np.empty((k, n, n)) for _ in range(5)]
    pinocchio.rnea_derivatives(pq[:k], pqd[:k], pqdd[:k], out=d_pin[:2])
    pinocchio.aba_derivatives(pq[:k], pqd[:k], ptau[:k], out=d_pin[2:])
    d_zrp = (*inverse_dynamics_derivatives(arm, q[:k], qd[:k], qdd[:k]),
             *forward_dynamics_derivatives(arm, q[:k], qd[:k], tau[:k]))
    for what, mine, ref in zip(("dtau/dq", "dtau/dqd", "dqdd/dq", "dqdd/dqd", "dqdd/dtau"),
                               d_zrp, d_pin, strict=True):
        engine = "computeRNEADerivatives" if what.startswith("dtau") else "computeABADerivatives"
        checks.append((what, engine, rel_diff(mine, ref)))
    if mujoco is not None:
        tau_mj = np.empty((k, arm.n))
        mujoco.inverse(q[:k], qd[:k], qdd[:k], out=tau_mj)
        checks.append(("tau", "mujoco.mj_inverse", rel_diff(tau[:k], tau_mj)))
        qdd_mj = np.empty((k, arm.n))
        mujoco.forward(q[:k], qd[:k], tau[:k], out=qdd_mj)
        checks.append(("qdd", "mujoco.mj_forward", rel_diff(qdd_zrp, qdd_mj)))

    lat_id = latency(lambda: inverse_dynamics(arm, q[0], qd[0], qdd[0]))
    lat_fd = latency(lambda: forward_dynamics(arm, q[0], qd[0], tau[0]))
    lat_pin = latency(lambda: pinocchio.pin.rnea(pinocchio.model, pinocchio.data, pq[0],
                                                 pqd[0], pqdd[0]))
    lat_idd = latency(lambda: inverse_dynamics_derivatives(arm, q[0], qd[0], qdd[0]))
    lat_fdd = latency(lambda: forward_dynamics_derivatives(arm, q[0], qd[0], tau[0]))
    lat_pin_d = latency(lambda: pinocchio.pin.computeRNEADerivatives(
        pinocchio.model, pinocchio.data, pq[0], pqd[0], pqdd[0]))

    print(f"\n{name}: {arm.n} joints ({''.join(arm.joint_types)}), {states} states, "
          f"best of {repeat}")
    for note in notes:
        print(f"  note: {note}")
    print(f"  {'zrp function':<29} {'us/state':>9} {'1 core':>8}   {'engine, per state':<34} "
          f"{'us/state':>9} {'ratio':>7} {'1 core':>7}")
    ratios = {}
    for (fn, engine), t in theirs.items():
        ratio, ratio_1 = t / ours[fn], t / ours_1[fn]
        ratios[f"{fn}/{engine.split('.')[-1]}"] = ratio
        print(f"  {fn:<29} {ours[fn]:>9.3f} {ours_1[fn]:>8.3f}   {engine:<34} {t:>9.3f} "
              f"{ratio:>6.1f}x {ratio_1:>6.1f}x")
    print(f"  single state (median, best): zrp.inverse_dynamics {lat_id[0]:.1f}, {lat_id[1]:.1f}"
          f" us; zrp.forward_dynamics {lat_fd[0]:.1f}, {lat_fd[1]:.1f} us; "
          f"pinocchio.rnea {lat_pin[0]:.1f}, {lat_pin[1]:.1f} us;\n    "
          f"zrp.inverse_dynamics_derivatives {lat_idd[0]:.1f}, {lat_idd[1]:.1f} us; "
          f"zrp.forward_dynamics_derivatives {lat_fdd[0]:.1f}, {lat_fdd[1]:.1f} us; "
          f"pinocchio.computeRNEADerivatives {lat_pin_d[0]:.1f}, {lat_pin_d[1]:.1f} us")
    print("  agreement on the first " + str(k) + " states (max |diff| / max |engine| per state): "
          + "; ".join(f"{what} vs {engine} {d:.1e}" for what, engine, d in checks))
    ratios["single_state_us"] = {"inverse_dynamics": lat_id[0], "forward_dynamics": lat_fd[0]}
    return ratios


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return (f"{cpu}, {cores} cores; load average {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f}; "
            f"Python {platform.python_version()}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--states", type=int, default=100_000, help="states per arm")
    parser.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    parser.add_argument("--seed", type=int, default=0, help="random seed of the states")
    args = parser.parse_args(argv)
    if args.states < 1 or args.repeat < 1:
        parser.error("--states and --repeat must be positive")

    import mujoco
    import numba
    import pinocchio

    print(f"zrp {zrp.__version__} dynamics benchmark; numpy {np.__version__}, numba "
          f"{numba.__version__}, pinocchio {pinocchio.__version__}, mujoco {mujoco.__version__}")
    print(f"machine: {machine()}")
    print("ratio = engine time / zrp time per state (zrp's throughput in units of the "
          "engine's); '1 core' pins zrp to one core")
    results = {}
    for build in (paper_arm, ur5):
        try:
            name, arm, pin_engine, mj_engine, notes = build()
        except (ImportError, AttributeError) as exc:  # a converter not there yet
            print(f"\n{build.__name__}: skipped ({exc})")
            continue
        results[name] = bench_arm(name, arm, pin_engine, mj_engine, notes, args.states,
                                  args.repeat, args.seed)

    print("\ntargets: " + "; ".join(f"{k} >= {v:g}x" for k, v in TARGETS.items())
          + "".join(f"; single-state {k} < {v:g} us" for k, v in SINGLE_STATE_TARGETS_US.items()))
    for name, ratios in results.items():
        verdicts = [f"{k} {ratios[k]:.1f}x {'ok' if ratios[k] >= v else 'MISSED'}"
                    for k, v in TARGETS.items() if k in ratios]
        verdicts += [f"single-state {k} {us:.1f} us "
                     f"{'ok' if us < SINGLE_STATE_TARGETS_US[k] else 'MISSED'}"
                     for k, us in ratios["single_state_us"].items()]
        print(f"  {name}: " + ", ".join(verdicts))
    print(f"machine at the end: {machine()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
