"""Whole robots: every tree algorithm against MuJoCo and Pinocchio on random trees.

The trees are drawn by :func:`zrp.validation.strategies.trees` (branching, prismatic joints,
massless links, fixed and floating bases) and given to MuJoCo and Pinocchio directly
(:mod:`tree_engines`); each library computes from its own model. Floating-base coordinates are
MuJoCo's, mapped to Pinocchio's free flyer as the README states.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import tree_engines as te
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from zrp.validation.strategies import trees

import zrp
from zrp.errors import ModelError, StateError
from zrp.robot import Frame, Robot

SETTINGS = settings(max_examples=25, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])
#: relative tolerances: the recursions against each library's own
RTOL = 1e-12
RTOL_FD = 1e-9


def close(a, b, rtol, floor=1e-300):
    """|a - b| <= rtol * the larger magnitude (at least ``floor``, the problem's own scale
    where the values themselves may vanish: a bias of 1e-19 against one of 1e-36)."""
    a, b = np.asarray(a), np.asarray(b)
    scale = max(np.abs(a).max(initial=0.0), np.abs(b).max(initial=0.0), floor)
    err = np.abs(a - b).max(initial=0.0) / scale
    assert err <= rtol, f"relative error {err:.3g} > {rtol:g}"


def state(robot: Robot, rng: np.random.Generator):
    q = rng.uniform(-2, 2, robot.nq)
    if robot.floating:
        q[3:7] /= np.linalg.norm(q[3:7])
    return q, rng.normal(size=robot.nv), rng.normal(size=robot.nv)


def mujoco_state(m, robot, q, v, a=None):
    d = mujoco.MjData(m)
    d.qpos[:] = q
    d.qvel[:] = v
    if a is not None:
        d.qacc[:] = a
    return d


#: MuJoCo refuses a moving body without mass; massless links are compared with Pinocchio
MUJOCO_TREES = trees(max_joints=7)


@SETTINGS
@given(MUJOCO_TREES, st.integers(0, 2**31))
def test_dynamics_equal_mujoco(robot, seed):
    m = te.mujoco_model(robot)
    rng = np.random.default_rng(seed)
    q, v, a = state(robot, rng)
    d = mujoco_state(m, robot, q, v, a)
    mujoco.mj_inverse(m, d)
    close(zrp.inverse_dynamics(robot, q, v, a), d.qfrc_inverse, RTOL)
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    close(zrp.mass_matrix(robot, q), M, RTOL)
    close(zrp.bias_forces(robot, q, v), d.qfrc_bias, RTOL, floor=np.abs(d.qfrc_inverse).max())
    tau = rng.normal(size=robot.nv)
    d.qfrc_applied[:] = tau
    mujoco.mj_forward(m, d)
    # accelerations to the conditioning of H; the equations of motion with MuJoCo's own H and
    # C + g hold to round-off however H is conditioned (parallel prismatic joints)
    rtol_fd = max(RTOL_FD, 1e-13 * np.linalg.cond(M))
    for method in ("articulated", "paper"):
        qdd = zrp.forward_dynamics(robot, q, v, tau, method=method)
        close(qdd, d.qacc, rtol_fd)
        close(M @ qdd + d.qfrc_bias, tau, RTOL_FD, floor=np.abs(d.qfrc_bias).max())


@SETTINGS
@given(trees(max_joints=7, massless=True), st.integers(0, 2**31))
def test_dynamics_equal_pinocchio(robot, seed):
    model = te.pinocchio_model(robot)
    data = model.createData()
    rng = np.random.default_rng(seed)
    q, v, a = state(robot, rng)
    qp, vp, ap = te.to_pinocchio(robot, q, v, a)
    close(zrp.inverse_dynamics(robot, q, v, a),
          te.force_from_pinocchio(robot, q, pin.rnea(model, data, qp, vp, ap)), RTOL)
    H = pin.crba(model, data, qp)
    H = np.triu(H) + np.triu(H, 1).T
    close(zrp.mass_matrix(robot, q), te.matrix_from_pinocchio(robot, q, H), RTOL)
    tau = zrp.inverse_dynamics(robot, q, v, a)
    taup = tau.copy()
    if robot.floating:
        taup[:3] = te.quat_matrix(q[3:7]).T @ tau[:3]
    ap_fd = pin.aba(model, data, qp, vp, taup)
    # Pinocchio's base acceleration back to zrp's: R (a + omega x v)
    if robot.floating:
        R = te.quat_matrix(q[3:7])
        ap_fd = ap_fd.copy()
        ap_fd[:3] = R @ (ap_fd[:3] + np.cross(vp[3:6], vp[:3]))
    # accelerations to the conditioning of H (two massless links turning about one axis make
    # it singular: then Pinocchio divides by zero and zrp says H is not positive definite)
    cond = np.linalg.cond(H)
    if not cond < 1e12:
        try:
            qdd = zrp.forward_dynamics(robot, q, v, tau)
        except StateError as exc:
            assert "not positive definite" in str(exc)
        else:  # nearly singular: the equations of motion still hold, with Pinocchio's H
            Hz = te.matrix_from_pinocchio(robot, q, H)
            close(Hz @ qdd + zrp.bias_forces(robot, q, v), tau, 1e-6)
        return
    close(ap_fd, a, max(1e-8, 1e-14 * cond))
    close(zrp.forward_dynamics(robot, q, v, tau), ap_fd, max(RTOL_FD, 1e-14 * cond))


@SETTINGS
@given(MUJOCO_TREES, st.integers(0, 2**31))
def test_kinematics_equal_mujoco_and_pinocchio(robot, seed):
    m = te.mujoco_model(robot)
    rng = np.random.default_rng(seed)
    q, v, _ = state(robot, rng)
    d = mujoco_state(m, robot, q, v)
    mujoco.mj_forward(m, d)
    links = list(robot.link_names)
    R, p = zrp.frame_poses(robot, q, links)
    J = zrp.frame_jacobian(robot, q, links)
    for k, name in enumerate(links):
        b = m.body(name).id
        close(p[k], d.xpos[b], RTOL, floor=1.0)
        close(R[k].ravel(), d.xmat[b], RTOL, floor=1.0)
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacBody(m, d, jp, jr, b)
        close(J[k], np.vstack([jp, jr]), RTOL, floor=1.0)
    # the tool frame: MuJoCo's Jacobian of that point of its body
    Rt, pt = zrp.frame_poses(robot, q, "tool")
    tool = robot.frame("tool")
    b = m.body(tool.link).id
    j = robot.link_index(tool.link)
    offset = tool.position - robot.centres[j]
    close(pt, d.xpos[b] + d.xmat[b].reshape(3, 3) @ offset, RTOL, floor=1.0)
    close(Rt, d.xmat[b].reshape(3, 3) @ tool.rotation, RTOL, floor=1.0)
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jp, jr, pt, b)
    close(zrp.frame_jacobian(robot, q, "tool"), np.vstack([jp, jr]), RTOL, floor=1.0)
    # mass centre: MuJoCo's subtree of the base link
    close(zrp.center_of_mass(robot, q), d.subtree_com[m.body(robot.base_link).id], RTOL,
          floor=1.0)
    # centroidal momentum and the mass centre's Jacobian: Pinocchio (its fixed base leaves the
    # base link's mass out, so compare fixed bases without it)
    if not robot.floating:
        robot = robot.replace(base_mass=0.0, base_inertia=np.zeros((3, 3)))
    model = te.pinocchio_model(robot)
    data = model.createData()
    qp, vp, _ = te.to_pinocchio(robot, q, v, v)
    T = np.eye(robot.nv)
    if robot.floating:
        T[:3, :3] = te.quat_matrix(q[3:7]).T
    Ag = np.reshape(pin.ccrba(model, data, qp, vp), (6, -1)) @ T  # (6,) when nv = 1
    close(zrp.centroidal_momentum_matrix(robot, q), Ag, RTOL, floor=robot.total_mass())
    close(zrp.center_of_mass_jacobian(robot, q),
          np.reshape(pin.jacobianCenterOfMass(model, data, qp), (3, -1)) @ T, RTOL, floor=1.0)
    close(zrp.center_of_mass(robot, q), pin.centerOfMass(model, data, qp), RTOL, floor=1.0)


def test_serial_robot_is_the_arm():
    """The paper's arm as a tree gives the serial kernels' numbers (eqs 17-29, 39-44)."""
    arm = zrp.examples.puma_type()
    robot = Robot.from_arm(arm)
    rng = np.random.default_rng(3)
    q, qd, qdd = rng.normal(size=(3, 5, 6))
    close(zrp.inverse_dynamics(robot, q, qd, qdd), zrp.inverse_dynamics(arm, q, qd, qdd), 1e-13)
    close(zrp.mass_matrix(robot, q), zrp.mass_matrix(arm, q), 1e-13)
    close(zrp.bias_forces(robot, q, qd), zrp.bias_forces(arm, q, qd), 1e-13)
    tau = zrp.inverse_dynamics(arm, q, qd, qdd)
    for method in ("articulated", "paper"):
        close(zrp.forward_dynamics(robot, q, qd, tau, method=method), qdd, 1e-9)
    R, p = zrp.forward_kinematics(arm, q)
    Rt, pt = zrp.frame_poses(robot, q, arm.tip_link)
    close(pt, p, 1e-13)
    close(Rt, R @ arm.hand_rotation, 1e-13)  # the tool frame: R_n(q) times its zero pose
    close(zrp.frame_jacobian(robot, q, arm.tip_link), zrp.jacobian(arm, q), 1e-13)


def test_batches_and_single_states():
    robot = Robot.from_arm(zrp.examples.puma_type()).replace(floating=True, base_mass=3.0,
                                                              base_inertia=np.eye(3))
    rng = np.random.default_rng(0)
    q = rng.normal(size=(2, 3, robot.nq))
    v, a = rng.normal(size=(2, 2, 3, robot.nv))
    tau = zrp.inverse_dynamics(robot, q, v, a)
    assert tau.shape == (2, 3, robot.nv)
    for i in range(2):
        for k in range(3):
            close(tau[i, k], zrp.inverse_dynamics(robot, q[i, k], v[i, k], a[i, k]), 1e-15)
    assert zrp.mass_matrix(robot, q).shape == (2, 3, 12, 12)
    assert zrp.frame_poses(robot, q)[0].shape == (2, 3, 1, 3, 3)
    assert zrp.frame_jacobian(robot, q, "hand").shape == (2, 3, 6, 12)
    assert zrp.centroidal_momentum_matrix(robot, q).shape == (2, 3, 6, 12)
    # gravity per state broadcasts
    g = rng.normal(size=(3, 3))
    tau_g = zrp.inverse_dynamics(robot, q[0], v[0], a[0], gravity=g)
    close(tau_g[1], zrp.inverse_dynamics(robot, q[0, 1], v[0, 1], a[0, 1], gravity=g[1]), 1e-15)


def test_bad_states_name_the_argument():
    robot = Robot.from_arm(zrp.examples.puma_type()).replace(floating=True, base_mass=1.0,
                                                              base_inertia=np.eye(3))
    q = robot.neutral()
    v = np.zeros(robot.nv)
    with pytest.raises(StateError, match=r"q has shape \(6,\); robot 'puma-type' has nq = 13"):
        zrp.inverse_dynamics(robot, np.zeros(6), v, v)
    with pytest.raises(StateError, match=r"v: NaN or inf at index \(2,\)"):
        zrp.inverse_dynamics(robot, q, np.where(np.arange(12) == 2, np.nan, 0.0), v)
    bad = q.copy()
    bad[3:7] = 0.0
    with pytest.raises(StateError, match="quaternion q\\[..., 3:7\\] is zero"):
        zrp.mass_matrix(robot, bad)
    with pytest.raises(StateError, match="method: expected one of"):
        zrp.forward_dynamics(robot, q, v, v, method="fast")
    with pytest.warns(DeprecationWarning, match='method="paper"'):
        zrp.forward_dynamics(robot, q, v, v, method="crb")
    with pytest.raises(ModelError, match="no link 'nose'"):
        zrp.frame_poses(robot, q, "nose")


@pytest.mark.parametrize("change, message", [
    (dict(parents=[-1, 0, 3, 1, 2, 3]), r"joint 'j3': parent: 3 is a joint after it"),
    (dict(parents=[-1, 0, 2, 1, 2, 3]), r"joint 'j3': parent: 2 is itself"),
    (dict(axes=np.tile([0.0, 0.0, 2.0], (6, 1))), r"joint 'j1': axis: must be a unit vector"),
    (dict(mass=[1, 1, -1, 1, 1, 1]), r"joint 'j3': mass: must be >= 0"),
    (dict(frames=(Frame("f", "nowhere", np.zeros(3)),)), r"frame 'f': link 'nowhere' is not"),
    (dict(frames=(Frame("f", "base", np.zeros(3), 2 * np.eye(3)),)), r"not a rotation matrix"),
    (dict(base_link="link2"), r"link name 'link2' is used twice"),
    (dict(damping=[0, 0, -1, 0, 0, 0]), r"joint 'j3': damping: must be >= 0"),
])
def test_bad_robots_name_the_field(change, message):
    arm = zrp.examples.puma_type()
    robot = Robot.from_arm(arm).replace(joint_names=tuple(f"j{k + 1}" for k in range(6)))
    with pytest.raises(ModelError, match=message):
        robot.replace(**change)
