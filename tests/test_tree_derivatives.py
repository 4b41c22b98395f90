"""Derivatives of the tree dynamics and the tree regressor against MuJoCo and Pinocchio.

Random trees (branching, prismatic joints, fixed and floating bases, massless links where
the engine allows them) from :func:`zrp.validation.strategies.trees`; each engine's model is
built from the robot's numbers (:mod:`tests.tree_engines`), and Pinocchio's free-flyer
derivatives are mapped to MuJoCo's tangent space by the chain rule stated there.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import tree_engines as E
from hypothesis import given, settings
from hypothesis import strategies as st
from zrp.validation.strategies import trees

import zrp
from zrp import trees as trees_api
from zrp.robot import Robot

SETTINGS = settings(max_examples=20, derandomize=True, deadline=None)
#: analytic against analytic (Pinocchio): round-off only
PIN_RTOL = 1e-9
#: against MuJoCo's central finite differences (eps 1e-6): their truncation and round-off
MJ_RTOL = 1e-5

_FINITE = {"allow_nan": False, "allow_infinity": False}


@st.composite
def states(draw, robot: Robot):
    """(q, v, a, tau): joints in [-2, 2], a floating base anywhere near the origin in any
    orientation, rates, accelerations and forces in [-2, 2]."""
    x = st.floats(-2.0, 2.0, **_FINITE)
    q = np.array(draw(st.lists(x, min_size=robot.nq, max_size=robot.nq)))
    if robot.floating:
        quat = q[3:7]
        q[3:7] = quat / np.linalg.norm(quat) if np.linalg.norm(quat) > 0.1 else (1, 0, 0, 0)
    v, a, tau = (np.array(draw(st.lists(x, min_size=robot.nv, max_size=robot.nv)))
                 for _ in range(3))
    return q, v, a, tau


def close(x, y, rtol, *scales) -> float:
    """The largest difference over the scale of the quantities compared (the largest entry of
    y and of any further ``scales``: a derivative that is 0 for this tree, d tau / d v of a
    single hinge say, is judged against the others)."""
    scale = max([np.abs(y).max(initial=0.0)] + [np.abs(s).max(initial=0.0) for s in scales]
                + [1e-300])
    err = float(np.abs(np.asarray(x) - y).max(initial=0.0) / scale)
    assert err <= rtol, f"relative error {err:.3g} > {rtol:g}"
    return err


def _pinocchio_id(robot, q, v, a):
    model = E.pinocchio_model(robot)
    qp, vp, ap = E.to_pinocchio(robot, q, v, a)
    data = model.createData()  # Pinocchio's results are views of it: kept while copied
    dq, dv, M = (np.array(x) for x in pin.computeRNEADerivatives(model, data, qp, vp, ap))
    M = np.triu(M) + np.triu(M, 1).T
    tau = pin.rnea(model, model.createData(), qp, vp, ap)
    return E.id_derivatives_from_pinocchio(robot, q, v, a, dq, dv, M, tau)


@SETTINGS
@given(st.data(), trees(max_joints=7, massless=True))
def test_inverse_dynamics_derivatives_equal_pinocchio(data, robot):
    q, v, a, _ = data.draw(states(robot))
    dq, dv = zrp.inverse_dynamics_derivatives(robot, q, v, a)
    pq, pv = _pinocchio_id(robot, q, v, a)
    H = trees_api.mass_matrix(robot, q)  # the scale where both derivatives are 0
    close(dq, pq, PIN_RTOL, pv, H)
    close(dv, pv, PIN_RTOL, pq, H)
    if robot.floating:
        # the dynamics do not depend on where the robot is, nor on a Galilean boost
        assert np.abs(dq[:, :3]).max() == 0.0
        assert np.abs(dv[:, :3]).max() <= 1e-12 * max(np.abs(dv).max(), 1.0)


@SETTINGS
@given(st.data(), trees(max_joints=7))
def test_forward_dynamics_derivatives_equal_pinocchio(data, robot):
    q, v, _, tau = data.draw(states(robot))
    fq, fv, ft = zrp.forward_dynamics_derivatives(robot, q, v, tau)
    model = E.pinocchio_model(robot)
    qp, vp, _ = E.to_pinocchio(robot, q, v, np.zeros(robot.nv))
    tp = tau.copy()
    if robot.floating:
        tp[:3] = E.quat_matrix(q[3:7]).T @ tau[:3]
    data = model.createData()  # Pinocchio's results are views of it: kept while copied
    pq, pv, Minv = (np.array(x) for x in pin.computeABADerivatives(model, data, qp, vp, tp))
    Minv = np.triu(Minv) + np.triu(Minv, 1).T
    acc = pin.aba(model, model.createData(), qp, vp, tp)
    mq, mv, mt = E.fd_derivatives_from_pinocchio(robot, q, v, tau, pq, pv, Minv, acc)
    # H^-1 of a light link next to a heavy one is ill-conditioned: judge against its size
    cond = np.linalg.cond(trees_api.mass_matrix(robot, q))
    rtol = PIN_RTOL * max(1.0, cond / 1e4)
    close(fq, mq, rtol, mv, mt)
    close(fv, mv, rtol, mq, mt)
    close(ft, mt, rtol)


def _mujoco(robot, q, v):
    model = E.mujoco_model(robot)
    data = mujoco.MjData(model)
    data.qpos[:] = q
    data.qvel[:] = v
    return model, data


@SETTINGS
@given(st.data(), trees(max_joints=6))
def test_inverse_dynamics_derivatives_equal_mujoco_finite_differences(data, robot):
    q, v, a, _ = data.draw(states(robot))
    dq, dv = zrp.inverse_dynamics_derivatives(robot, q, v, a)
    model, d = _mujoco(robot, q, v)
    d.qacc[:] = a
    DfDq, DfDv, DfDa = (np.zeros((robot.nv, robot.nv)) for _ in range(3))
    mujoco.mjd_inverseFD(model, d, 1e-6, False, DfDq, DfDv, DfDa, None, None, None, None)
    # MuJoCo stores d f_i / d x_j at [j, i]
    close(dq, DfDq.T, MJ_RTOL, DfDv, DfDa)
    close(dv, DfDv.T, MJ_RTOL, DfDq, DfDa)


@SETTINGS
@given(st.data(), trees(max_joints=6))
def test_forward_dynamics_derivatives_equal_mujoco_finite_differences(data, robot):
    q, v, _, tau = data.draw(states(robot))
    fq, fv, ft = zrp.forward_dynamics_derivatives(robot, q, v, tau)
    model, d = _mujoco(robot, q, v)
    # explicit Euler with a unit step: the velocity rows of the transition are exactly
    # (d qacc / d q, 1 + d qacc / d v)
    model.opt.timestep = 1.0
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    d.qfrc_applied[:] = tau
    nv = robot.nv
    A = np.zeros((2 * nv, 2 * nv))
    mujoco.mjd_transitionFD(model, d, 1e-6, True, A, None, None, None)
    M = np.zeros((nv, nv))
    mujoco.mj_forward(model, d)
    mujoco.mj_fullM(model, d, M)
    Minv = np.linalg.inv(M)
    close(fq, A[nv:, :nv], MJ_RTOL, A[nv:, nv:] - np.eye(nv), Minv)
    close(fv, A[nv:, nv:] - np.eye(nv), MJ_RTOL, A[nv:, :nv], Minv)
    close(ft, Minv, 1e-9 * max(1.0, np.linalg.cond(M) / 1e4))


@SETTINGS
@given(st.data(), trees(max_joints=7, massless=True))
def test_regressor_equals_pinocchio_and_gives_inverse_dynamics(data, robot):
    q, v, a, _ = data.draw(states(robot))
    Y = zrp.regressor(robot, q, v, a)
    pi = zrp.inertial_parameters(robot)
    assert Y.shape == (robot.nv, 10 * (robot.n + robot.floating))
    assert pi.shape == (robot.n + robot.floating, 10)
    model = E.pinocchio_model(robot)
    qp, vp, ap = E.to_pinocchio(robot, q, v, a)
    pdata = model.createData()
    Yp = np.array(pin.computeJointTorqueRegressor(model, pdata, qp, vp, ap))
    # where the motion gives Y no entries but round-off: the scale of its accelerations
    floor = np.array(1.0 + np.abs(v).max() ** 2 + np.abs(a).max() + np.abs(robot.gravity).max())
    close(Y, E.regressor_from_pinocchio(robot, q, Yp), PIN_RTOL, floor)
    # Pinocchio's own parameters of the same links
    pins = [model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)]
    close(pi.ravel(), np.concatenate(pins), 1e-13)
    tau = trees_api.inverse_dynamics(robot, q, v, a)
    close(Y @ pi.ravel(), tau, 1e-13, Y * np.abs(pi.ravel()), floor * np.abs(pi).max())


@settings(max_examples=5, derandomize=True, deadline=None)
@given(st.data(), trees(min_joints=2, max_joints=5))
def test_batches_equal_single_states(data, robot):
    rows = [data.draw(states(robot)) for _ in range(6)]
    q, v, a, tau = (np.array([r[k] for r in rows]).reshape(2, 3, -1) for k in range(4))
    dq, dv = zrp.inverse_dynamics_derivatives(robot, q, v, a)
    fq, fv, ft = zrp.forward_dynamics_derivatives(robot, q, v, tau)
    Y = zrp.regressor(robot, q, v, a)
    assert dq.shape == dv.shape == fq.shape == (2, 3, robot.nv, robot.nv)
    for i in np.ndindex(2, 3):
        one = zrp.inverse_dynamics_derivatives(robot, q[i], v[i], a[i])
        assert np.array_equal(dq[i], one[0]) and np.array_equal(dv[i], one[1])
        one = zrp.forward_dynamics_derivatives(robot, q[i], v[i], tau[i])
        assert all(np.array_equal(x[i], y) for x, y in zip((fq, fv, ft), one, strict=True))
        assert np.array_equal(Y[i], zrp.regressor(robot, q[i], v[i], a[i]))


def test_a_serial_robot_has_its_arms_derivatives_and_regressor():
    arm = zrp.examples.puma_type()
    robot = Robot.from_arm(arm)
    rng = np.random.default_rng(3)
    q, qd, qdd = rng.standard_normal((3, 4, 6))
    for mine, ref in zip(zrp.inverse_dynamics_derivatives(robot, q, qd, qdd),
                         zrp.inverse_dynamics_derivatives(arm, q, qd, qdd), strict=True):
        close(mine, ref, 1e-12)
    for mine, ref in zip(zrp.forward_dynamics_derivatives(robot, q, qd, qdd),
                         zrp.forward_dynamics_derivatives(arm, q, qd, qdd), strict=True):
        close(mine, ref, 1e-10)
    close(zrp.regressor(robot, q, qd, qdd), zrp.regressor(arm, q, qd, qdd), 1e-13)
    assert np.array_equal(zrp.inertial_parameters(robot), zrp.inertial_parameters(arm))


def test_bad_arguments_are_named():
    robot = Robot.from_arm(zrp.examples.puma_type()).replace(floating=True)
    q = robot.neutral()
    with pytest.raises(zrp.StateError, match="q has shape"):
        zrp.inverse_dynamics_derivatives(robot, np.zeros(6), np.zeros(12), np.zeros(12))
    with pytest.raises(zrp.StateError, match="hand_wrench"):
        zrp.inverse_dynamics_derivatives(robot, q, np.zeros(12), np.zeros(12),
                                         hand_wrench=np.zeros(6))
    # the single-state path refuses them in compiled code, the checked path names them
    bad = q.copy()
    bad[8] = np.nan
    with pytest.raises(zrp.StateError, match="q: NaN"):
        zrp.forward_dynamics_derivatives(robot, bad, np.zeros(12), np.zeros(12))
    bad[3:] = 0.0
    with pytest.raises(zrp.StateError, match="quaternion"):
        zrp.inverse_dynamics_derivatives(robot, bad, np.zeros(12), np.zeros(12))
    massless = robot.replace(mass=np.zeros(6), inertia=np.zeros((6, 3, 3)))
    with pytest.raises(zrp.StateError, match="not positive definite"):
        zrp.forward_dynamics_derivatives(massless, q, np.zeros(12), np.zeros(12))


SWEEP = settings(max_examples=300, derandomize=True, deadline=None)


@pytest.mark.slow
@SWEEP
@given(st.data(), trees(max_joints=12, massless=True))
def test_sweep_inverse_dynamics_derivatives_and_regressor(data, robot):
    test_inverse_dynamics_derivatives_equal_pinocchio.hypothesis.inner_test(data, robot)
    test_regressor_equals_pinocchio_and_gives_inverse_dynamics.hypothesis.inner_test(data,
                                                                                     robot)


@pytest.mark.slow
@SWEEP
@given(st.data(), trees(max_joints=12))
def test_sweep_forward_dynamics_derivatives(data, robot):
    test_forward_dynamics_derivatives_equal_pinocchio.hypothesis.inner_test(data, robot)
    test_forward_dynamics_derivatives_equal_mujoco_finite_differences.hypothesis.inner_test(
        data, robot)
