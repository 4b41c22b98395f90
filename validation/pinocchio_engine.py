"""Pinocchio as an :class:`zrp.validation.engine.Engine`.

Conventions converted here: Pinocchio's configuration vector (a URDF ``continuous`` joint is
``JointModelRUBX`` with q = (cos, sin), two entries for one angle), ``crba``'s upper triangle,
frame placements ``data.oMf`` in the world (the URDF root), and the frame Jacobian in
``LOCAL_WORLD_ALIGNED`` axes, whose rows (linear; angular) are already zrp's (hand point
velocity; angular velocity). Pinocchio is called once per state (its Python API is per state),
except for inverse dynamics, which has a batched entry point.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
from zrp.converters.tree import TreeBody
from zrp.converters.urdf import pinocchio_configuration

from zrp.errors import ModelError, one_line

from .engine import BaseFrame, mjcf_gravity, states_2d, urdf_for_dynamics


class PinocchioEngine:
    """Pinocchio on a model whose joints include the arm's (SI).

    Joints of the model that are not the arm's are locked at zero: held at their neutral
    configuration with zero rate and acceleration, and forward dynamics solves for the arm's
    joints only (the mass matrix block and bias forces of the arm's joints), which is what a
    model with those joints removed computes.

    Args:
        model: the Pinocchio model (revolute and prismatic joints, one dof each).
        hand_frame: id of the frame whose placement is zrp's tool frame at the hand point.
        joint_ids: Pinocchio joint id of each arm joint, in the arm's order (default: every
            joint of the model, 1..njoints-1).
        base: pose of zrp's base frame in Pinocchio's world (default: the same).
        name, model_name, notes: see :class:`zrp.validation.engine.Engine`.
    """

    def __init__(self, model: pin.Model, hand_frame: int, *, joint_ids: list[int] | None = None,
                 base: BaseFrame | None = None, name: str = "pinocchio", model_name: str = "",
                 notes: list[str] | None = None):
        self.pin_model = model
        self.data = model.createData()
        self.hand_frame = int(hand_frame)
        self.base = base or BaseFrame()
        self.name = name
        self.version = pin.__version__
        self.model = model_name
        self.notes = list(notes or [])
        ids = list(range(1, model.njoints)) if joint_ids is None else list(joint_ids)
        self.n = len(ids)
        if any(j.nv != 1 for j in list(model.joints)[1:]):
            raise ValueError("Pinocchio model has joints with more than one dof")
        joints = [model.joints[i] for i in ids]
        self._locked = self.n < model.nv  # other joints held at zero
        # v index of each arm joint (the configuration layout is pinocchio_configuration's)
        self._iv = np.array([j.idx_v for j in joints])

    # -- conversions ----------------------------------------------------------------------------

    def _config(self, q: np.ndarray) -> np.ndarray:
        """zrp joint values (N, n) -> Pinocchio configurations (N, nq)."""
        return pinocchio_configuration(self.pin_model, self._v(q))

    def _v(self, x: np.ndarray) -> np.ndarray:
        """Arm-ordered (N, n) -> Pinocchio v order (N, nv), locked joints at zero."""
        out = np.zeros((len(x), self.pin_model.nv))
        out[:, self._iv] = x
        return out

    def _arm(self, x: np.ndarray) -> np.ndarray:
        """Pinocchio v order (N, nv) -> arm order."""
        return x[:, self._iv]

    # -- the engine -----------------------------------------------------------------------------

    def inverse_dynamics(self, q, qd, qdd):
        """One call for all states: Pinocchio's batched RNEA (``rneaInParallel``, on one
        thread: a run's processes are its parallelism), the very numbers of ``rnea`` state by
        state. (``abaInParallel`` is not used for forward dynamics: it runs ABA in the WORLD
        convention, whose accelerations differ from ``aba``'s in the last digits.)"""
        q, qd, qdd = states_2d(q, qd, qdd, n=self.n)
        m = self.pin_model
        Q, V, A = self._config(q), self._v(qd), self._v(qdd)
        # a pool of the model as it is now (a copy, made per call: it costs microseconds)
        out = pin.rneaInParallel(1, pin.ModelPool(m, 1), Q.T, V.T, A.T)
        return self._arm(np.asarray(out).T.reshape(len(Q), m.nv))

    def forward_dynamics(self, q, qd, tau):
        q, qd, tau = states_2d(q, qd, tau, n=self.n)
        m, d = self.pin_model, self.data
        Q, V, T = self._config(q), self._v(qd), self._v(tau)
        if self._locked:  # the arm's joints accelerate, the locked ones do not
            H, b = self.mass_matrix(q), self.bias_forces(q, qd)
            return np.linalg.solve(H, (tau - b)[..., None])[..., 0]
        out = np.array([pin.aba(m, d, Q[i], V[i], T[i]) for i in range(len(Q))])
        return self._arm(out.reshape(len(Q), m.nv))

    def mass_matrix(self, q):
        (q,) = states_2d(q, n=self.n)
        m, d = self.pin_model, self.data
        Q = self._config(q)
        M = np.array([pin.crba(m, d, Q[i]) for i in range(len(Q))]).reshape(-1, m.nv, m.nv)
        # crba fills the upper triangle only: mirror it
        M = np.triu(M) + np.triu(M, 1).transpose(0, 2, 1)
        return M[:, self._iv][:, :, self._iv]

    def bias_forces(self, q, qd):
        q, qd = states_2d(q, qd, n=self.n)
        m, d = self.pin_model, self.data
        Q, V = self._config(q), self._v(qd)
        out = np.array([pin.nonLinearEffects(m, d, Q[i], V[i]) for i in range(len(Q))])
        return self._arm(out.reshape(len(Q), m.nv))

    def inverse_dynamics_derivatives(self, q, qd, qdd):
        """computeRNEADerivatives (analytical): d tau / d q, d tau / d qd, arm order."""
        q, qd, qdd = states_2d(q, qd, qdd, n=self.n)
        m, d = self.pin_model, self.data
        Q, V, A = self._config(q), self._v(qd), self._v(qdd)
        ix = np.ix_(self._iv, self._iv)
        out = np.empty((2, len(Q), self.n, self.n))
        for i in range(len(Q)):
            dq, dv, _ = pin.computeRNEADerivatives(m, d, Q[i], V[i], A[i])
            out[0, i], out[1, i] = dq[ix], dv[ix]  # copies: Pinocchio returns views of d
        return out[0], out[1]

    def forward_dynamics_derivatives(self, q, qd, tau):
        """computeABADerivatives (analytical): d qdd / d q, d qdd / d qd, M^-1, arm order."""
        q, qd, tau = states_2d(q, qd, tau, n=self.n)
        if self._locked:
            # ABA would let the locked joints move: differentiate H qdd + h = tau of the arm's
            # joints instead, d qdd = -H^-1 d tau (computeRNEADerivatives at that qdd)
            dq, dqd = self.inverse_dynamics_derivatives(q, qd, self.forward_dynamics(q, qd, tau))
            Hinv = np.linalg.inv(self.mass_matrix(q))
            return -Hinv @ dq, -Hinv @ dqd, Hinv
        m, d = self.pin_model, self.data
        Q, V, T = self._config(q), self._v(qd), self._v(tau)
        ix = np.ix_(self._iv, self._iv)
        out = np.empty((3, len(Q), self.n, self.n))
        for i in range(len(Q)):
            dq, dv, minv = pin.computeABADerivatives(m, d, Q[i], V[i], T[i])
            out[0, i], out[1, i], out[2, i] = dq[ix], dv[ix], minv[ix]
        return out[0], out[1], out[2]

    def hand_pose(self, q):
        (q,) = states_2d(q, n=self.n)
        m, d, f = self.pin_model, self.data, self.hand_frame
        Q = self._config(q)
        R = np.empty((len(Q), 3, 3))
        p = np.empty((len(Q), 3))
        for i in range(len(Q)):
            pin.framesForwardKinematics(m, d, Q[i])
            R[i] = d.oMf[f].rotation
            p[i] = d.oMf[f].translation
        return self.base.pose(R, p)

    def hand_jacobian(self, q):
        (q,) = states_2d(q, n=self.n)
        m, d, f = self.pin_model, self.data, self.hand_frame
        Q = self._config(q)
        frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        J = np.array([pin.computeFrameJacobian(m, d, Q[i], f, frame) for i in range(len(Q))])
        return self.base.jacobian(J.reshape(len(Q), 6, m.nv)[:, :, self._iv])

    def read_back(self, base_link: str | None, tip_link: str):
        """The model as Pinocchio holds it after parsing, as the arm of the chain from
        ``base_link`` to ``tip_link`` (:mod:`zrp.validation.readback`): its BODY frames as
        bodies (``universe`` as the root, named ``world``), each joint's motion subspace at
        the zero position (``data.joints[i].S``) for its type and axis, the placements
        ``data.oMi`` and ``data.oMf``, and ``model.inertias`` (each joint's, with every
        fixed body Pinocchio's parser lumped into it) on the body right after the joint."""
        from .readback import combined, frame, joint_of, tree_arm, world_inertial

        m, d = self.pin_model, self.pin_model.createData()
        pin.framesForwardKinematics(m, d, self._config(np.zeros((1, self.n)))[0])
        BODY, JOINT = pin.FrameType.BODY, pin.FrameType.JOINT
        bodies = [TreeBody("world", -1, np.eye(4), "Pinocchio's universe")]
        index = {0: 0}  # frame id -> body

        def parent(u: int) -> int:
            # a joint buildReducedModel locked is a fixed frame that is its own parent: it
            # hangs from the nearest earlier body frame on the same joint (frames are made
            # depth first)
            up = m.frames[u].parentFrame
            if up != u:
                return up
            return next((k for k in range(u - 1, 0, -1) if m.frames[k].type == BODY
                         and m.frames[k].parentJoint == m.frames[u].parentJoint), 0)

        for f, fr in enumerate(m.frames):
            if f == 0 or fr.type != BODY:
                continue
            joints, up = [], parent(f)
            while up != 0 and m.frames[up].type != BODY:
                if m.frames[up].type == JOINT:
                    joints.insert(0, m.frames[up].parentJoint)
                up = parent(up)
            tree_joints, parts = [], []
            for i in joints:
                S = np.asarray(d.joints[i].S).reshape(6, -1)
                R, p = d.oMi[i].rotation, d.oMi[i].translation
                kind = ("free" if S.shape[1] != 1 else
                        "revolute" if np.linalg.norm(S[3:, 0]) > 0.5 else "prismatic")
                axis = S[3:, 0] if kind == "revolute" else S[:3, 0]
                tree_joints.append(joint_of(m.names[i], kind, R @ axis, p, "Pinocchio"))
                inertia = m.inertias[i]
                parts.append(world_inertial(inertia.mass, inertia.lever, inertia.inertia, R, p))
            index[f] = len(bodies)
            bodies.append(TreeBody(fr.name, index.get(up, 0),
                                   frame(d.oMf[f].rotation, d.oMf[f].translation),
                                   f"Pinocchio's body frame {fr.name!r}", tree_joints,
                                   combined(parts)))
        hand = m.frames[self.hand_frame]
        tip_frame = None
        if hand.type != BODY:  # an MJCF site: an operational frame on its body
            tip_frame = frame(d.oMf[self.hand_frame].rotation, d.oMf[self.hand_frame].translation)
            up = parent(self.hand_frame)
            while up != 0 and m.frames[up].type != BODY:
                up = parent(up)
            hand = m.frames[up]
        return tree_arm(bodies, base=base_link, tip_body=hand.name, gravity=m.gravity.linear,
                        name=self.model or "arm", source=f"{self.name}'s model",
                        tip_frame=tip_frame, tip_name=tip_link if tip_frame is not None else None)


def from_arm(arm, *, name: str = "pinocchio", model_name: str | None = None) -> PinocchioEngine:
    """Pinocchio loading ``zrp.converters.to_urdf(arm)`` (through
    ``zrp.converters.pinocchio_model``)."""
    from zrp.converters.urdf import pinocchio_model

    model, hand = pinocchio_model(arm)  # gravity: the arm's
    return PinocchioEngine(
        model, hand, name=name, model_name=arm.name if model_name is None else model_name,
        notes=[f"{name}: the arm written as URDF by zrp.converters.to_urdf, loaded by "
               f"pinocchio.buildModelFromXML"],
    )


def from_urdf(path: str | Path, *, joint_names: list[str] | tuple[str, ...], tip_link: str,
              base_link: str | None = None, gravity=(0.0, 0.0, -9.80665),
              name: str = "pinocchio", model_name: str = "") -> PinocchioEngine:
    """Pinocchio loading a user's URDF file directly (``pinocchio.buildModelFromUrdf``).

    Joints not in ``joint_names`` (branches such as fingers, and anything above the base link)
    are locked at zero with ``pinocchio.buildReducedModel``; their links' masses stay attached
    to the links they hang from. Where ``buildReducedModel`` fails (it cannot tell a joint
    from a link of the same name, as in so100's ``gripper``), the full model is kept and
    :class:`PinocchioEngine` holds those joints at zero instead. The hand is the
    ``tip_link`` frame.

    Args:
        path: the URDF file.
        joint_names: the chain's moving joints, base to tip (the ZRP import's joint names).
        tip_link: the link whose frame is the tool frame.
        base_link: the link whose frame is zrp's base frame (default: the URDF root).
        gravity: in the base link's axes, SI (URDF carries none).
    """
    notes = [f"{name}: {Path(path).name} loaded directly by pinocchio.buildModelFromUrdf"]
    return _chain_engine(pin.buildModelFromUrdf(str(path)), path, notes, joint_names=joint_names,
                         tip_link=tip_link, base_link=base_link, gravity=gravity, name=name,
                         model_name=model_name)


def _chain_engine(full: pin.Model, path, notes: list[str], *, joint_names, tip_link: str,
                  base_link: str | None, gravity, name: str, model_name: str,
                  world_gravity=None, frame_types=(pin.FrameType.BODY,)) -> PinocchioEngine:
    """The engine on a parsed file's model: joints off the chain locked, the tool and base
    frames found (a link's frame, of the first of ``frame_types`` that has one: a joint may
    have the same name), gravity set (``gravity`` in base axes, or ``world_gravity``, given for
    MJCF files: their ``world`` body is Pinocchio's universe)."""
    names = list(full.names)
    missing = [j for j in joint_names if j not in names]
    if missing:
        raise ModelError(f"{path}: Pinocchio's model has no joint {missing[0]!r}")
    lock = [i for i in range(1, full.njoints) if names[i] not in joint_names]
    model = full
    if lock:
        locked = ", ".join(names[i] for i in lock)
        try:
            model = pin.buildReducedModel(full, lock, pin.neutral(full))
            notes.append(f"{name}: locked at zero with buildReducedModel: {locked}")
        except (RuntimeError, ValueError) as exc:
            notes.append(f"{name}: buildReducedModel refuses the model ({one_line(exc)}); "
                         f"the full model is used with these joints held at zero: {locked}")
    ids = [model.getJointId(j) for j in joint_names]

    def frame(link: str) -> int:
        for kind in frame_types:
            if model.existFrame(link, kind):
                return model.getFrameId(link, kind)
        raise ModelError(f"{path}: Pinocchio's model has no link frame {link!r}")

    hand = frame(tip_link)
    base = BaseFrame()
    if base_link is not None and not (world_gravity is not None and base_link == "world"):
        data = model.createData()
        pin.framesForwardKinematics(model, data, pin.neutral(model))
        placement = data.oMf[frame(base_link)]
        base = BaseFrame(placement.rotation.copy(), placement.translation.copy())
    g = base.to_world(gravity) if world_gravity is None else np.asarray(world_gravity, float)
    model.gravity = pin.Motion(g, np.zeros(3))
    return PinocchioEngine(model, hand, joint_ids=ids, base=base, name=name,
                           model_name=model_name, notes=notes)


def from_mjcf(path: str | Path, *, joint_names, tip_link: str, base_link: str | None = None,
              gravity=None, name: str = "pinocchio", model_name: str = "") -> PinocchioEngine:
    """Pinocchio loading a user's MJCF file directly (``pinocchio.buildModelFromMJCF``).

    As :func:`from_urdf`; the tool frame may also be an MJCF site. Pinocchio's MJCF parser
    keeps joint armature (``model.armature``, which its dynamics adds to the mass matrix):
    set to zero for the comparison, with a note. Gravity is the file's ``<option gravity>``
    unless given (base axes, SI).
    """
    path = Path(path)
    full = pin.buildModelFromMJCF(str(path))
    notes = [f"{name}: {path.name} loaded directly by pinocchio.buildModelFromMJCF"]
    if np.any(full.armature != 0):
        notes.append(f"{name}: the model has armature (up to {np.abs(full.armature).max():.3g})"
                     "; set to zero for the comparison")
        full.armature[:] = 0.0
    world = mjcf_gravity(path) if gravity is None else None  # the file's, world axes
    return _chain_engine(full, path, notes, joint_names=joint_names, tip_link=tip_link,
                         base_link=base_link, gravity=gravity, world_gravity=world, name=name,
                         model_name=model_name,
                         frame_types=(pin.FrameType.BODY, pin.FrameType.OP_FRAME))


def from_file(path: str | Path, *, joint_names, tip_link: str, base_link: str | None = None,
              gravity=None, name: str = "pinocchio", model_name: str = "") -> PinocchioEngine:
    """Pinocchio reading a user's file with its own parser, by format: :func:`from_urdf` or
    :func:`from_mjcf`.

    Args:
        gravity: base axes, SI; None: the file's (MJCF), standard gravity along -z (URDF).
    """
    kw = {"joint_names": joint_names, "tip_link": tip_link, "base_link": base_link,
          "name": name, "model_name": model_name}
    if Path(path).suffix.lower() == ".urdf":
        return from_urdf(path, gravity=(0.0, 0.0, -9.80665) if gravity is None else gravity,
                         **kw)
    return from_mjcf(path, gravity=gravity, **kw)


class PinocchioRobotEngine:
    """Pinocchio on a whole robot, read from the user's file by its own parser, in zrp's
    coordinates (see :mod:`zrp.validation.engine`).

    Pinocchio's free flyer differs from zrp's (MuJoCo's) floating base, and is mapped here
    both ways: its quaternion is (x, y, z, w); its base velocity is the base origin's velocity
    in base axes (zrp's: world axes), so ``v_pin = T v`` with ``T = diag(R^T, 1, ...)`` and
    generalized forces ``tau = T^T tau_pin``, mass matrix ``T^T M_pin T``, Jacobians
    ``J_pin T``; its acceleration is spatial (the derivative of the base-axes velocity), so
    ``a_pin[:3] = R^T pddot - omega x v_pin[:3]``. A continuous joint's configuration is
    (cos, sin). Joints are matched by name; Pinocchio is called once per state.

    Args:
        model: Pinocchio's model of the file (gravity set).
        robot: zrp's robot of the same file (its joint names and order, its floating base).
        name, model_name, notes: see :class:`zrp.validation.engine.Engine`.
    """

    def __init__(self, model: pin.Model, robot, *, name: str = "pinocchio",
                 model_name: str = "", notes: list[str] | None = None):
        self.pin_model = model
        self.data = model.createData()
        self.name, self.model, self.notes = name, model_name, list(notes or [])
        self.version = pin.__version__
        self.floating = bool(robot.floating)
        self.nq, self.nv = robot.nq, robot.nv
        self.n = self.nv
        if model.nv != robot.nv:
            raise ValueError(f"Pinocchio's model has {model.nv} velocities, zrp's {robot.nv}")
        missing = [j for j in robot.joint_names if not model.existJointName(j)]
        if missing:
            raise ModelError(f"Pinocchio's model has no joint {missing[0]!r}")
        joints = [model.joints[model.getJointId(j)] for j in robot.joint_names]
        base = 7 * self.floating
        self._iq = np.array([j.idx_q for j in joints], dtype=int)
        self._two = np.array([j.nq == 2 for j in joints])  # continuous: (cos, sin)
        self._vidx = np.r_[np.arange(6 * self.floating), [j.idx_v for j in joints]].astype(int)
        self._base = base
        frames = [f for f in model.frames if f.type == pin.FrameType.BODY]
        self._frame_ids = {f.name: model.getFrameId(f.name, pin.FrameType.BODY) for f in frames}
        self.available_frames = list(self._frame_ids)
        self.frames = list(self.available_frames)

    def use_frames(self, names: list[str]) -> None:
        """Compute the frame quantities of these frames (BODY frames of these names)."""
        self.frames = list(names)

    # -- coordinates ----------------------------------------------------------------------

    def _R(self, q: np.ndarray) -> np.ndarray:
        """The base's rotation matrix from zrp's q (w, x, y, z at 3:7)."""
        w, x, y, z = q[3:7] / np.linalg.norm(q[3:7])
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])

    def _q(self, q: np.ndarray) -> np.ndarray:
        qp = pin.neutral(self.pin_model)
        if self.floating:
            qp[:3], qp[3:6], qp[6] = q[:3], q[4:7], q[3]
        joints = q[self._base:]
        one = ~self._two
        qp[self._iq[one]] = joints[one]
        qp[self._iq[self._two]] = np.cos(joints[self._two])
        qp[self._iq[self._two] + 1] = np.sin(joints[self._two])
        return qp

    def _v(self, q: np.ndarray, v: np.ndarray, R: np.ndarray | None) -> np.ndarray:
        out = np.zeros(self.pin_model.nv)
        out[self._vidx] = v
        if R is not None:
            out[:3] = R.T @ v[:3]
        return out

    def _a(self, a: np.ndarray, vp: np.ndarray, R: np.ndarray | None) -> np.ndarray:
        out = np.zeros(self.pin_model.nv)
        out[self._vidx] = a
        if R is not None:
            out[:3] = R.T @ a[:3] - np.cross(vp[3:6], vp[:3])
        return out

    def _each(self, q, *more):
        """Per state: (pinocchio q, base rotation or None, the other arrays' rows)."""
        q = np.asarray(q, dtype=float)
        more = [np.asarray(x, dtype=float) for x in more]
        for k in range(len(q)):
            R = self._R(q[k]) if self.floating else None
            yield (self._q(q[k]), R, *(x[k] for x in more))

    def _force(self, tau_pin: np.ndarray, R: np.ndarray | None) -> np.ndarray:
        tau = tau_pin[self._vidx].copy()
        if R is not None:
            tau[:3] = R @ tau[:3]
        return tau

    def _T(self, R: np.ndarray | None) -> np.ndarray:
        """d v_pin / d v (the velocity columns in zrp's order)."""
        T = np.eye(self.nv)
        if R is not None:
            T[:3, :3] = R.T
        return T

    # -- quantities -----------------------------------------------------------------------

    def inverse_dynamics(self, q, qd, qdd):
        m, d = self.pin_model, self.data
        out = []
        for qp, R, v, a in self._each(q, qd, qdd):
            vp = self._v(None, v, R)
            out.append(self._force(pin.rnea(m, d, qp, vp, self._a(a, vp, R)), R))
        return np.array(out).reshape(-1, self.nv)

    def bias_forces(self, q, qd):
        return self.inverse_dynamics(q, qd, np.zeros_like(np.asarray(qd, dtype=float)))

    def forward_dynamics(self, q, qd, tau):
        m, d = self.pin_model, self.data
        out = []
        for qp, R, v, t in self._each(q, qd, tau):
            vp = self._v(None, v, R)
            tp = self._v(None, t, R)  # tau_pin = T^-T tau: the force rotated into base axes
            ap = pin.aba(m, d, qp, vp, tp)[self._vidx]
            if R is not None:
                ap[:3] = R @ (ap[:3] + np.cross(vp[3:6], vp[:3]))
            out.append(ap)
        return np.array(out).reshape(-1, self.nv)

    def mass_matrix(self, q):
        m, d = self.pin_model, self.data
        out = []
        for qp, R in self._each(q):
            H = pin.crba(m, d, qp)
            H = (np.triu(H) + np.triu(H, 1).T)[np.ix_(self._vidx, self._vidx)]
            T = self._T(R)
            out.append(T.T @ H @ T)
        return np.array(out).reshape(-1, self.nv, self.nv)

    def frame_poses(self, q):
        m, d = self.pin_model, self.data
        ids = [self._frame_ids[f] for f in self.frames]
        Rs, ps = [], []
        for qp, _ in self._each(q):
            pin.framesForwardKinematics(m, d, qp)
            Rs.append([d.oMf[i].rotation.copy() for i in ids])
            ps.append([d.oMf[i].translation.copy() for i in ids])
        return (np.array(Rs).reshape(-1, len(ids), 3, 3), np.array(ps).reshape(-1, len(ids), 3))

    def frame_jacobians(self, q):
        m, d = self.pin_model, self.data
        ids = [self._frame_ids[f] for f in self.frames]
        out = []
        for qp, R in self._each(q):
            pin.computeJointJacobians(m, d, qp)
            pin.updateFramePlacements(m, d)
            T = self._T(R)
            out.append([pin.getFrameJacobian(m, d, i, pin.LOCAL_WORLD_ALIGNED)[:, self._vidx] @ T
                        for i in ids])
        return np.array(out).reshape(-1, len(ids), 6, self.nv)

    def _with_fixed_base(self, com: np.ndarray) -> np.ndarray:
        """The mass centre with a fixed base's own link counted, as zrp counts it:
        Pinocchio keeps a fixed root link's inertia on the universe, which its centre of
        mass leaves out."""
        base = self.pin_model.inertias[0]
        if self.floating or base.mass == 0:
            return com
        moving = pin.computeTotalMass(self.pin_model)  # the universe's not counted
        return (moving * com + base.mass * base.lever) / (moving + base.mass)

    def center_of_mass(self, q):
        m, d = self.pin_model, self.data
        return np.array([self._with_fixed_base(pin.centerOfMass(m, d, qp).copy())
                         for qp, _ in self._each(q)])

    def centroidal_momentum_matrix(self, q):
        """Pinocchio's ``ccrba`` (momentum about its mass centre), moved to zrp's mass centre
        where they differ (a fixed base's link, :meth:`_with_fixed_base`): h_c = h_c' + (c' -
        c) x p."""
        m, d = self.pin_model, self.data
        zero = np.zeros(m.nv)
        out = []
        for qp, R in self._each(q):
            A = pin.ccrba(m, d, qp, zero)[:, self._vidx] @ self._T(R)
            c_pin = d.com[0].copy()
            shift = c_pin - self._with_fixed_base(c_pin)
            A[3:] += np.cross(shift, A[:3], axis=0)
            out.append(A)
        return np.array(out).reshape(-1, 6, self.nv)


def from_robot(robot, path: str | Path, *, gravity=None, name: str = "pinocchio",
               model_name: str = "") -> PinocchioRobotEngine:
    """Pinocchio reading a whole robot's file itself: ``buildModelFromUrdf`` (with
    ``JointModelFreeFlyer`` as its root joint where zrp's robot floats: ``--floating-base``)
    or ``buildModelFromMJCF`` (whose free joint is a free flyer); armature (MJCF) set to zero.

    Args:
        robot: zrp's robot of the file (joint names and order; floating or not).
        path: the user's URDF or MJCF file.
        gravity: world axes, SI; None: the file's (MJCF).
    """
    path = Path(path)
    notes = []
    if path.suffix.lower() == ".urdf":
        text, changed = urdf_for_dynamics(path)
        args = (pin.JointModelFreeFlyer(),) if robot.floating else ()
        model = pin.buildModelFromXML(text, *args)
        notes.append(f"{name}: {path.name} read by pinocchio.buildModelFromXML"
                     + (" with a free flyer as its root joint" if robot.floating else "")
                     + (f" ({changed})" if changed else ""))
    else:
        model = pin.buildModelFromMJCF(str(path))
        notes.append(f"{name}: {path.name} read by pinocchio.buildModelFromMJCF")
        if np.any(model.armature != 0):
            notes.append(f"{name}: the model has armature (up to "
                         f"{np.abs(model.armature).max():.3g}); set to zero for the comparison")
            model.armature[:] = 0.0
    g = np.asarray(mjcf_gravity(path) if gravity is None else gravity, float)
    model.gravity = pin.Motion(g, np.zeros(3))
    return PinocchioRobotEngine(model, robot, name=name, model_name=model_name, notes=notes)
