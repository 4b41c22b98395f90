"""Throughput of zrp's whole-robot dynamics against Pinocchio and MuJoCo called per state.

On talos_reduced.urdf of example-robot-data with its floating base (nv 38), and on solo12
(nv 18), the same random states, this times

================================  =========================================================
zrp (one batched call)            per state from Python
================================  =========================================================
``inverse_dynamics``              ``pinocchio.rnea`` (free flyer), ``mujoco.mj_inverse``
``mass_matrix``                   ``pinocchio.crba``
``forward_dynamics``              ``pinocchio.aba``, ``mujoco.mj_forward``
``forward_dynamics`` "paper"      (H and C + g, L^T D L: the paper's method on the tree)
================================  =========================================================

and the latency of one single-state ``inverse_dynamics`` call against one ``pinocchio.rnea``
call. Every engine reads the URDF itself: Pinocchio's ``buildModelFromUrdf`` with
``JointModelFreeFlyer``, MuJoCo's URDF importer with a free joint added to the root body and
only rigid-body dynamics on. Pinocchio's states are zrp's mapped to its free flyer's
coordinates before timing. Ratios are engine time / zrp time; the targets print ok or MISSED
(the tests make no wall-clock assertions). Run it on a quiet machine.

Usage: ``python benchmarks/bench_trees.py [--states 20000] [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_dynamics import best_time, latency, machine  # noqa: E402
from test_trees_real import mujoco_urdf, pinocchio_order, to_pinocchio  # noqa: E402
from zrp.converters.robots import robots_dir  # noqa: E402

import zrp  # noqa: E402

ROBOTS = {"talos": "talos_data/robots/talos_reduced.urdf",
          "solo12": "solo_description/robots/solo12.urdf"}
#: the whole-robot targets on talos (engine time / zrp time)
TARGETS = {"inverse_dynamics": 3.0, "forward_dynamics": 2.0, "mass_matrix": 1.0}
#: one zrp inverse-dynamics call against one pinocchio.rnea call: at most this many times
SINGLE_STATE_TARGET = 2.0


def bench(name: str, states: int, repeat: int) -> dict[str, float]:
    import mujoco
    import pinocchio as pin

    path = str(robots_dir() / ROBOTS[name])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = zrp.load(path, floating_base=True)
    model = pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())
    model.gravity = pin.Motion(robot.gravity, np.zeros(3))
    data = model.createData()
    order = pinocchio_order(model, robot)
    m = mujoco_urdf(path, robot)
    d = mujoco.MjData(m)
    dofs = np.r_[0:6, [m.jnt_dofadr[m.joint(n).id] for n in robot.joint_names]]
    qadr = np.r_[0:7, [m.jnt_qposadr[m.joint(n).id] for n in robot.joint_names]]
    rng = np.random.default_rng(0)
    q = rng.uniform(-1, 1, (states, robot.nq))
    q[:, 3:7] /= np.linalg.norm(q[:, 3:7], axis=1, keepdims=True)
    v, a = rng.normal(size=(2, states, robot.nv))
    tau = zrp.inverse_dynamics(robot, q, v, a)
    pins = [to_pinocchio(model, order, robot, *s) for s in zip(q, v, a, strict=True)]
    taup = []
    for (qp, vp, ap) in pins:
        taup.append(pin.rnea(model, data, qp, vp, ap).copy())
    mj = [(np.zeros(m.nq), np.zeros(m.nv), np.zeros(m.nv)) for _ in range(states)]
    for k in range(states):
        mj[k][0][qadr], mj[k][1][dofs], mj[k][2][dofs] = q[k], v[k], a[k]

    def pin_rnea():
        for qp, vp, ap in pins:
            pin.rnea(model, data, qp, vp, ap)

    def pin_aba():
        for (qp, vp, _), t in zip(pins, taup, strict=True):
            pin.aba(model, data, qp, vp, t)

    def pin_crba():
        for qp, _, _ in pins:
            pin.crba(model, data, qp)

    def mj_inverse():
        for qpos, qvel, qacc in mj:
            d.qpos[:], d.qvel[:], d.qacc[:] = qpos, qvel, qacc
            mujoco.mj_inverse(m, d)

    def mj_forward():
        for qpos, qvel, qacc in mj:
            d.qpos[:], d.qvel[:], d.qfrc_applied[:] = qpos, qvel, qacc
            mujoco.mj_forward(m, d)

    zrp_times = {
        "inverse_dynamics": best_time(lambda: zrp.inverse_dynamics(robot, q, v, a), repeat),
        "mass_matrix": best_time(lambda: zrp.mass_matrix(robot, q), repeat),
        "forward_dynamics": best_time(lambda: zrp.forward_dynamics(robot, q, v, tau), repeat),
        "forward_dynamics (paper)": best_time(
            lambda: zrp.forward_dynamics(robot, q, v, tau, method="paper"), repeat),
    }
    peers = {
        "inverse_dynamics": [("pinocchio.rnea", best_time(pin_rnea, repeat)),
                             ("mujoco.mj_inverse", best_time(mj_inverse, repeat))],
        "mass_matrix": [("pinocchio.crba", best_time(pin_crba, repeat))],
        "forward_dynamics": [("pinocchio.aba", best_time(pin_aba, repeat)),
                             ("mujoco.mj_forward", best_time(mj_forward, repeat))],
    }
    peers["forward_dynamics (paper)"] = peers["forward_dynamics"][:1]
    print(f"\n{name}: {robot} ({states} states, us per state)")
    ratios = {}
    for quantity, t in zrp_times.items():
        line = f"  {quantity:<26} zrp {t / states * 1e6:8.2f}"
        for peer, tp in peers[quantity]:
            line += f"   {peer} {tp / states * 1e6:8.2f} ({tp / t:5.2f}x)"
            ratios.setdefault(quantity, tp / t)
        print(line)
    q1, v1, a1 = q[0].copy(), v[0].copy(), a[0].copy()
    qp, vp, ap = pins[0]
    ours = latency(lambda: zrp.inverse_dynamics(robot, q1, v1, a1))[0]
    theirs = latency(lambda: pin.rnea(model, data, qp, vp, ap))[0]
    print(f"  single state inverse_dynamics: zrp {ours:.2f} us, pinocchio.rnea {theirs:.2f} us "
          f"(median), {ours / theirs:.2f}x")
    ratios["single"] = ours / theirs
    return ratios


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--states", type=int, default=20_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    if args.states < 1 or args.repeat < 1:
        parser.error("--states and --repeat must be positive")
    print(f"machine: {machine()}")
    results = {name: bench(name, args.states, args.repeat) for name in ROBOTS}
    talos = results["talos"]
    verdicts = [f"{k} {talos[k]:.1f}x (>= {v:g}x) {'ok' if talos[k] >= v else 'MISSED'}"
                for k, v in TARGETS.items()]
    verdicts.append(f"single state {talos['single']:.2f}x pinocchio.rnea (<= "
                    f"{SINGLE_STATE_TARGET:g}x) "
                    f"{'ok' if talos['single'] <= SINGLE_STATE_TARGET else 'MISSED'}")
    print("\ntalos targets: " + "; ".join(verdicts))
    print(f"machine at the end: {machine()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
