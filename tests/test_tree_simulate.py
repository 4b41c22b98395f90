"""Simulation of trees with a floating base: against MuJoCo's RK4, energy, order, the sphere."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import tree_engines as E
from hypothesis import given, settings
from hypothesis import strategies as st
from zrp.validation.strategies import trees

import zrp
from zrp import trees as trees_api
from zrp.robot import Robot
from zrp.tree_simulate import FREE_BASE


def _tumbling_tree() -> tuple[Robot, np.ndarray, np.ndarray]:
    """A floating branching tree with a prismatic joint, no gravity, spinning and moving."""
    rng = np.random.default_rng(2)
    n = 5
    axes = rng.standard_normal((n, 3))
    R = [np.linalg.qr(rng.standard_normal((3, 3)))[0] for _ in range(n)]
    robot = Robot(parents=[-1, 0, 1, 0, -1], axes=axes / np.linalg.norm(axes, axis=1)[:, None],
                  centres=rng.uniform(-0.4, 0.4, (n, 3)), prismatic=[False, False, True,
                                                                    False, False],
                  mass=rng.uniform(0.5, 2.0, n), com=rng.uniform(-0.5, 0.5, (n, 3)),
                  inertia=[r @ np.diag([0.05, 0.07, 0.09]) @ r.T for r in R], floating=True,
                  base_mass=3.0, base_com=[0.1, -0.05, 0.02],
                  base_inertia=np.diag([0.2, 0.3, 0.25]), gravity=np.zeros(3))
    q0 = robot.neutral()
    q0[7:] = rng.uniform(-0.5, 0.5, n)
    return robot, q0, 1.5 * rng.standard_normal(robot.nv)


def _mujoco_rk4(robot, q0, v0, t_end, h):
    model = E.mujoco_model(robot)
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.timestep = h
    data = mujoco.MjData(model)
    data.qpos[:] = q0
    data.qvel[:] = v0
    for _ in range(round(t_end / h)):
        mujoco.mj_step(model, data)
    return data.qpos.copy(), data.qvel.copy()


@settings(max_examples=5, derandomize=True, deadline=None)
@given(trees(max_joints=4, floating=True), st.lists(st.floats(-1, 1), min_size=10,
                                                    max_size=10))
def test_floating_trees_move_as_in_mujocos_rk4(robot, values):
    q0 = robot.neutral()
    q0[7:] = values[:robot.n]
    v0 = np.zeros(robot.nv)
    v0[:6] = values[4:10]
    res = zrp.simulate(robot, q0, v0, None, 0.2, 0.005, "rk4")
    qpos, qvel = _mujoco_rk4(robot, q0, v0, 0.2, 0.005)
    # the same fourth-order scheme: round-off apart (light links move fast: per unit speed)
    scale = max(1.0, np.abs(res.qd).max())
    assert np.abs(FREE_BASE.difference(res.q[-1], qpos)).max() <= 1e-8 * scale
    assert np.abs(res.qd[-1] - qvel).max() <= 1e-8 * scale * max(1.0, np.abs(res.qdd).max())
    assert np.abs(np.linalg.norm(res.q[..., 3:7], axis=-1) - 1.0).max() <= 1e-15


@pytest.mark.parametrize("method, drift", [("rk4", 1e-8), ("abm4", 1e-6)])
def test_energy_is_conserved_without_gravity(method, drift):
    robot, q0, v0 = _tumbling_tree()
    res = zrp.simulate(robot, q0, v0, None, 1.0, 0.01, method)
    H = trees_api.mass_matrix(robot, res.q)
    energy = 0.5 * np.einsum("ti,tij,tj->t", res.qd, H, res.qd)
    # measured 8.7e-10 (rk4) and 4.2e-8 (abm4) of the kinetic energy
    assert np.abs(energy - energy[0]).max() <= drift * energy[0]


@pytest.mark.parametrize("method", ["rk4", "abm4"])
def test_fourth_order_on_the_sphere(method):
    robot, q0, v0 = _tumbling_tree()
    ref = zrp.simulate(robot, q0, v0, None, 0.5, 0.0025, "rk4").q[-1]
    errors = [np.abs(FREE_BASE.difference(ref, zrp.simulate(robot, q0, v0, None, 0.5, h,
                                                            method).q[-1])).max()
              for h in (0.04, 0.02)]
    # halving the step divides the error by 2^4 = 16 (by 4 without the chart's dexp^-1)
    assert errors[0] / errors[1] >= 10.0, errors


def test_a_fixed_base_tree_moves_as_its_arm():
    arm = zrp.examples.puma_type()
    robot = Robot.from_arm(arm)
    q0 = np.full(6, 0.2)
    qd0 = np.linspace(-1.0, 1.0, 6)
    for method in ("rk4", "abm4"):
        a = zrp.simulate(arm, q0, qd0, None, 0.1, 0.005, method)
        b = zrp.simulate(robot, q0, qd0, None, 0.1, 0.005, method)
        assert np.abs(a.q - b.q).max() <= 1e-10  # the same steps, another forward dynamics


def test_batches_torques_and_errors():
    robot, q0, v0 = _tumbling_tree()
    q0s = np.stack([q0, q0])
    q0s[1, 3:7] = [2.0, 0.0, 0.0, 0.0]  # normalised first
    tau = np.zeros(robot.nv)
    tau[6] = 0.3
    res = zrp.simulate(robot, q0s, v0, lambda t, q, v: tau * np.cos(t), 0.05, 0.01, "rk4")
    assert res.q.shape == (6, 2, robot.nq) and res.qd.shape == (6, 2, robot.nv)
    assert np.allclose(res.q[:, 0], res.q[:, 1], rtol=0, atol=1e-14)
    one = zrp.simulate(robot, q0, v0, tau, 0.05, 0.01, "abm4")
    assert one.q.shape == (6, robot.nq)
    with pytest.raises(zrp.StateError, match="method"):
        zrp.simulate(robot, q0, v0, None, 0.05, 0.01, "euler")
    with pytest.raises(zrp.StateError, match="q has shape"):
        zrp.simulate(robot, q0[:-1], v0, None, 0.05, 0.01)
