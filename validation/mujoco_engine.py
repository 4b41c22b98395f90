"""MuJoCo as an :class:`zrp.validation.engine.Engine`.

Conventions converted here: a joint's ``qpos`` is its value plus ``qpos0`` (an MJCF joint's
``ref``; the zero position is the model as written), the sparse inertia expanded with
``mj_fullM(m, d, dst)``, the tool frame as a body frame (``xmat``, ``xpos``) times a fixed
offset (MuJoCo may fuse a URDF's fixed-joint links into their parent), and the point Jacobian
``mj_jac`` (3-row translational and rotational blocks, world axes) stacked as zrp's 6 rows.

Everything but rigid-body dynamics is switched off (``opt.disableflags``: contacts,
constraints, equality, limits, friction loss, springs, dampers, actuation) and armature, joint
damping, friction loss, stiffness, gravity compensation and fluid forces are zeroed; a user's
model that had any of them gets a note saying so. The derivatives are taken on a copy of the
model with Euler's integrator (the ``mjd_*`` functions refuse RK4; the dynamics they
differentiate do not depend on the integrator). MuJoCo is called once per state. What MuJoCo
warns about while computing (a nearly singular mass matrix, say) is kept in the engine's
``warnings`` (:func:`zrp.converters.mjcf.mujoco_warnings`) instead of being printed and appended to
``MUJOCO_LOG.TXT`` in the working directory.
"""

from __future__ import annotations

import contextlib
import copy
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
from zrp.converters.mjcf import mujoco_warnings, set_mass_properties

from zrp.errors import ModelError, one_line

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


#: step of MuJoCo's finite-difference derivatives (mjd_inverseFD, mjd_transitionFD)
FD_STEP = 1e-6
#: the Euler step whose transition matrix gives d qdd / d (q, qd): the velocity rows are
#: 1 + h d qdd / d(q, qd), so a small h loses digits to the 1 and a large one nothing (the
#: derivative of one Euler step is exact in h); 1 ms keeps the 1 from swamping them
_FD_TIMESTEP = 1e-3
#: the integrator of the model the derivatives are taken on: the mjd_* functions refuse RK4
#: ("RK4 integrator is not supported"), and the continuous-time dynamics they differentiate
#: (mj_inverse, qacc of mj_forward) do not depend on the integrator
_FD_INTEGRATOR = mujoco.mjtIntegrator.mjINT_EULER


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
        name, model_name, notes: see :class:`zrp.validation.engine.Engine`.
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
        # the per-state loops index MjData with slices where the arm's entries are contiguous
        # (a whole-arm model): no index arrays to gather through, no copies
        self._sq, self._sv = _fast_index(self._iq), _fast_index(self._iv)
        self._ix = ((self._sv, self._sv) if isinstance(self._sv, slice)
                    else np.ix_(self._iv, self._iv))
        self.hand_body = int(hand_body)
        R, p = hand_offset if hand_offset is not None else (np.eye(3), np.zeros(3))
        self._hand_R = np.asarray(R, float)
        self._hand_p = np.asarray(p, float)
        self.base = base or BaseFrame()
        self._fd_pair: tuple[mujoco.MjModel, mujoco.MjData] | None = None

    def _fd(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """A copy of the model with the integrator and step the derivatives are taken with
        (:data:`_FD_INTEGRATOR`, :data:`_FD_TIMESTEP`), and its data; made on first use, so
        that it holds every change made to the model before (gravity, mass properties). The
        file's own model keeps its integrator (an MJCF's ``integrator="RK4"``)."""
        if self._fd_pair is None:
            m = copy.copy(self.mj_model)  # MjModel's copy is a deep one
            m.opt.integrator = _FD_INTEGRATOR
            m.opt.timestep = _FD_TIMESTEP
            self._fd_pair = (m, mujoco.MjData(m))
        return self._fd_pair

    @contextlib.contextmanager
    def _watch(self):
        """Keep what MuJoCo warns about in :attr:`warnings` (once each)."""
        with mujoco_warnings() as said:
            yield
        self.warnings.extend(w for w in dict.fromkeys(said) if w not in self.warnings)

    def _set(self, q, qd=None, d=None):
        d = self.data if d is None else d
        d.qpos[self._sq] = q + self._q0
        if qd is not None:
            d.qvel[self._sv] = qd

    def inverse_dynamics(self, q, qd, qdd):
        q, qd, qdd = states_2d(q, qd, qdd, n=self.n)
        m, d = self.mj_model, self.data
        out = np.empty_like(q)
        with self._watch():
            for i in range(len(q)):
                self._set(q[i], qd[i])
                d.qacc[self._sv] = qdd[i]
                mujoco.mj_inverse(m, d)
                out[i] = d.qfrc_inverse[self._sv]
        return out

    def forward_dynamics(self, q, qd, tau):
        q, qd, tau = states_2d(q, qd, tau, n=self.n)
        m, d = self.mj_model, self.data
        out = np.empty_like(q)
        with self._watch():
            for i in range(len(q)):
                self._set(q[i], qd[i])
                d.qfrc_applied[self._sv] = tau[i]
                mujoco.mj_forward(m, d)
                out[i] = d.qacc[self._sv]
        d.qfrc_applied[:] = 0.0
        return out

    def mass_matrix(self, q):
        (q,) = states_2d(q, n=self.n)
        m, d = self.mj_model, self.data
        full = np.zeros((m.nv, m.nv))
        out = np.empty((len(q), self.n, self.n))
        ix = self._ix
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
                out[i] = d.qfrc_bias[self._sv]
        return out

    def inverse_dynamics_derivatives(self, q, qd, qdd):
        """d tau / d q, d tau / d qd by MuJoCo's finite differences (``mjd_inverseFD``,
        one-sided, step :data:`FD_STEP`, on the copy of :meth:`_fd`); MuJoCo's (input,
        output) layout transposed."""
        q, qd, qdd = states_2d(q, qd, qdd, n=self.n)
        m, d = self._fd()
        DfDq, DfDv = np.zeros((m.nv, m.nv)), np.zeros((m.nv, m.nv))
        ix = self._ix
        out = np.empty((2, len(q), self.n, self.n))
        with self._watch():
            for i in range(len(q)):
                self._set(q[i], qd[i], d)
                d.qacc[self._sv] = qdd[i]
                mujoco.mjd_inverseFD(m, d, FD_STEP, False, DfDq, DfDv, None, None, None, None,
                                     None)
                out[0, i], out[1, i] = DfDq.T[ix], DfDv.T[ix]
        return out[0], out[1]

    def forward_dynamics_derivatives(self, q, qd, tau):
        """d qdd / d q, d qdd / d qd by MuJoCo's finite differences of one semi-implicit Euler
        step (``mjd_transitionFD``, centred, step :data:`FD_STEP`; the velocity rows of A are
        1 + h d qdd / d (q, qd)), and d qdd / d tau = M^-1 (``mj_solveM``, exact); on the
        copy of :meth:`_fd`, whose Euler step of :data:`_FD_TIMESTEP` is the one meant."""
        q, qd, tau = states_2d(q, qd, tau, n=self.n)
        m, d = self._fd()
        nv = m.nv
        A = np.zeros((2 * nv + m.na, 2 * nv + m.na))
        minv = np.zeros((nv, nv))
        ix = self._ix
        out = np.empty((3, len(q), self.n, self.n))
        try:
            with self._watch():
                for i in range(len(q)):
                    self._set(q[i], qd[i], d)
                    d.qfrc_applied[self._sv] = tau[i]
                    mujoco.mj_forward(m, d)
                    mujoco.mjd_transitionFD(m, d, FD_STEP, True, A, None, None, None)
                    out[0, i] = A[nv:2 * nv, :nv][ix] / _FD_TIMESTEP
                    out[1, i] = (A[nv:2 * nv, nv:2 * nv] - np.eye(nv))[ix] / _FD_TIMESTEP
                    mujoco.mj_solveM(m, d, minv, np.eye(nv))
                    out[2, i] = minv[ix]
        finally:
            d.qfrc_applied[:] = 0.0
        return out[0], out[1], out[2]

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
                J[i, :3] = jacp[:, self._sv]
                J[i, 3:] = jacr[:, self._sv]
        return self.base.jacobian(J)

    def read_back(self, base_link: str | None, tip_link: str):
        """The compiled model as MuJoCo holds it, as the arm of the chain from ``base_link`` to
        ``tip_link`` (:mod:`zrp.validation.readback`): ``body_parentid``, the kinematics at
        ``qpos0`` (``xpos``, ``xmat``, ``xaxis``, ``xanchor``), ``body_mass``, ``body_ipos``,
        ``body_iquat`` and ``body_inertia``, ``opt.gravity``; the tool frame is the hand body's
        frame times its fixed offset (a site)."""
        from zrp.converters.mjcf import compiled_mass, compiled_tree

        from .readback import frame, tree_arm

        m = self.mj_model
        d = mujoco.MjData(m)
        d.qpos[:] = m.qpos0
        mujoco.mj_kinematics(m, d)
        bodies, _ = compiled_tree(m, d, m.body_mass.astype(float), *compiled_mass(m, d))
        body = bodies[self.hand_body]
        R = d.xmat[self.hand_body].reshape(3, 3)
        offset = bool(np.any(self._hand_p) or np.any(self._hand_R != np.eye(3)))
        tip_frame = frame(R @ self._hand_R, d.xpos[self.hand_body] + R @ self._hand_p)
        return tree_arm(bodies, base=base_link, tip_body=body.name, gravity=m.opt.gravity,
                        name=self.model or "arm", source=f"{self.name}'s model",
                        tip_frame=tip_frame if offset else None,
                        tip_name=tip_link if offset else None)


def _fast_index(ids: np.ndarray) -> slice | np.ndarray:
    """Indices as a slice where they are consecutive (the same entries, read and written
    without a gather), else as they are."""
    ids = np.asarray(ids)
    if len(ids) and np.array_equal(ids, np.arange(ids[0], ids[0] + len(ids))):
        return slice(int(ids[0]), int(ids[0]) + len(ids))
    return ids


# -- building engines -----------------------------------------------------------------------


def from_arm(arm, *, name: str = "mujoco", model_name: str | None = None) -> MujocoEngine:
    """MuJoCo compiling ``zrp.converters.to_mjcf(arm)`` (through
    ``zrp.converters.mujoco_model``, which restores inertias the compiler would refuse); the tool
    frame is body ``arm.tip_link``."""
    from zrp.converters.mjcf import mujoco_model

    model, notes = mujoco_model(arm)
    return MujocoEngine(
        model, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, arm.tip_link), name=name,
        model_name=arm.name if model_name is None else model_name,
        notes=[f"{name}: the arm written as MJCF by zrp.converters.to_mjcf, compiled by MuJoCo"]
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

    When MuJoCo's compiler refuses a URDF for a body off the chain (go1's ``base`` with an
    inertia of 1e-6 in every entry, tiago's antennas) or for a massless link on it (a link
    without ``<inertial>``), a copy reduced to the chain is compiled instead, exactly as zrp's
    import reads the file (:func:`_reduce_to_chain`), and the notes say so.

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
    with mujoco_warnings() as said:  # MuJoCo's importer warns, e.g. about limits it ignores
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
        gone = {j.name for j in locked}
        for j in locked:
            spec.delete(j)
        # what drives or measures a removed joint would name a joint that is not there
        for a in [a for a in spec.actuators if a.target in gone]:
            spec.delete(a)
        for x in [x for x in spec.sensors if x.objname in gone]:
            spec.delete(x)
        if not urdf:
            for e in list(spec.equalities):
                spec.delete(e)
    exact: dict = {}
    with mujoco_warnings() as more:
        try:
            model = spec.compile()
        except ValueError as exc:
            if urdf:
                model, exact, reduced = _reduce_to_chain(spec, path, exc, joint_names,
                                                         tip_link, base_link)
                notes += [f"{name}: {x}" for x in reduced]
            elif "inertia" not in str(exc) or spec.compiler.balanceinertia:
                raise
            else:
                # MuJoCo refuses inertias violating the triangle inequality; loading the file
                # as it is would be impossible, so let MuJoCo balance them and say that its
                # model differs.
                spec.compiler.balanceinertia = True
                model = spec.compile()
                notes.append(f"{name}: MuJoCo refused an inertia ({one_line(exc)}); compiled "
                             "with balanceinertia, so MuJoCo's model is NOT the file's")
    said += more
    notes.extend(f"{name}: MuJoCo warned: {w}" for w in dict.fromkeys(said))
    if exact:
        ids = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b): v for b, v in exact.items()}
        notes.extend(f"{name}: MuJoCo warned: {w}" for w in set_mass_properties(model, ids))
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


_ELEMENT = re.compile(r"Element name '([^']*)'")


def _reduce_to_chain(spec, path: Path, refusal: ValueError, joint_names, tip_link: str,
                     base_link: str | None):
    """Compile a URDF's spec that MuJoCo refused, changed only where the refusal is and only
    as zrp's import reads the file (:mod:`zrp.converters.tree`), until MuJoCo accepts it:

    - a body the chain does not move (the base, what is above it or hangs off it): its mass
      is dropped (it cannot change the chain's dynamics);
    - a body moving with a chain link (fixed to it, or in a branch locked at zero), or a
      chain link's own body that others move with: every body of that ZRP link is lumped
      into the body of its joint (mass, mass centre and inertia combined exactly, as the
      import does), the branches removed, the bodies on the way to the tip kept massless;
    - a lone chain body whose own mass properties the compiler refuses (a link without
      ``<inertial>``, an inertia not positive definite, which zrp reads as written and its
      model checks warn about): compiled with a placeholder, the file's exact values set in
      the compiled model afterwards, as :func:`zrp.converters.mujoco_model` does for zrp's own
      files; one violating the triangle inequality is compiled with MuJoCo's
      ``balanceinertia`` instead, and the notes say MuJoCo's model is NOT the file's.

    Anything else is refused as MuJoCo refused it.

    Returns:
        (compiled model, body name -> exact (mass, mass centre, inertia) in the body's frame
        to set in the compiled model, notes).

    Raises:
        ValueError: MuJoCo's refusal, when it is not of the kinds above.
    """
    from zrp.converters.mjcf import PLACEHOLDER_MASS, PLACEHOLDER_MOMENT
    from zrp.converters.tree import combine
    from zrp.converters.urdf import urdf_tree

    tree, *_ = urdf_tree(path)
    by_name = {b.name: b for b in tree}
    world = spec.worldbody.name
    # (the spec's bodies' own child lists cannot be read after a failed compile)
    parent = {b.name: b.parent.name for b in spec.bodies if b.name != world}
    children: dict = {}
    for child, up in parent.items():
        children.setdefault(up, []).append(child)

    def subtree(name: str) -> list[str]:
        out = [name]
        for c in children.get(name, ()):
            out += subtree(c)
        return out

    with_joint = {j.parent.name for j in spec.joints if j.name in joint_names}
    path_bodies = [tip_link if tip_link in parent else world]
    while path_bodies[-1] != (base_link or world) and path_bodies[-1] != world:
        path_bodies.append(parent[path_bodies[-1]])
    path_bodies.reverse()
    on_path = set(path_bodies)
    link_of: dict = {}  # a body the chain moves -> the body of the chain joint moving it
    owner = None
    for b in path_bodies:
        owner = b if b in with_joint else owner
        if owner is not None:
            link_of[b] = owner
            for child in children.get(b, ()):
                if child not in on_path:
                    link_of.update((k, owner) for k in subtree(child))
    exact: dict = {}
    dropped = None
    lumped: list[str] = []
    placeholders: list[str] = []
    notes = [f"MuJoCo refuses {path.name} as it is ({one_line(refusal)}); compiled a copy "
             f"reduced to the chain, as zrp's import reads it:"]
    for _ in range(len(parent) + 3):
        message = one_line(refusal)
        found = _ELEMENT.search(message)
        body = found.group(1) if found else None
        if body is not None and body not in link_of and dropped is None:
            dropped = [b for b in parent if b not in link_of]
            for b in dropped:
                _set_inertial(spec.body(b), 0.0, np.zeros(3), np.zeros((3, 3)))
            notes.append(f"the mass of the {len(dropped)} bodies the chain does not move "
                         f"dropped ({body!r} was refused)")
        elif body in link_of and link_of[body] not in lumped and \
                (body != link_of[body] or any(v == body != k for k, v in link_of.items())):
            # zrp's link: the joint's body, the bodies fixed to it and the branches off them,
            # whose combined mass properties zrp's import reads
            owner = link_of[body]
            group = [k for k, v in link_of.items() if v == owner and k != owner]
            parts = [by_name[k].inertial for k in [owner, *group]
                     if by_name[k].inertial is not None]
            frame = by_name[owner].frame
            mass, com, inertia = combine(parts) if parts else (0.0, None, np.zeros((3, 3)))
            R, p = frame[:3, :3], frame[:3, 3]
            local = (mass, np.zeros(3) if com is None else R.T @ (com - p), R.T @ inertia @ R)
            _set_inertial(spec.body(owner), *local)
            exact.pop(owner, None)
            for k in group:
                if k in on_path:  # kept, for the frames on the way to the tip
                    _set_inertial(spec.body(k), 0.0, np.zeros(3), np.zeros((3, 3)))
                elif parent[k] in on_path:
                    spec.delete(spec.body(k))
            lumped.append(owner)
            notes.append(f"the bodies moving with {owner!r} lumped into it ({body!r} was "
                         f"refused): {', '.join(group)}")
            moments = np.linalg.eigvalsh(local[2])
            if mass < PLACEHOLDER_MASS or moments[0] < PLACEHOLDER_MOMENT or \
                    moments[0] + moments[1] < moments[2]:
                exact[owner] = local
                _placeholder(spec.body(owner), local)
        elif "balanceinertia" in message and body in link_of and body == link_of[body] \
                and not spec.compiler.balanceinertia:
            # a lone chain link beyond the triangle inequality: MuJoCo's own fix, said (the
            # engines then disagree on that link, as MuJoCo would simulate it)
            spec.compiler.balanceinertia = True
            notes.append(f"MuJoCo refuses the inertia of {body!r} on the chain; compiled with "
                         f"balanceinertia, so MuJoCo's model is NOT the file's")
        elif body in link_of and body not in lumped and body not in exact:
            # a chain body's own mass properties: massless, not positive definite, or beyond
            # the triangle inequality, which zrp's import reads as they are
            t = by_name[body]
            R, p = t.frame[:3, :3], t.frame[:3, 3]
            if t.inertial is None:
                local = (0.0, np.zeros(3), np.zeros((3, 3)))
            else:
                i = t.inertial
                local = (i.mass, R.T @ (i.com - p), R.T @ i.inertia @ R)
            exact[body] = local
            _placeholder(spec.body(body), local)
            placeholders.append(body)
        else:
            raise refusal
        try:
            model = spec.compile()
            break
        except ValueError as exc:
            refusal = exc
    else:  # pragma: no cover - every step changes a body that was refused
        raise refusal
    if placeholders:
        notes.append(f"{', '.join(placeholders)}: mass properties the compiler refuses for a "
                     f"moving body (massless or not positive definite); compiled with a "
                     f"placeholder (mass >= {PLACEHOLDER_MASS:g} kg, isotropic inertia), the "
                     f"file's exact values set in the compiled model")
    return model, exact, [notes[0] + " " + "; ".join(notes[1:])]


def _placeholder(body, exact: tuple) -> None:
    """What the compiler accepts in place of a body's exact mass properties (set afterwards
    with :func:`zrp.converters.mjcf.set_mass_properties`): at least its minimum mass, and an
    isotropic inertia of the exact one's mean moment."""
    from zrp.converters.mjcf import PLACEHOLDER_MASS, PLACEHOLDER_MOMENT

    mass, com, inertia = exact
    moment = max(float(np.trace(inertia)) / 3.0, 0.0) + PLACEHOLDER_MOMENT
    _set_inertial(body, max(mass, PLACEHOLDER_MASS), com, moment * np.eye(3))


def _set_inertial(body, mass: float, com: np.ndarray, inertia: np.ndarray) -> None:
    """An explicit inertial for a spec body (SI, body frame)."""
    from zrp.converters.tree import principal_axes

    moments, axes = principal_axes(np.asarray(inertia, dtype=float))
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, axes.ravel())
    body.explicitinertial = True
    body.mass = float(mass)
    body.ipos = np.asarray(com, dtype=float)
    body.iquat = quat
    body.inertia = np.maximum(moments, 0.0)  # principal moments, as the compiler stores them
    body.fullinertia = [np.nan] * 6  # (unset: the compiler would check it again)


def _rigid_body_notes(m: mujoco.MjModel, name: str) -> list[str]:
    """What a whole model has that the rigid-body comparison cannot hold (all switched off by
    :func:`rigid_body_only`'s flags), one note for each kind present."""
    kinds = [(m.neq, "equality constraints (closed loops, coupled joints, welds)"),
             (m.ntendon, "tendons"), (m.nu, "actuators"), (m.ngeom and m.npair, "contact pairs"),
             (m.nkey, "keyframes")]
    found = [f"{k} {what}" for k, what in kinds if k]
    if not found:
        return []
    return [f"{name}: the model has " + ", ".join(found) + "; switched off (equality, "
            "constraint, contact, actuation, spring and damper flags disabled): rigid-body "
            "dynamics only"]


class MujocoRobotEngine:
    """MuJoCo on a whole robot, read from the user's file by its own URDF importer or MJCF
    compiler, in zrp's coordinates, which are MuJoCo's own: q = (p, quaternion w x y z,
    joints), v = (pdot in world axes, omega in base axes, rates). Only the order of the
    coordinates (joints matched by name) and an MJCF joint's ``ref`` (zrp's zero is the model
    as written: ``qpos = q + qpos0``) are mapped. Frames are the bodies (``fusestatic`` off
    keeps a URDF's fixed links), their Jacobians ``mj_jac`` at the body origin; the centroidal
    momentum matrix is summed from MuJoCo's body Jacobians at the mass centres and its
    world-axes body inertias (MuJoCo has no function of its own for it). MuJoCo is called
    once per state.

    Args:
        model: the compiled model (rigid-body dynamics only is switched on here).
        robot: zrp's robot of the same file (joint names and order, its base link).
        name, model_name, notes: see :class:`zrp.validation.engine.Engine`.
    """

    def __init__(self, model: mujoco.MjModel, robot, *, name: str = "mujoco",
                 model_name: str = "", notes: list[str] | None = None):
        self.mj_model = model
        self.name, self.model = name, model_name
        self.notes = list(notes or []) + _rigid_body_notes(model, name) + rigid_body_only(
            model, name)
        self.warnings: list[str] = []
        self.data = mujoco.MjData(model)
        self.version = mujoco.__version__
        self.nq, self.nv = robot.nq, robot.nv
        self.n = self.nv
        if model.nv != robot.nv:
            raise ValueError(f"MuJoCo's model has {model.nv} velocities, zrp's {robot.nv}")
        missing = [j for j in robot.joint_names
                   if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) < 0]
        if missing:
            raise ModelError(f"MuJoCo's model has no joint {missing[0]!r}")
        ids = [model.joint(j).id for j in robot.joint_names]
        base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, robot.base_link)
        self._base_body = base if base >= 0 else 1
        iq, iv = [], []
        if robot.floating:
            free = [j for j in range(model.njnt)
                    if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
            if len(free) != 1:
                raise ValueError(f"MuJoCo's model has {len(free)} free joints, zrp's robot one "
                                 "floating base")
            iq += range(model.jnt_qposadr[free[0]], model.jnt_qposadr[free[0]] + 7)
            iv += range(model.jnt_dofadr[free[0]], model.jnt_dofadr[free[0]] + 6)
        self._iq = np.r_[iq, model.jnt_qposadr[ids]].astype(int)
        self._iv = np.r_[iv, model.jnt_dofadr[ids]].astype(int)
        self._q0 = model.qpos0[self._iq].copy()
        if robot.floating:
            self._q0[:7] = 0.0  # the free joint's q is the base's pose itself
        self.available_frames = [model.body(i).name for i in range(1, model.nbody)]
        self.frames = list(self.available_frames)

    def use_frames(self, names: list[str]) -> None:
        """Compute the frame quantities of these bodies."""
        self.frames = list(names)

    @contextlib.contextmanager
    def _watch(self):
        with mujoco_warnings() as said:
            yield
        self.warnings.extend(w for w in dict.fromkeys(said) if w not in self.warnings)

    def _each(self, q, *more):
        """Per state: MjData holding q (and the first of ``more`` as qvel when given), then
        the rows of ``more``."""
        q = np.asarray(q, dtype=float)
        more = [np.asarray(x, dtype=float) for x in more]
        d = self.data
        with self._watch():
            for k in range(len(q)):
                d.qpos[self._iq] = q[k] + self._q0
                d.qvel[:] = 0.0
                if more:
                    d.qvel[self._iv] = more[0][k]
                yield (*(x[k] for x in more),)

    def inverse_dynamics(self, q, qd, qdd):
        m, d = self.mj_model, self.data
        out = []
        for _, a in self._each(q, qd, qdd):
            d.qacc[:] = 0.0
            d.qacc[self._iv] = a
            mujoco.mj_inverse(m, d)
            out.append(d.qfrc_inverse[self._iv].copy())
        return np.array(out).reshape(-1, self.nv)

    def bias_forces(self, q, qd):
        m, d = self.mj_model, self.data
        out = []
        for _ in self._each(q, qd):
            mujoco.mj_fwdPosition(m, d)
            mujoco.mj_fwdVelocity(m, d)
            out.append(d.qfrc_bias[self._iv].copy())
        return np.array(out).reshape(-1, self.nv)

    def forward_dynamics(self, q, qd, tau):
        m, d = self.mj_model, self.data
        out = []
        for _, t in self._each(q, qd, tau):
            d.qfrc_applied[:] = 0.0
            d.qfrc_applied[self._iv] = t
            mujoco.mj_forward(m, d)
            out.append(d.qacc[self._iv].copy())
        d.qfrc_applied[:] = 0.0
        return np.array(out).reshape(-1, self.nv)

    def mass_matrix(self, q):
        m, d = self.mj_model, self.data
        full = np.zeros((m.nv, m.nv))
        out = []
        for _ in self._each(q):
            mujoco.mj_fwdPosition(m, d)
            mujoco.mj_fullM(m, d, full)
            out.append(full[np.ix_(self._iv, self._iv)])
        return np.array(out).reshape(-1, self.nv, self.nv)

    def _bodies(self) -> list[int]:
        return [self.mj_model.body(f).id for f in self.frames]

    def frame_poses(self, q):
        m, d = self.mj_model, self.data
        ids = self._bodies()
        Rs, ps = [], []
        for _ in self._each(q):
            mujoco.mj_kinematics(m, d)
            Rs.append(d.xmat[ids].copy())
            ps.append(d.xpos[ids].copy())
        return np.array(Rs).reshape(-1, len(ids), 3, 3), np.array(ps).reshape(-1, len(ids), 3)

    def _jac(self, point: np.ndarray, body: int) -> np.ndarray:
        """(6, nv): MuJoCo's point Jacobian (translational, rotational) in zrp's columns."""
        m, d = self.mj_model, self.data
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jac(m, d, jacp, jacr, point, body)
        return np.concatenate([jacp, jacr])[:, self._iv]

    def frame_jacobians(self, q):
        m, d = self.mj_model, self.data
        ids = self._bodies()
        out = []
        for _ in self._each(q):
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            out.append([self._jac(d.xpos[b].copy(), b) for b in ids])
        return np.array(out).reshape(-1, len(ids), 6, self.nv)

    def center_of_mass(self, q):
        m, d = self.mj_model, self.data
        out = []
        for _ in self._each(q):
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            out.append(d.subtree_com[self._base_body].copy())
        return np.array(out).reshape(-1, 3)

    def centroidal_momentum_matrix(self, q):
        """sum over bodies b of [m_b Jp_b; R_b I_b R_b^T Jr_b + m_b (c_b - c) x Jp_b], Jp_b the
        Jacobian of b's mass centre, Jr_b its rotational one (Orin and Goswami's A_g)."""
        m, d = self.mj_model, self.data
        bodies = [b for b in range(1, m.nbody) if m.body_mass[b] > 0]
        out = []
        for _ in self._each(q):
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            c = d.subtree_com[self._base_body]
            A = np.zeros((6, self.nv))
            for b in bodies:
                J = self._jac(d.xipos[b].copy(), b)
                R = d.ximat[b].reshape(3, 3)
                mass = m.body_mass[b]
                r = d.xipos[b] - c
                A[:3] += mass * J[:3]
                A[3:] += (R * m.body_inertia[b]) @ R.T @ J[3:] + mass * np.cross(
                    r, J[:3], axis=0)
            out.append(A)
        return np.array(out).reshape(-1, 6, self.nv)


def from_robot(robot, path: str | Path, *, gravity=None, name: str = "mujoco",
               model_name: str = "") -> MujocoRobotEngine:
    """MuJoCo reading a whole robot's file itself: its URDF importer (visual and collision
    elements dropped, ``fusestatic`` off so every link stays a body, a free joint added to the
    root body where zrp's robot floats: ``--floating-base``; the importer's mimic equalities
    deleted) or its MJCF compiler (a free joint is the floating base).

    Args:
        robot: zrp's robot of the file.
        path: the user's URDF or MJCF file.
        gravity: world axes, SI; None: the file's (MJCF).
    """
    path = Path(path)
    urdf = path.suffix.lower() == ".urdf"
    with mujoco_warnings() as said:
        if urdf:
            spec = mujoco.MjSpec.from_string(_strip_urdf_geometry(path))
            spec.compiler.fusestatic = False
            spec.compiler.discardvisual = True
            mimics = list(spec.equalities)
            for e in mimics:
                spec.delete(e)
            if robot.floating:
                spec.worldbody.first_body().add_freejoint()
        else:
            spec = mujoco.MjSpec.from_file(str(path))
        model = spec.compile()
    notes = [f"{name}: {path.name} read by MuJoCo's "
             + ("URDF importer (visual and collision elements dropped, fusestatic off"
                + (", a free joint added to the root body" if robot.floating else "") + ")"
                if urdf else "MJCF compiler")]
    if urdf and mimics:
        notes.append(f"{name}: the importer's {len(mimics)} mimic equalities deleted")
    notes.extend(f"{name}: MuJoCo warned: {w}" for w in dict.fromkeys(said))
    if gravity is not None:
        model.opt.gravity[:] = gravity
    return MujocoRobotEngine(model, robot, name=name, model_name=model_name, notes=notes)
