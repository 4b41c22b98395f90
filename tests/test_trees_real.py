"""Whole robots from real files: zrp's tree dynamics against Pinocchio and MuJoCo, each
library reading the URDF itself (Pinocchio with its free flyer, MuJoCo's URDF importer with a
free joint added to the root body), on example-robot-data's humanoids and quadrupeds.

The floating-base coordinates are MuJoCo's; Pinocchio's are mapped as the README states
(tests/tree_engines.py). Joints are matched by name, so the orders are checked too.
"""

from __future__ import annotations

import warnings

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import tree_engines as te
from zrp.converters.robots import robots_dir

import zrp

FILES = {
    "talos": "talos_data/robots/talos_reduced.urdf",
    "solo12": "solo_description/robots/solo12.urdf",
    "go2": "go2_description/urdf/go2.urdf",
    "g1": "g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "hyq": "hyq_description/robots/hyq_no_sensors.urdf",
    "romeo": "romeo_description/urdf/romeo.urdf",
}
#: relative tolerances (of each quantity's largest entry): the same rigid-body dynamics in
#: double precision
RTOL = 1e-12
RTOL_FD = 1e-9


def close(a, b, rtol, floor=1e-300):
    a, b = np.asarray(a), np.asarray(b)
    scale = max(np.abs(a).max(initial=0.0), np.abs(b).max(initial=0.0), floor)
    err = np.abs(a - b).max(initial=0.0) / scale
    assert err <= rtol, f"relative error {err:.3g} > {rtol:g}"


def load(name: str) -> tuple[zrp.Robot, str]:
    path = str(robots_dir() / FILES[name])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return zrp.load(path, floating_base=True), path


def states(robot: zrp.Robot, count: int, seed: int):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.0, 1.0, (count, robot.nq))
    q[:, 3:7] /= np.linalg.norm(q[:, 3:7], axis=1, keepdims=True)
    return q, rng.normal(size=(count, robot.nv)), rng.normal(size=(count, robot.nv))


def pinocchio_order(model: pin.Model, robot: zrp.Robot):
    """Pinocchio's (q index, v index, nq) of each zrp joint, by name."""
    out = []
    for name in robot.joint_names:
        jid = model.getJointId(name)
        assert jid < model.njoints, f"Pinocchio has no joint {name!r}"
        out.append((model.joints[jid].idx_q, model.joints[jid].idx_v, model.joints[jid].nq))
    return out


def to_pinocchio(model, order, robot, q, v, a):
    qb, vb, ab = te.to_pinocchio(robot, q[:7], v[:6], a[:6])
    qp = pin.neutral(model)
    vp = np.zeros(model.nv)
    ap = np.zeros(model.nv)
    qp[:7], vp[:6], ap[:6] = qb, vb, ab
    for j, (iq, iv, nq) in enumerate(order):
        if nq == 2:  # a continuous joint: (cos, sin)
            qp[iq:iq + 2] = np.cos(q[7 + j]), np.sin(q[7 + j])
        else:
            qp[iq] = q[7 + j]
        vp[iv] = v[6 + j]
        ap[iv] = a[6 + j]
    return qp, vp, ap


@pytest.mark.parametrize("name", list(FILES))
def test_whole_robot_equals_pinocchio(name):
    robot, path = load(name)
    model = pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())
    model.gravity = pin.Motion(robot.gravity, np.zeros(3))
    data = model.createData()
    assert robot.nv == model.nv, (robot.nv, model.nv)
    order = pinocchio_order(model, robot)
    vidx = np.r_[0:6, [iv for _, iv, _ in order]]
    close(robot.total_mass(), pin.computeTotalMass(model), 1e-13)
    for q, v, a in zip(*states(robot, 3, seed=1), strict=True):
        qp, vp, ap = to_pinocchio(model, order, robot, q, v, a)
        tau = zrp.inverse_dynamics(robot, q, v, a)
        close(tau, te.force_from_pinocchio(robot, q, pin.rnea(model, data, qp, vp, ap)[vidx]),
              RTOL)
        H = pin.crba(model, data, qp)
        H = (np.triu(H) + np.triu(H, 1).T)[np.ix_(vidx, vidx)]
        close(zrp.mass_matrix(robot, q), te.matrix_from_pinocchio(robot, q, H), RTOL)
        # zrp's (MuJoCo's) zero acceleration holds pddot = 0; Pinocchio's spatial one does
        # not, so its nonLinearEffects is another vector: rnea at the mapped zero instead
        _, _, a0 = to_pinocchio(model, order, robot, q, v, np.zeros(robot.nv))
        close(zrp.bias_forces(robot, q, v),
              te.force_from_pinocchio(robot, q, pin.rnea(model, data, qp, vp, a0)[vidx]),
              RTOL, floor=np.abs(tau).max())
        for method in ("articulated", "paper"):
            if name == "romeo":  # massless finger tips: H is singular, and zrp says so
                with pytest.raises(zrp.StateError, match="'RFinger13'|not positive definite"):
                    zrp.forward_dynamics(robot, q, v, tau, method=method)
                continue
            close(zrp.forward_dynamics(robot, q, v, tau, method=method), a, RTOL_FD)
        T = np.eye(robot.nv)
        T[:3, :3] = te.quat_matrix(q[3:7]).T
        Ag = pin.ccrba(model, data, qp, vp)[:, vidx] @ T
        close(zrp.centroidal_momentum_matrix(robot, q), Ag, RTOL, floor=robot.total_mass())
        close(zrp.center_of_mass(robot, q), pin.centerOfMass(model, data, qp), RTOL, floor=1.0)
        # every link's frame where Pinocchio has it as a body frame
        pin.framesForwardKinematics(model, data, qp)
        links = [f.name for f in model.frames if f.type == pin.FrameType.BODY
                 and f.name in robot.links]
        assert len(links) >= robot.n
        R, p = zrp.frame_poses(robot, q, links)
        for k, link in enumerate(links):
            M = data.oMf[model.getFrameId(link, pin.FrameType.BODY)]
            close(p[k], M.translation, RTOL, floor=1.0)
            close(R[k], M.rotation, RTOL, floor=1.0)


def mujoco_urdf(path: str, robot: zrp.Robot) -> mujoco.MjModel:
    """MuJoCo's own URDF importer on the file (geometry dropped, fixed links kept as bodies),
    a free joint on the root body, everything but rigid-body dynamics off (the harness's
    :func:`~zrp.validation.mujoco_engine.rigid_body_only`)."""
    from zrp.validation.mujoco_engine import _strip_urdf_geometry, rigid_body_only

    spec = mujoco.MjSpec.from_string(_strip_urdf_geometry(path))
    spec.compiler.fusestatic = False
    spec.compiler.discardvisual = True
    spec.worldbody.first_body().add_freejoint()
    spec.option.gravity = robot.gravity
    m = spec.compile()
    rigid_body_only(m)
    return m


@pytest.mark.parametrize("name", ["talos", "solo12"])
def test_whole_robot_equals_mujoco(name):
    robot, path = load(name)
    m = mujoco_urdf(path, robot)
    assert m.nv == robot.nv
    dofs = np.r_[0:6, [m.jnt_dofadr[m.joint(n).id] for n in robot.joint_names]]
    qadr = np.r_[0:7, [m.jnt_qposadr[m.joint(n).id] for n in robot.joint_names]]
    d = mujoco.MjData(m)
    for q, v, a in zip(*states(robot, 3, seed=2), strict=True):
        d.qpos[qadr] = q
        d.qvel[dofs] = v
        d.qacc[dofs] = a
        mujoco.mj_inverse(m, d)
        tau = zrp.inverse_dynamics(robot, q, v, a)
        close(tau, d.qfrc_inverse[dofs], RTOL)
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        close(zrp.mass_matrix(robot, q), M[np.ix_(dofs, dofs)], RTOL)
        close(zrp.bias_forces(robot, q, v), d.qfrc_bias[dofs], RTOL, floor=np.abs(tau).max())
        close(zrp.center_of_mass(robot, q), d.subtree_com[1], RTOL, floor=1.0)
        d.qfrc_applied[dofs] = tau
        mujoco.mj_forward(m, d)
        close(zrp.forward_dynamics(robot, q, v, tau), d.qacc[dofs], RTOL_FD)
        links = [n for n in robot.links if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) >= 0]
        R, p = zrp.frame_poses(robot, q, links)
        for k, link in enumerate(links):
            close(p[k], d.xpos[m.body(link).id], RTOL, floor=1.0)
            close(R[k].ravel(), d.xmat[m.body(link).id], RTOL, floor=1.0)
