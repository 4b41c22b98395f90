"""MuJoCo and Pinocchio models built directly from a robot's numbers (no converter involved).

Every link's frame is base-aligned at the zero position and sits at its joint's centre; a
floating base is MuJoCo's free joint and Pinocchio's free flyer. The two libraries then compute
from their own models; :func:`to_pinocchio` and :func:`from_pinocchio` are the mapping between
zrp's (MuJoCo's) floating-base coordinates and Pinocchio's, as the README states it.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
from zrp.converters.mjcf import set_mass_properties

from zrp.robot import Robot


def _full(inertia: np.ndarray) -> list[float]:
    I = inertia  # noqa: E741
    return [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]


def _inertial(body, mass: float, com: np.ndarray, inertia: np.ndarray) -> None:
    """A body's mass properties; a massless body is given none (MuJoCo refuses a zero
    fullinertia, and a body without an inertial is massless)."""
    if mass > 0:
        body.mass = mass
        body.ipos = com
        body.fullinertia = _full(inertia)
        body.explicitinertial = True


def mujoco_model(robot: Robot) -> mujoco.MjModel:
    """The robot as a MuJoCo model, constraints and passive forces off, its gravity."""
    spec = mujoco.MjSpec()
    spec.option.gravity = np.asarray(robot.gravity, float)
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    spec.compiler.balanceinertia = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    world = spec.worldbody
    base = world.add_body(name=robot.base_link)
    if robot.floating:
        base.add_freejoint(name="root")
    _inertial(base, robot.base_mass, robot.base_com, robot.base_inertia)
    bodies = []
    for j in range(robot.n):
        p = int(robot.parents[j])
        parent = base if p < 0 else bodies[p]
        origin = np.zeros(3) if p < 0 else robot.centres[p]
        body = parent.add_body(name=robot.link_names[j], pos=robot.centres[j] - origin)
        kind = mujoco.mjtJoint.mjJNT_SLIDE if robot.prismatic[j] else mujoco.mjtJoint.mjJNT_HINGE
        body.add_joint(name=robot.joint_names[j], type=kind, axis=robot.axes[j])
        _inertial(body, robot.mass[j], robot.com[j] - robot.centres[j], robot.inertia[j])
        bodies.append(body)
    m = spec.compile()
    # MuJoCo's compiler diagonalises each inertia with an iterative eigensolver whose
    # round-off reaches 1e-8 for nearly equal principal moments; the project's exact
    # properties set back (as zrp's own MJCF converter does)
    exact = {m.body(robot.link_names[j]).id: (robot.mass[j], robot.com[j] - robot.centres[j],
                                              robot.inertia[j])
             for j in range(robot.n) if robot.mass[j] > 0}
    if robot.base_mass > 0:
        exact[m.body(robot.base_link).id] = (robot.base_mass, robot.base_com, robot.base_inertia)
    set_mass_properties(m, exact)
    return m


def pinocchio_model(robot: Robot) -> pin.Model:
    """The robot as a Pinocchio model (free flyer for a floating base), its gravity."""
    model = pin.Model()
    model.gravity = pin.Motion(np.asarray(robot.gravity, float), np.zeros(3))
    root = 0
    if robot.floating:
        root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    model.appendBodyToJoint(root, pin.Inertia(robot.base_mass, robot.base_com,
                                              robot.base_inertia), pin.SE3.Identity())
    ids = []
    for j in range(robot.n):
        p = int(robot.parents[j])
        parent = root if p < 0 else ids[p]
        origin = np.zeros(3) if p < 0 else robot.centres[p]
        joint = (pin.JointModelPrismaticUnaligned(robot.axes[j]) if robot.prismatic[j]
                 else pin.JointModelRevoluteUnaligned(robot.axes[j]))
        jid = model.addJoint(parent, joint, pin.SE3(np.eye(3), robot.centres[j] - origin),
                             robot.joint_names[j])
        model.appendBodyToJoint(jid, pin.Inertia(robot.mass[j], robot.com[j] - robot.centres[j],
                                                 robot.inertia[j]), pin.SE3.Identity())
        ids.append(jid)
    return model


def quat_matrix(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(quat, float) / np.linalg.norm(quat))
    return m.reshape(3, 3)


def to_pinocchio(robot: Robot, q, v, a):
    """zrp's (MuJoCo's) q, v, a as Pinocchio's: quaternion (x, y, z, w); base velocity and
    acceleration in base axes, spatial (Pinocchio's a is the derivative of its body-frame v:
    the origin's acceleration in base axes less omega x v)."""
    q, v, a = (np.array(x, float) for x in (q, v, a))
    if not robot.floating:
        return q, v, a
    R = quat_matrix(q[3:7])
    qp = np.concatenate([q[:3], q[4:7], q[3:4], q[7:]])
    vp = v.copy()
    ap = a.copy()
    vp[:3] = R.T @ v[:3]
    ap[:3] = R.T @ a[:3] - np.cross(v[3:6], vp[:3])
    return qp, vp, ap


def force_from_pinocchio(robot: Robot, q, tau):
    """Pinocchio's generalized force (base force in base axes) in zrp's (world axes)."""
    tau = np.array(tau, float)
    if robot.floating:
        tau[:3] = quat_matrix(q[3:7]) @ tau[:3]
    return tau


def matrix_from_pinocchio(robot: Robot, q, M):
    """Pinocchio's mass matrix in zrp's coordinates: T^T M T with T = diag(R^T, 1)."""
    M = np.array(M, float)
    if robot.floating:
        T = np.eye(robot.nv)
        T[:3, :3] = quat_matrix(q[3:7]).T
        M = T.T @ M @ T
    return M


# -- derivatives: Pinocchio's free-flyer tangent and velocities mapped to zrp's (MuJoCo's) -------


def _skew(x) -> np.ndarray:
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def _maps(robot: Robot, q, v):
    """R, x = R^T pdot, Tf = diag(R, 1) (forces and accelerations to zrp's rows) and
    T = diag(R^T, 1) (zrp's tangent and velocity to Pinocchio's)."""
    R = quat_matrix(q[3:7])
    Tf = np.eye(robot.nv)
    Tf[:3, :3] = R
    return R, R.T @ v[:3], Tf, Tf.T.copy()


def id_derivatives_from_pinocchio(robot: Robot, q, v, a, dq, dv, M, tau):
    """zrp's d tau / d q (MuJoCo's tangent) and d tau / d v from Pinocchio's
    ``computeRNEADerivatives`` (``dq, dv, M`` at Pinocchio's q, v, a; ``tau`` its rnea).

    tau = Tf(q) rnea(q, T(q) v, A(q, v, a)) with A's linear part R^T pddot - omega x R^T pdot:
    the chain rule, with d(R^T z) / d omega = [R^T z]x and d(R w) / d omega = -R [w]x."""
    if not robot.floating:
        return dq, dv
    R, x, Tf, T = _maps(robot, q, v)
    w = v[3:6]
    y = R.T @ a[:3]
    Vq = np.zeros((robot.nv, robot.nv))
    Vq[:3, 3:6] = _skew(x)
    Aq = np.zeros_like(Vq)
    Aq[:3, 3:6] = _skew(y) - _skew(w) @ _skew(x)
    Av = np.zeros_like(Vq)
    Av[:3, :3] = -_skew(w) @ R.T
    Av[:3, 3:6] = _skew(x)
    out_q = Tf @ (dq @ T + dv @ Vq + M @ Aq)
    out_q[:3, 3:6] -= R @ _skew(tau[:3])
    return out_q, Tf @ (dv @ T + M @ Av)


def fd_derivatives_from_pinocchio(robot: Robot, q, v, tau, dq, dv, Minv, a):
    """zrp's d qdd / d q, d qdd / d v, d qdd / d tau from Pinocchio's
    ``computeABADerivatives`` (at Pinocchio's q, v and tau_pin = T tau; ``a`` its aba).

    qdd = Tf a_pin + (R (omega x R^T pdot), 0) with a_pin = aba(q, T v, T tau)."""
    if not robot.floating:
        return dq, dv, Minv
    R, x, Tf, T = _maps(robot, q, v)
    w = v[3:6]
    t = R.T @ tau[:3]
    Vq = np.zeros((robot.nv, robot.nv))
    Vq[:3, 3:6] = _skew(x)
    Tq = np.zeros_like(Vq)
    Tq[:3, 3:6] = _skew(t)
    out_q = Tf @ (dq @ T + dv @ Vq + Minv @ Tq)
    out_q[:3, 3:6] += -R @ _skew(a[:3] + np.cross(w, x)) + R @ _skew(w) @ _skew(x)
    out_v = Tf @ dv @ T
    out_v[:3, :3] += R @ _skew(w) @ R.T
    out_v[:3, 3:6] -= R @ _skew(x)
    return out_q, out_v, Tf @ Minv @ T


def regressor_from_pinocchio(robot: Robot, q, Y):
    """Pinocchio's joint-torque regressor with the base force's rows in world axes."""
    Y = np.array(Y, float)
    if robot.floating:
        Y[:3] = quat_matrix(q[3:7]) @ Y[:3]
    return Y
