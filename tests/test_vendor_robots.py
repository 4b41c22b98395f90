"""Real robots no one here wrote (example-robot-data): from_urdf against Pinocchio and MuJoCo
loading the vendor's URDF themselves."""

from __future__ import annotations

import sys

import mujoco
import numpy as np
import pin_direct
import pinocchio as pin
import pytest
import zrp.converters
from lxml import etree
from zrp.converters import robots
from zrp.validation.states import random_states

import zrp

# The import and the engines read the same numbers; what differs is the order of operations
# (frames composed by the importer vs inside each engine): round-off, ~1e-14 seen. 1e-9 is the
# issue's bar for every comparison.
RTOL = 1e-9
# Tool frame entries (rotation, metres): round-off of a few composed transforms.
POSE_ATOL = 1e-12
STATES = 1000


def rel_batch(a: np.ndarray, b: np.ndarray) -> float:
    """Worst over states of the difference relative to each state's largest reference entry."""
    a, b = np.asarray(a), np.asarray(b)
    axes = tuple(range(1, a.ndim))
    scale = np.maximum(np.abs(b).max(axis=axes), 1e-300)
    return float((np.abs(a - b).max(axis=axes) / scale).max())


def pinocchio_vendor(name: str, arm: zrp.Arm, *, reduce: bool = True):
    """Pinocchio loading the vendor URDF, every joint off the chain locked at zero: with
    ``buildReducedModel``, or (``reduce=False``) left in the model, to be held at zero rate and
    acceleration (so100 names a joint and a link "gripper", which buildReducedModel refuses).

    Returns:
        (model, data, tip frame, base placement, configuration of q (N, n) -> (N, nq),
        velocity indices of the arm's joints, number of joints locked).
    """
    r = robots.robot(name)
    full = pin.buildModelFromUrdf(str(robots.robot_path(name)))
    lock = [i for i in range(1, full.njoints) if full.names[i] not in arm.joint_names]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock and reduce else full
    ids = [model.getJointId(j) for j in arm.joint_names]
    if reduce:
        assert ids == list(range(1, model.njoints))
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    base = data.oMf[model.getFrameId(r.base_link, pin.FrameType.BODY)].copy()
    model.gravity = pin.Motion(base.rotation @ arm.gravity, np.zeros(3))
    joints = [model.joints[i] for i in ids]

    def configuration(q):
        Q = np.tile(pin.neutral(model), (len(q), 1))
        for k, j in enumerate(joints):
            if j.nq == 2:  # continuous: (cos, sin)
                Q[:, j.idx_q], Q[:, j.idx_q + 1] = np.cos(q[:, k]), np.sin(q[:, k])
            else:
                Q[:, j.idx_q] = q[:, k]
        return Q

    tip = model.getFrameId(r.tip_link, pin.FrameType.BODY)
    return (model, model.createData(), tip, base, configuration,
            np.array([j.idx_v for j in joints]), len(lock))


def mujoco_vendor(name: str, arm: zrp.Arm):
    """MuJoCo loading the vendor URDF: <visual>/<collision> dropped (their meshes are not
    needed, the inertials are untouched), fusestatic off so that the tip link stays a body,
    passive forces, limits and the mimic finger's equality switched off."""
    root = etree.parse(str(robots.robot_path(name))).getroot()
    for el in list(root.iter("visual", "collision")):
        el.getparent().remove(el)
    extension = etree.SubElement(root, "mujoco")
    etree.SubElement(extension, "compiler", fusestatic="false", discardvisual="true")
    m = mujoco.MjSpec.from_string(etree.tostring(root).decode()).compile()
    m.dof_damping[:] = m.dof_frictionloss[:] = m.dof_armature[:] = 0.0
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
                              | mujoco.mjtDisableBit.mjDSBL_CONTACT)
    r = robots.robot(name)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    b = m.body(r.base_link).id
    R_b, p_b = d.xmat[b].reshape(3, 3).copy(), d.xpos[b].copy()
    m.opt.gravity[:] = R_b @ arm.gravity
    ids = [m.joint(j).id for j in arm.joint_names]
    return m, m.jnt_qposadr[ids], m.jnt_dofadr[ids], m.body(r.tip_link).id, (R_b, p_b)


@pytest.fixture(scope="module", params=["ur5", "panda"])
def vendor(request):
    name = request.param
    arm = robots.load_robot(name)
    q, qd, qdd = random_states(arm, STATES, seed=11)
    return name, arm, q, qd, qdd


def test_import_agrees_with_pinocchio_loading_the_vendor_urdf(vendor):
    name, arm, q, qd, qdd = vendor
    model, data, tip, base, configuration, _, locked = pinocchio_vendor(name, arm)
    assert locked == (2 if name == "panda" else 0)  # the Panda's fingers
    direct, ddata, hand = pin_direct.build(arm)
    Q = configuration(q)
    tau_v = np.empty_like(q)
    tau_d = np.empty_like(q)
    H_v = np.empty((len(q), arm.n, arm.n))
    H_d = np.empty_like(H_v)
    T_v = np.empty((len(q), 4, 4))
    T_d = np.empty_like(T_v)
    for i in range(len(q)):
        tau_v[i] = pin.rnea(model, data, Q[i], qd[i], qdd[i])
        tau_d[i] = pin.rnea(direct, ddata, q[i], qd[i], qdd[i])
        H_v[i] = pin.crba(model, data, Q[i])
        H_d[i] = pin.crba(direct, ddata, q[i])
        pin.framesForwardKinematics(model, data, Q[i])
        pin.framesForwardKinematics(direct, ddata, q[i])
        T_v[i] = base.actInv(data.oMf[tip]).homogeneous
        T_d[i] = ddata.oMf[hand].homogeneous
    H_v, H_d = np.triu(H_v), np.triu(H_d)
    assert rel_batch(tau_d, tau_v) < RTOL
    assert rel_batch(H_d, H_v) < RTOL
    assert np.abs(T_d - T_v).max() < POSE_ATOL
    # zrp's own algorithms on the imported arm
    assert rel_batch(zrp.inverse_dynamics(arm, q, qd, qdd), tau_v) < RTOL
    assert rel_batch(np.triu(zrp.mass_matrix(arm, q)), H_v) < RTOL
    R, p = zrp.forward_kinematics(arm, q)
    assert np.abs(p - T_v[:, :3, 3]).max() < POSE_ATOL
    assert np.abs(R @ arm.hand_rotation - T_v[:, :3, :3]).max() < POSE_ATOL


def test_import_agrees_with_mujoco_loading_the_vendor_urdf(vendor):
    """Joints off the chain (the Panda's fingers) are held at zero with zero rate and
    acceleration: then their bodies move rigidly with the hand, as the locked import says."""
    name, arm, q, qd, qdd = vendor
    m, iq, iv, tip, (R_b, p_b) = mujoco_vendor(name, arm)
    d = mujoco.MjData(m)
    full = np.zeros((m.nv, m.nv))
    tau = np.empty_like(q)
    H = np.empty((len(q), arm.n, arm.n))
    T = np.empty((len(q), 4, 4))
    for i in range(len(q)):
        d.qpos[:] = d.qvel[:] = d.qacc[:] = 0.0
        d.qpos[iq], d.qvel[iv], d.qacc[iv] = q[i], qd[i], qdd[i]
        mujoco.mj_inverse(m, d)
        tau[i] = d.qfrc_inverse[iv]
        mujoco.mj_fullM(m, d, full)
        H[i] = full[np.ix_(iv, iv)]
        T[i] = np.eye(4)
        T[i, :3, :3] = R_b.T @ d.xmat[tip].reshape(3, 3)
        T[i, :3, 3] = R_b.T @ (d.xpos[tip] - p_b)
    assert rel_batch(zrp.inverse_dynamics(arm, q, qd, qdd), tau) < RTOL
    assert rel_batch(zrp.mass_matrix(arm, q), H) < RTOL
    R, p = zrp.forward_kinematics(arm, q)
    assert np.abs(p - T[:, :3, 3]).max() < POSE_ATOL
    assert np.abs(R @ arm.hand_rotation - T[:, :3, :3]).max() < POSE_ATOL


@pytest.mark.parametrize("name", robots.robot_names())
def test_every_known_robot_imports_and_agrees_with_pinocchio_and_mujoco(name):
    arm = robots.load_robot(name)
    model, data, tip, base, configuration, iv, _ = pinocchio_vendor(name, arm, reduce=False)
    direct, ddata, hand = pin_direct.build(arm)
    q, qd, qdd = random_states(arm, 50, seed=12)
    Q = configuration(q)
    v, a = np.zeros((len(q), model.nv)), np.zeros((len(q), model.nv))
    v[:, iv], a[:, iv] = qd, qdd
    tau_z = zrp.inverse_dynamics(arm, q, qd, qdd)
    for i in range(len(q)):
        tau = pin.rnea(model, data, Q[i], v[i], a[i])[iv]
        assert rel_batch(tau_z[i][None], tau[None]) < RTOL
        pin.framesForwardKinematics(model, data, Q[i])
        pin.framesForwardKinematics(direct, ddata, q[i])
        np.testing.assert_allclose(ddata.oMf[hand].homogeneous,
                                   base.actInv(data.oMf[tip]).homogeneous, atol=POSE_ATOL)
    m, iq, iv, _, _ = mujoco_vendor(name, arm)
    d = mujoco.MjData(m)
    for i in range(len(q)):
        d.qpos[:] = d.qvel[:] = d.qacc[:] = 0.0
        d.qpos[iq], d.qvel[iv], d.qacc[iv] = q[i], qd[i], qdd[i]
        mujoco.mj_inverse(m, d)
        assert rel_batch(tau_z[i][None], d.qfrc_inverse[iv][None]) < RTOL


def test_panda_fingers_are_locked_and_lumped_into_the_hand():
    arm, chain = zrp.converters.urdf.import_urdf(robots.robot_path("panda"),
                                                 base_link="panda_link0",
                                                 tip_link="panda_hand_tcp")
    assert chain.locked == ("panda_finger_joint1", "panda_finger_joint2")
    assert {"panda_hand", "panda_leftfinger", "panda_rightfinger"} <= set(chain.links[-1])
    assert arm.mass[-1] == pytest.approx(0.735522 + 0.73 + 2 * 0.015, rel=1e-15)


def test_unknown_robot_lists_the_known_ones():
    with pytest.raises(zrp.ModelError, match="unknown robot 'r2d2'; valid: ur3, ur5, .*panda"):
        robots.robot_path("r2d2")
    with pytest.raises(zrp.ModelError, match="unknown robot"):
        robots.load_robot("r2d2")


def test_missing_example_robot_data_is_a_model_error(monkeypatch):
    monkeypatch.setattr(sys, "path", [])
    with pytest.raises(zrp.ModelError, match="example-robot-data is not installed.*ur5"):
        robots.robot_path("ur5")
