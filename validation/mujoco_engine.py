"""MuJoCo as an :class:`validation.engine.Engine`.

Conventions converted here: a joint's ``qpos`` is its value plus ``qpos0`` (an MJCF joint's
``ref``; the zero position is the model as written), the sparse inertia expanded with
``mj_fullM(m, d, dst)``, the tool frame as a body frame (``xmat``, ``xpos``) times a fixed
offset (MuJoCo may fuse a URDF's fixed-joint links into their parent), and the point Jacobian
``mj_jac`` (3-row translational and rotational blocks, world axes) stacked as zrp's 6 rows.

Everything but rigid-body dynamics is switched off (``opt.disableflags``: contacts,
constraints, equality, limits, friction loss, springs, dampers, actuation) and armature, joint
damping, friction loss, stiffness, gravity compensation and fluid forces are zeroed; a user's
model that had any of them gets a note saying so. MuJoCo is called once per state. What MuJoCo
warns about while computing (a nearly singular mass matrix, say) is kept in the engine's
``warnings`` (:func:`converters.mjcf.mujoco_warnings`) instead of being printed and appended to
``MUJOCO_LOG.TXT`` in the working directory.
"""

from __future__ import annotations

import contextlib
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from converters.mjcf import mujoco_warnings
from converters.tree import one_line
from zrp.errors import ModelError

from .engine import BaseFrame, states_2d

# What the comparison switches off: rigid-body dynamics only.
_DISABLE = (
    mujoco.mjtDisableBit.mjDSBL_CONTACT
    | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    | mujoco.mjtDisableBit.mjDSBL_EQUALITY
    | mujoco.mjtDisableBit.mjDSBL_LIMIT
    | mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS
    | mujoco.mjtDisableBit.mjDSBL_SPRING
    | mujoco.mjtDisableBit.mjDSBL_DAMPER
    | mujoco.mjtDisableBit.mjDSBL_ACTUATION
)


def rigid_body_only(m: mujoco.MjModel, name: str = "mujoco") -> list[str]:
    """Switch off everything but rigid-body dynamics in ``m`` (in place); notes on what was on."""
    notes = []
    for field, what in (
        ("dof_armature", "armature"),
        ("dof_damping", "joint damping"),
        ("dof_frictionloss", "friction loss"),
        ("jnt_stiffness", "joint stiffness"),
        ("body_gravcomp", "gravity compensation"),
    ):
        values = getattr(m, field)
        if np.any(values != 0):
            notes.append(f"{name}: the model has {what} (up to {np.abs(values).max():.3g}); "
                         f"set to zero for the comparison")
            values[:] = 0.0
    if m.opt.density != 0 or m.opt.viscosity != 0:
        notes.append(f"{name}: the model has fluid forces (density {m.opt.density:.3g}, "
                     f"viscosity {m.opt.viscosity:.3g}); set to zero for the comparison")
        m.opt.density = 0.0
        m.opt.viscosity = 0.0
    m.opt.disableflags |= int(_DISABLE)
    return notes


class MujocoEngine:
    """MuJoCo on a model whose hinge/slide joints include the arm's (SI).

    Args:
        model: the compiled model (contacts etc. are switched off here, see the module doc).
        hand_body: id of the body carrying the tool frame.
        hand_offset: (R, p), the tool frame in that body's frame (default: the body frame).
        joint_ids: MuJoCo joint id of each arm joint, in the arm's order (default: 0..n-1).
        base: pose of zrp's base frame in MuJoCo's world.
        name, model_name, notes: see :class:`validation.engine.Engine`.
    """

    def __init__(self, model: mujoco.MjModel, hand_body: int, *,
                 hand_offset: tuple[np.ndarray, np.ndarray] | None = None,
                 joint_ids: list[int] | None = None, base: BaseFrame | None = None,
                 name: str = "mujoco", model_name: str = "", notes: list[str] | None = None):
        self.mj_model = model
        self.name = name
        self.notes = list(notes or []) + rigid_body_only(model, name)
        self.warnings: list[str] = []  # MuJoCo's own, while computing (each once)
        self.data = mujoco.MjData(model)
        self.version = mujoco.__version__
        self.model = model_name
        ids = list(range(model.njnt)) if joint_ids is None else list(joint_ids)
        types = {int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)}
        bad = [i for i in ids if int(model.jnt_type[i]) not in types]
        if bad:
            raise ValueError(f"MuJoCo joint {model.joint(bad[0]).name!r} is not a hinge or slide")
        if model.nv != len(ids):
            raise ValueError(f"MuJoCo model has {model.nv} dofs, the arm {len(ids)} joints")
        self.n = len(ids)
        self._iq = model.jnt_qposadr[ids].copy()
        self._iv = model.jnt_dofadr[ids].copy()
        self._q0 = model.qpos0[self._iq].copy()
        self.hand_body = int(hand_body)
        R, p = hand_offset if hand_offset is not None else (np.eye(3), np.zeros(3))
        self._hand_R = np.asarray(R, float)
        self._hand_p = np.asarray(p, float)
        self.base = base or BaseFrame()

    @contextlib.contextmanager
    def _watch(self):
        """Keep what MuJoCo warns about in :attr:`warnings` (once each)."""
        with mujoco_warnings() as said:
            yield
        self.warnings.extend(w for w in dict.fromkeys(said) if w not in self.warnings)

    def _set(self, q, qd=None):
        d = self.data
        d.qpos[self._iq] = q + self._q0
        if qd is not None:
            d.qvel[self._iv] = qd

    def inverse_dynamics(self, q, qd, qdd):
        q, qd, qdd = states_2d(q, qd, qdd, n=self.n)
        m, d = self.mj_model, self.data
        out = np.empty_like(q)
        with self._watch():
            for i in range(len(q)):
                self._set(q[i], qd[i])
                d.qacc[self._iv] = qdd[i]
                mujoco.mj_inverse(m, d)
                out[i] = d.qfrc_inverse[self._iv]
        return out

    def forward_dynamics(self, q, qd, tau):
        q, qd, tau = states_2d(q, qd, tau, n=self.n)
        m, d = self.mj_model, self.data
        out = np.empty_like(q)
        with self._watch():
            for i in range(len(q)):
                self._set(q[i], qd[i])
                d.qfrc_applied[self._iv] = tau[i]
                mujoco.mj_forward(m, d)
                out[i] = d.qacc[self._iv]
        d.qfrc_applied[:] = 0.0
        return out

    def mass_matrix(self, q):
        (q,) = states_2d(q, n=self.n)
        m, d = self.mj_model, self.data
        full = np.zeros((m.nv, m.nv))
        out = np.empty((len(q), self.n, self.n))
        ix = np.ix_(self._iv, self._iv)
        with self._watch():
            for i in range(len(q)):
                self._set(q[i])
                # positions -> composite rigid bodies -> sparse M
                mujoco.mj_kinematics(m, d)
                mujoco.mj_comPos(m, d)
                mujoco.mj_crb(m, d)
                mujoco.mj_fullM(m, d, full)
                out[i] = full[ix]
        return out

    def bias_forces(self, q, qd):
        q, qd = states_2d(q, qd, n=self.n)
        m, d = self.mj_model, self.data
        out = np.empty_like(q)
        with self._watch():
            for i in range(len(q)):
                self._set(q[i], qd[i])
                mujoco.mj_fwdPosition(m, d)
                mujoco.mj_fwdVelocity(m, d)
                out[i] = d.qfrc_bias[self._iv]
        return out

    def _hand_world(self):
        """Tool frame (R, p) in the world at the current kinematics."""
        b = self.hand_body
        Rb = self.data.xmat[b].reshape(3, 3)
        return Rb @ self._hand_R, self.data.xpos[b] + Rb @ self._hand_p

    def hand_pose(self, q):
        (q,) = states_2d(q, n=self.n)
        m, d = self.mj_model, self.data
        R = np.empty((len(q), 3, 3))
        p = np.empty((len(q), 3))
        with self._watch():
            for i in range(len(q)):
                self._set(q[i])
                mujoco.mj_kinematics(m, d)
                R[i], p[i] = self._hand_world()
        return self.base.pose(R, p)

    def hand_jacobian(self, q):
        (q,) = states_2d(q, n=self.n)
        m, d = self.mj_model, self.data
        jacp = np.zeros((3, m.nv))
        jacr = np.zeros((3, m.nv))
        J = np.empty((len(q), 6, self.n))
        with self._watch():
            for i in range(len(q)):
                self._set(q[i])
                mujoco.mj_kinematics(m, d)
                mujoco.mj_comPos(m, d)
                _, p = self._hand_world()
                mujoco.mj_jac(m, d, jacp, jacr, p, self.hand_body)
                J[i, :3] = jacp[:, self._iv]
                J[i, 3:] = jacr[:, self._iv]
        return self.base.jacobian(J)


# -- building engines -----------------------------------------------------------------------


def from_arm(arm, *, name: str = "mujoco", model_name: str | None = None) -> MujocoEngine:
    """MuJoCo compiling ``converters.to_mjcf(arm)`` (through ``converters.mujoco_model``, which
    restores inertias the compiler would refuse); the tool frame is body ``hand``."""
    from converters.mjcf import HAND, mujoco_model

    model, notes = mujoco_model(arm)
    return MujocoEngine(
        model, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, HAND), name=name,
        model_name=arm.name if model_name is None else model_name,
        notes=[f"{name}: the arm written as MJCF by converters.to_mjcf, compiled by MuJoCo"]
        + [f"{name}: {x}" for x in notes],
    )


def _strip_urdf_geometry(path: Path) -> str:
    """URDF text without ``<visual>`` and ``<collision>`` (their meshes are not needed for
    dynamics and often cannot be found); inertials are untouched."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ModelError(f"{path}: not valid XML: {exc}") from None
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    return ET.tostring(root, encoding="unicode")


def from_file(path: str | Path, *, joint_names, tip_link: str, base_link: str | None = None,
              gravity=None, name: str = "mujoco", model_name: str = "") -> MujocoEngine:
    """MuJoCo loading a user's URDF or MJCF file directly (its own importer and compiler).

    Joints not in ``joint_names`` (branches, anything above the base) are removed from the
    spec before compiling, which locks them at their zero position (MJCF: at ``ref``); a URDF's
    visual and collision elements are dropped and ``fusestatic`` turned off, so that every link,
    also the tip behind fixed joints, stays a body.

    Args:
        path: a ``.urdf`` or MJCF (``.xml``/``.mjcf``) file.
        joint_names: the chain's moving joints, base to tip (the ZRP import's).
        tip_link: the body whose frame is the tool frame.
        base_link: the body whose frame is zrp's base frame (default: the world).
        gravity: base axes, SI; default: the file's (MJCF) or MuJoCo's default (URDF).
    """
    path = Path(path)
    urdf = path.suffix.lower() == ".urdf"
    notes = [f"{name}: {path.name} loaded directly by MuJoCo's "
             + ("URDF importer (visual and collision elements dropped, fusestatic off)"
                if urdf else "MJCF compiler")]
    if urdf:
        spec = mujoco.MjSpec.from_string(_strip_urdf_geometry(path))
        spec.compiler.fusestatic = False
        spec.compiler.discardvisual = True
        for e in list(spec.equalities):  # mimic joints; their branch is locked below
            spec.delete(e)
    else:
        spec = mujoco.MjSpec.from_file(str(path))
    names = [j.name for j in spec.joints]
    missing = [j for j in joint_names if j not in names]
    if missing:
        raise ModelError(f"{path}: MuJoCo's model has no joint {missing[0]!r}")
    locked = [j for j in spec.joints if j.name not in joint_names]
    if locked:
        notes.append(f"{name}: removed (locked at zero): " + ", ".join(
            j.name or f"the unnamed {j.type.name[6:].lower()} joint of body {j.parent.name!r}"
            for j in locked))
        for j in locked:
            spec.delete(j)
        if not urdf:
            for e in list(spec.equalities):
                spec.delete(e)
    with mujoco_warnings() as said:
        try:
            model = spec.compile()
        except ValueError as exc:
            if "inertia" not in str(exc) or spec.compiler.balanceinertia:
                raise
            # MuJoCo refuses inertias violating the triangle inequality; loading the file as
            # it is would be impossible, so let MuJoCo balance them and say that its model
            # differs.
            spec.compiler.balanceinertia = True
            model = spec.compile()
            notes.append(f"{name}: MuJoCo refused an inertia ({one_line(exc)}); compiled with "
                         "balanceinertia, so MuJoCo's model is NOT the file's")
    notes.extend(f"{name}: MuJoCo's compiler warned: {w}" for w in dict.fromkeys(said))
    bodies = [model.body(i).name for i in range(model.nbody)]
    sites = [model.site(i).name for i in range(model.nsite)]
    offset = None
    if tip_link in bodies:
        hand = bodies.index(tip_link)
    elif tip_link in sites:  # an MJCF site: its body's frame times the site's fixed pose
        k = sites.index(tip_link)
        hand = int(model.site_bodyid[k])
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, model.site_quat[k])
        offset = (R.reshape(3, 3), model.site_pos[k].copy())
    else:
        raise ModelError(f"{path}: MuJoCo's model has no body or site {tip_link!r}")
    base = BaseFrame()
    if base_link is not None and base_link in bodies and bodies.index(base_link) != 0:
        d = mujoco.MjData(model)
        mujoco.mj_kinematics(model, d)
        b = bodies.index(base_link)
        base = BaseFrame(d.xmat[b].reshape(3, 3).copy(), d.xpos[b].copy())
    if gravity is not None:
        model.opt.gravity[:] = base.to_world(gravity)
    ids = [model.joint(j).id for j in joint_names]
    return MujocoEngine(model, hand, hand_offset=offset, joint_ids=ids, base=base, name=name,
                        model_name=model_name, notes=notes)
