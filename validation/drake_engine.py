"""Drake as an :class:`zrp.validation.engine.Engine` (``pip install 'zrp[drake]'``).

Drake reads URDF and MJCF with its own parsers into a continuous-time ``MultibodyPlant``
(float64). Conventions converted here, each stated in the engine's notes:

- a root body without a joint to the world (a URDF whose root is not a ``world`` link) would
  float: it is welded to the world;
- URDF ``<dynamics damping>`` and MJCF joint damping enter Drake's inverse and forward
  dynamics: set to zero, as are actuators' rotor inertias (reflected inertia);
- visual and collision elements of a URDF are dropped (their meshes are not needed for
  dynamics and often cannot be found), as are ``<mimic>`` elements (Drake makes them
  constraints of discrete plants only; the joints they couple are off the chain, locked);
- joints off the chain are locked at zero: every quantity is the chain's block of the full
  model's at zero position, velocity and acceleration of the others, which is the reduced
  model's exactly; forward dynamics is Drake's ``EvalTimeDerivatives`` (its articulated-body
  solve, torques through the applied-generalized-force port) when the chain is the whole
  model, and ``M^-1 (tau - h)`` from Drake's mass matrix and bias terms otherwise;
- ``CalcInverseDynamics`` with the force elements' contribution (gravity) gives zrp's tau;
  the bias forces are ``CalcBiasTerm`` (C v) minus ``CalcGravityGeneralizedForces``; the
  Jacobian is ``CalcJacobianSpatialVelocity`` (rows: angular; linear) with its blocks swapped.

What Drake's parsers warn about (through its logger) goes into the notes, not the terminal.
Drake is called once per state.
"""

from __future__ import annotations

import contextlib
import logging
from pathlib import Path

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    BodyIndex,
    JacobianWrtVariable,
    MultibodyForces,
    SpatialInertia,
    UnitInertia,
)
from zrp.converters.tree import TreeBody

from zrp.errors import ModelError

from .engine import (
    BaseFrame,
    mjcf_gravity,
    states_2d,
    urdf_for_dynamics,
    urdf_inertials,
    urdf_root_and_joints,
)


def _version() -> str:
    from importlib import metadata

    return metadata.version("drake")


@contextlib.contextmanager
def _drake_log(said: list[str]):
    """Drake's log messages (parser warnings) into ``said`` instead of the terminal."""
    log = logging.getLogger("drake")

    class Keep(logging.Handler):
        def emit(self, record):
            said.append(" ".join(record.getMessage().split()))

    handler, propagate = Keep(), log.propagate
    log.addHandler(handler)
    log.propagate = False
    try:
        yield
    finally:
        log.removeHandler(handler)
        log.propagate = propagate


class DrakeEngine:
    """Drake on a finalized plant whose joints include the arm's (SI).

    Args:
        plant: the finalized continuous ``MultibodyPlant``.
        joint_names: the arm's joints, in order (one dof each).
        tip_frame: name of the frame carrying the tool frame (a body's frame).
        base: pose of zrp's base frame in Drake's world.
        name, model_name, notes: see :class:`zrp.validation.engine.Engine`.
    """

    def __init__(self, plant: MultibodyPlant, joint_names, tip_frame: str, *,
                 base: BaseFrame | None = None, name: str = "drake", model_name: str = "",
                 notes: list[str] | None = None):
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self.name = name
        self.version = _version()
        self.model = model_name
        self.notes = list(notes or [])
        self.base = base or BaseFrame()
        joints = [plant.GetJointByName(j) for j in joint_names]
        if any(j.num_velocities() != 1 or j.num_positions() != 1 for j in joints):
            raise ValueError("Drake model has chain joints with more than one dof")
        self.n = len(joints)
        self._iq = np.array([j.position_start() for j in joints])
        self._iv = np.array([j.velocity_start() for j in joints])
        self._q0 = plant.GetPositions(self.context).copy()  # others at their zero position
        self._nv = plant.num_velocities()
        self._whole = self._nv == self.n
        self.tip = plant.GetFrameByName(tip_frame)
        self.world = plant.world_frame()
        self._port = plant.get_applied_generalized_force_input_port()
        self._port.FixValue(self.context, np.zeros(self._nv))
        self._forces = MultibodyForces(plant)

    def _set(self, q, qd=None):
        x = self._q0.copy()
        x[self._iq] = q
        self.plant.SetPositions(self.context, x)
        v = np.zeros(self._nv)
        if qd is not None:
            v[self._iv] = qd
        self.plant.SetVelocities(self.context, v)

    def _full(self, x):
        v = np.zeros(self._nv)
        v[self._iv] = x
        return v

    def inverse_dynamics(self, q, qd, qdd):
        q, qd, qdd = states_2d(q, qd, qdd, n=self.n)
        p, c, f = self.plant, self.context, self._forces
        out = np.empty_like(q)
        for i in range(len(q)):
            self._set(q[i], qd[i])
            p.CalcForceElementsContribution(c, f)  # gravity (damping is zero)
            out[i] = p.CalcInverseDynamics(c, self._full(qdd[i]), f)[self._iv]
        return out

    def _bias(self):
        p, c = self.plant, self.context
        return p.CalcBiasTerm(c) - p.CalcGravityGeneralizedForces(c)

    def forward_dynamics(self, q, qd, tau):
        q, qd, tau = states_2d(q, qd, tau, n=self.n)
        p, c = self.plant, self.context
        out = np.empty_like(q)
        ix = np.ix_(self._iv, self._iv)
        nq = p.num_positions()
        for i in range(len(q)):
            self._set(q[i], qd[i])
            if self._whole:
                self._port.FixValue(c, self._full(tau[i]))
                out[i] = p.EvalTimeDerivatives(c).CopyToVector()[nq:][self._iv]
            else:
                M = p.CalcMassMatrix(c)[ix]
                out[i] = np.linalg.solve(M, tau[i] - self._bias()[self._iv])
        self._port.FixValue(c, np.zeros(self._nv))
        return out

    def mass_matrix(self, q):
        (q,) = states_2d(q, n=self.n)
        out = np.empty((len(q), self.n, self.n))
        ix = np.ix_(self._iv, self._iv)
        for i in range(len(q)):
            self._set(q[i])
            out[i] = self.plant.CalcMassMatrix(self.context)[ix]
        return out

    def bias_forces(self, q, qd):
        q, qd = states_2d(q, qd, n=self.n)
        out = np.empty_like(q)
        for i in range(len(q)):
            self._set(q[i], qd[i])
            out[i] = self._bias()[self._iv]
        return out

    def hand_pose(self, q):
        (q,) = states_2d(q, n=self.n)
        R = np.empty((len(q), 3, 3))
        p = np.empty((len(q), 3))
        for i in range(len(q)):
            self._set(q[i])
            X = self.plant.CalcRelativeTransform(self.context, self.world, self.tip)
            R[i], p[i] = X.rotation().matrix(), X.translation()
        return self.base.pose(R, p)

    def hand_jacobian(self, q):
        (q,) = states_2d(q, n=self.n)
        J = np.empty((len(q), 6, self.n))
        w = self.world
        for i in range(len(q)):
            self._set(q[i])
            Jw = self.plant.CalcJacobianSpatialVelocity(
                self.context, JacobianWrtVariable.kV, self.tip, np.zeros(3), w, w)
            J[i, :3] = Jw[3:, self._iv]  # Drake's rows: angular, then linear
            J[i, 3:] = Jw[:3, self._iv]
        return self.base.jacobian(J)

    def read_back(self, base_link: str | None, tip_link: str):
        """The plant as Drake holds it after parsing, as the arm of the chain from
        ``base_link`` to ``tip_link`` (:mod:`zrp.validation.readback`): each joint's parent and
        child body, its type and axis (``revolute_axis``, ``translation_axis``, in the frame on
        the child, placed at the zero position), each body's pose and its spatial inertia in
        the engine's context (where the file's inertias were set back), the gravity field."""
        from pydrake.multibody.tree import PrismaticJoint, RevoluteJoint, WeldJoint

        from .readback import frame, joint_of, tree_arm, world_inertial

        p = self.plant
        ctx = self.context.Clone()
        p.SetPositions(ctx, self._q0)
        p.SetVelocities(ctx, np.zeros(self._nv))
        world = p.world_frame()

        def pose(f):
            X = p.CalcRelativeTransform(ctx, world, f)
            return X.rotation().matrix(), X.translation()

        parent, joints = {}, {}
        for j in p.GetJointIndices():
            joint = p.get_joint(j)
            child = int(joint.child_body().index())
            parent[child] = int(joint.parent_body().index())
            R, x = pose(joint.frame_on_child())
            if isinstance(joint, RevoluteJoint):
                joints[child] = [joint_of(joint.name(), "revolute", R @ joint.revolute_axis(),
                                          x, "Drake")]
            elif isinstance(joint, PrismaticJoint):
                joints[child] = [joint_of(joint.name(), "prismatic",
                                          R @ joint.translation_axis(), x, "Drake")]
            elif not isinstance(joint, WeldJoint):
                joints[child] = [joint_of(joint.name(), "free", np.zeros(3), x, "Drake")]
        order = sorted(range(p.num_bodies()), key=lambda b: self._depth(b, parent))
        place = {b: k for k, b in enumerate(order)}
        bodies = []
        for b in order:
            body = p.get_body(BodyIndex(b))
            R, x = pose(body.body_frame())
            M = body.CalcSpatialInertiaInBodyFrame(ctx)
            mass, com = M.get_mass(), M.get_com()
            about_com = M.CalcRotationalInertia().CopyToFullMatrix3() - mass * (
                com @ com * np.eye(3) - np.outer(com, com))
            bodies.append(TreeBody(body.name(), place.get(parent.get(b), -1), frame(R, x),
                                   f"Drake's body {body.name()!r}", joints.get(b, []),
                                   world_inertial(mass, com, about_com, R, x)))
        tip = self.tip.body().name()
        tip_frame = None if self.tip.name() == tip else frame(*pose(self.tip))
        return tree_arm(bodies, base=base_link, tip_body=tip,
                        gravity=p.gravity_field().gravity_vector(), name=self.model or "arm",
                        source=f"{self.name}'s model", tip_frame=tip_frame,
                        tip_name=tip_link if tip_frame is not None else None)

    @staticmethod
    def _depth(b: int, parent: dict) -> int:
        k = 0
        while b in parent:
            b, k = parent[b], k + 1
        return k


# -- building engines -----------------------------------------------------------------------


def _plant(text: str, fmt: str, name: str, source: str, *, weld: bool = True
           ) -> tuple[MultibodyPlant, list[str]]:
    """A finalized plant of URDF or MJCF text, roots welded (unless not ``weld``: then Drake
    gives each a quaternion floating joint), damping and rotor inertia zeroed; and the notes
    saying what was changed or warned about."""
    notes, said = [], []
    plant = MultibodyPlant(0.0)
    with _drake_log(said):
        try:
            Parser(plant).AddModelsFromString(text, fmt)
        except RuntimeError as exc:
            raise ModelError(f"{source}: Drake's {fmt.upper()} parser refuses it: "
                             + " ".join(str(exc).split())) from None
    children = {plant.get_joint(j).child_body().index() for j in plant.GetJointIndices()}
    welded = []
    for b in map(BodyIndex, range(1, plant.num_bodies())):  # 0 is the world
        if weld and b not in children:
            body = plant.get_body(b)
            plant.WeldFrames(plant.world_frame(), body.body_frame())
            welded.append(body.name())
    if welded:
        notes.append(f"{name}: welded to the world (Drake would let them float): "
                     + ", ".join(welded))
    damped = []
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        if hasattr(joint, "default_damping") and joint.num_velocities() == 1 \
                and joint.default_damping() != 0:
            damped.append(f"{joint.name()} {joint.default_damping():.3g}")
            joint.set_default_damping(0.0)
    if damped:
        notes.append(f"{name}: joint damping (N m s/rad) set to zero for the comparison: "
                     + ", ".join(damped))
    rotors = []
    for a in plant.GetJointActuatorIndices():
        act = plant.get_joint_actuator(a)
        if act.default_rotor_inertia() != 0:
            rotors.append(act.name())
            act.set_default_rotor_inertia(0.0)
    if rotors:
        notes.append(f"{name}: rotor (reflected) inertia set to zero: " + ", ".join(rotors))
    plant.Finalize()
    notes.extend(f"{name}: Drake's parser warned: {w}" for w in dict.fromkeys(said))
    return plant, notes


def from_arm(arm, *, name: str = "drake", model_name: str | None = None) -> DrakeEngine:
    """Drake parsing ``zrp.converters.to_urdf(arm)``; the tool frame is link ``arm.tip_link``."""
    from zrp.converters.urdf import to_urdf

    text = to_urdf(arm)
    plant, notes = _plant(text, "urdf", name, f"{arm.name} (zrp.converters.to_urdf)")
    plant_gravity(plant, arm.to_si().gravity)
    joints = urdf_root_and_joints(text)[1]
    engine = DrakeEngine(plant, joints, arm.tip_link, name=name,
                         model_name=arm.name if model_name is None else model_name,
                         notes=[f"{name}: the arm written as URDF by zrp.converters.to_urdf, "
                                "parsed by Drake's URDF parser"] + notes)
    _exact_inertias(engine, arm, joints)
    return engine


def _exact_inertias(engine: DrakeEngine, arm, joints: list[str]) -> None:
    """Write the arm's exact inertias into the engine's context where Drake's parser changed
    them (it replaces an inertia violating the triangle inequality, as the paper's link 4's,
    after warning), with a note; Drake computes with the context's values as they are."""
    si = arm.to_si()
    plant, ctx = engine.plant, engine.context
    inertials = {}
    for k, joint in enumerate(joints):
        body = plant.GetJointByName(joint).child_body()
        R = plant.CalcRelativeTransform(ctx, plant.world_frame(), body.body_frame()) \
            .rotation().matrix()  # body axes at the zero position, in base (world) axes
        inertials[body.name()] = (float(si.mass[k]), body.CalcCenterOfMassInBodyFrame(ctx),
                                  R.T @ si.inertia[k] @ R)
    _set_inertias(engine, inertials)


def _set_inertias(engine: DrakeEngine, inertials: dict) -> None:
    """Set each body's inertia (body name -> mass, mass centre and inertia about it, body
    axes) in the engine's context where it differs from the plant's, with a note."""
    plant, ctx = engine.plant, engine.context
    changed, unheld = [], []
    for name, (m, com, I_cm) in inertials.items():
        if not plant.HasBodyNamed(name):
            continue
        body = plant.GetBodyByName(name)
        if m == 0:
            # Drake's inertia is m times a unit inertia: a massless body has none, and its
            # parser gives one with rotational inertia but no mass 1 kg (bolt.urdf's feet)
            if body.CalcSpatialInertiaInBodyFrame(ctx).get_mass() != 0:
                body.SetSpatialInertiaInBodyFrame(ctx, SpatialInertia.Zero())
                if np.any(I_cm != 0):
                    unheld.append(f"{name} (mass 0, principal moments up to "
                                  f"{np.abs(np.linalg.eigvalsh(I_cm)).max():.3g} kg m^2)")
                else:
                    changed.append(name)
            continue
        # unit inertia about the body origin: (I_cm + m (|c|^2 1 - c c^T)) / m
        G = I_cm / m + (com @ com) * np.eye(3) - np.outer(com, com)
        now = body.CalcSpatialInertiaInBodyFrame(ctx).CalcRotationalInertia() \
            .CopyToFullMatrix3() / m
        if np.allclose(now, G, rtol=1e-14, atol=0):
            continue
        unit = UnitInertia(G[0, 0], G[1, 1], G[2, 2], G[0, 1], G[0, 2], G[1, 2])
        body.SetSpatialInertiaInBodyFrame(ctx, SpatialInertia(m, np.asarray(com), unit,
                                                              skip_validity_check=True))
        changed.append(body.name())
    if changed:
        engine.notes.append(f"{engine.name}: Drake's parser replaced the inertia of "
                            f"{', '.join(changed)} (non-physical, its warning above); the "
                            "file's values are set in its context")
    if unheld:
        engine.notes.append(f"{engine.name}: Drake holds no rotational inertia without mass, "
                            f"and its parser gave 1 kg to {', '.join(unheld)}; set to no mass "
                            "and no inertia: Drake's model is NOT the file's there")


def plant_gravity(plant: MultibodyPlant, g_world) -> None:
    plant.mutable_gravity_field().set_gravity_vector(np.asarray(g_world, dtype=float))


#: the mass Drake's copy of an MJCF file gives its massless bodies' inertials, kg: Drake's
#: parser needs a positive one (a zero aborts the process), and 1e-300 kg changes no digit of
#: any result (it is 1e-290 of the lightest real link)
TINY_MASS = 1e-300


def _mjcf_for_drake(path: Path) -> tuple[str, str]:
    """MJCF text whose massless ``<inertial>`` elements have :data:`TINY_MASS`: Drake's parser
    requires an inertial of positive mass (it aborts the process on a zero one); asset paths
    are absolute. Returns (text, what was changed, for the notes)."""
    from lxml import etree

    try:
        root = etree.parse(str(path), etree.XMLParser(resolve_entities=False, no_network=True,
                                                      remove_comments=True)).getroot()
    except (OSError, etree.XMLSyntaxError) as exc:
        raise ModelError(f"{path}: not valid XML: {exc}") from None
    # parsed from a string: relative asset paths are made absolute, as MuJoCo resolves them
    base = path.resolve().parent
    compiler = root.find("compiler")
    if compiler is None:
        compiler = etree.SubElement(root, "compiler")
        root.insert(0, compiler)
    for attr in ("meshdir", "texturedir"):
        compiler.set(attr, str(base / (compiler.get(attr) or compiler.get("assetdir") or "")))
    for el in root.iter("include"):
        if el.get("file"):
            el.set("file", str(base / el.get("file")))
    changed = []
    # mesh geoms of bodies with an explicit inertial add nothing to the dynamics (unless the
    # compiler takes inertias from geoms), and Drake's MJCF parser reads .obj meshes only
    if compiler.get("inertiafromgeom", "auto") != "true":
        dropped = 0
        for body in root.iter("body"):
            if body.find("inertial") is None:
                continue
            for geom in body.findall("geom"):
                if geom.get("type") == "mesh" or geom.get("mesh"):
                    body.remove(geom)
                    dropped += 1
        used = {g.get("mesh") for g in root.iter("geom")}
        for asset in root.iter("asset"):
            for mesh in asset.findall("mesh"):
                if mesh.get("name", Path(mesh.get("file", "")).stem) not in used:
                    asset.remove(mesh)
        if dropped:
            changed.append(f"{dropped} mesh geoms of bodies with explicit inertials dropped")
    massless = [el for el in root.iter("inertial") if float(el.get("mass", "1")) == 0]
    for el in massless:
        el.set("mass", repr(TINY_MASS))
    if massless:
        changed.append(f"massless bodies given {TINY_MASS:g} kg: "
                       + ", ".join(el.getparent().get("name", "?") for el in massless))
    return etree.tostring(root, encoding="unicode"), "; ".join(changed)


def _parsed(path: Path, name: str, *, weld: bool = True
            ) -> tuple[MultibodyPlant, list[str], str, bool]:
    """A user's file parsed by Drake's own URDF or MJCF parser (:func:`_plant`): the plant,
    the notes, the text parsed, and whether the parser replaced an inertia it finds
    non-physical (said in the notes for MJCF)."""
    urdf = path.suffix.lower() == ".urdf"
    text, changed = urdf_for_dynamics(path) if urdf else _mjcf_for_drake(path)
    plant, notes = _plant(text, "urdf" if urdf else "xml", name, str(path), weld=weld)
    notes = [f"{name}: {path.name} parsed by Drake's {'URDF' if urdf else 'MJCF'} parser"
             + (f" ({changed})" if changed else "")] + notes
    replaced = any("CouldBePhysicallyValid" in n or "'mass > 0' failed" in n for n in notes)
    if replaced and not urdf:
        notes.append(f"{name}: Drake's parser replaced an inertia it finds non-physical (its "
                     "warning above): Drake's model is NOT the file's there")
    return plant, notes, text, replaced


def from_file(path: str | Path, *, joint_names, tip_link: str, base_link: str | None = None,
              gravity=None, name: str = "drake", model_name: str = "") -> DrakeEngine:
    """Drake parsing a user's URDF or MJCF file with its own parser.

    Args:
        path: a ``.urdf`` or MJCF (``.xml``/``.mjcf``) file.
        joint_names: the chain's moving joints, base to tip; the others are locked at zero.
        tip_link: the link (body) whose frame is the tool frame.
        base_link: the link whose frame is zrp's base frame (default: the world).
        gravity: base axes, SI; None: the file's (MJCF) or standard gravity along -z (URDF).
    """
    path = Path(path)
    urdf = path.suffix.lower() == ".urdf"
    plant, notes, text, replaced = _parsed(path, name)
    names = {plant.get_joint(j).name() for j in plant.GetJointIndices()}
    missing = [j for j in joint_names if j not in names]
    if missing:
        raise ModelError(f"{path}: Drake's model has no joint {missing[0]!r}")
    locked = sorted(n for n in names if n not in joint_names
                    and plant.GetJointByName(n).num_velocities() > 0)
    if locked:
        notes.append(f"{name}: locked at zero (the chain's block of the full model): "
                     + ", ".join(locked))
    for link in (tip_link, base_link):
        if link is not None and not plant.HasFrameNamed(link):
            raise ModelError(f"{path}: Drake's model has no link (body) {link!r}")
    base = BaseFrame()
    if base_link is not None:
        ctx = plant.CreateDefaultContext()
        X = plant.CalcRelativeTransform(ctx, plant.world_frame(),
                                        plant.GetFrameByName(base_link))
        base = BaseFrame(X.rotation().matrix(), X.translation())
    if gravity is None:
        g = np.array([0.0, 0.0, -9.80665]) if urdf else mjcf_gravity(path)
    else:
        g = base.to_world(gravity)
    plant_gravity(plant, g)
    engine = DrakeEngine(plant, joint_names, tip_link, base=base, name=name,
                         model_name=model_name, notes=notes)
    if replaced:  # the file's own inertials, written back where the parser replaced them
        from lxml import etree

        _set_inertias(engine, urdf_inertials(etree.fromstring(text.encode())))
    return engine


class DrakeRobotEngine:
    """Drake on a whole robot parsed from the user's file, in zrp's coordinates.

    Drake's floating body (the quaternion floating joint it gives an unwelded root) orders its
    coordinates (quaternion w x y z, position) and its velocities (angular velocity in world
    axes, then the origin's velocity in world axes) otherwise than zrp (position, quaternion;
    pdot in world axes, omega in base axes), so ``v_drake = T v`` with T a permutation with the
    base's rotation R in it, orthogonal: generalized forces ``T^T tau_drake``, the mass matrix
    ``T^T M T``, Jacobians and the momentum matrix ``X T``, accelerations ``T^T vdot`` (the
    derivative of ``R omega`` is ``R omega_dot``). Forward dynamics is ``M^-1 (tau - h)`` from
    Drake's mass matrix and bias terms; the centroidal momentum matrix is Drake's spatial
    momentum about the mass centre for each unit velocity. Drake is called once per state.

    Args:
        plant: the finalized plant (gravity set).
        robot: zrp's robot of the same file (joint names and order, floating or not).
        name, model_name, notes: see :class:`zrp.validation.engine.Engine`.
    """

    def __init__(self, plant: MultibodyPlant, robot, *, name: str = "drake",
                 model_name: str = "", notes: list[str] | None = None):
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self.name, self.model, self.notes = name, model_name, list(notes or [])
        self.version = _version()
        self.nq, self.nv = robot.nq, robot.nv
        self.n = self.nv
        if plant.num_velocities() != robot.nv:
            raise ValueError(f"Drake's plant has {plant.num_velocities()} velocities, zrp's "
                             f"{robot.nv}")
        names = {plant.get_joint(j).name() for j in plant.GetJointIndices()}
        missing = [j for j in robot.joint_names if j not in names]
        if missing:
            raise ModelError(f"Drake's model has no joint {missing[0]!r}")
        joints = [plant.GetJointByName(j) for j in robot.joint_names]
        self._jq = np.array([j.position_start() for j in joints], dtype=int)
        self._jv = np.array([j.velocity_start() for j in joints], dtype=int)
        self.floating = bool(robot.floating)
        self._bq = self._bv = 0
        if self.floating:
            free = [plant.get_body(b) for b in plant.GetFloatingBaseBodies()]
            if len(free) != 1:
                raise ValueError(f"Drake's plant has {len(free)} floating bodies, zrp's robot "
                                 "one floating base")
            self._bq = free[0].floating_positions_start()
            self._bv = free[0].floating_velocities_start_in_v()
        bodies = [plant.get_body(BodyIndex(b)) for b in range(1, plant.num_bodies())]
        self._frames = {b.name(): b.body_frame() for b in bodies}
        self.available_frames = list(self._frames)
        self.frames = list(self.available_frames)

    def use_frames(self, names: list[str]) -> None:
        """Compute the frame quantities of these bodies' frames."""
        self.frames = list(names)

    def _each(self, q, *more):
        """Per state: Drake's context at q (velocities zero), T, the rows of ``more``."""
        q = np.asarray(q, dtype=float)
        more = [np.asarray(x, dtype=float) for x in more]
        p, c = self.plant, self.context
        for k in range(len(q)):
            x = q[k]
            qd = np.zeros(p.num_positions())
            T = np.zeros((self.nv, self.nv))
            j = 0
            if self.floating:
                w, xyz = x[3:7] / np.linalg.norm(x[3:7]), x[:3]
                qd[self._bq:self._bq + 4], qd[self._bq + 4:self._bq + 7] = w, xyz
                R = _quat_matrix(w)
                T[self._bv:self._bv + 3, 3:6] = R
                T[self._bv + 3:self._bv + 6, 0:3] = np.eye(3)
                j = 7
            qd[self._jq] = x[j:]
            T[self._jv, np.arange(6 * self.floating, self.nv)] = 1.0
            p.SetPositions(c, qd)
            p.SetVelocities(c, np.zeros(self.nv))
            yield (T, *(m[k] for m in more))

    def _h(self) -> np.ndarray:
        p, c = self.plant, self.context
        return p.CalcBiasTerm(c) - p.CalcGravityGeneralizedForces(c)

    def inverse_dynamics(self, q, qd, qdd):
        p, c = self.plant, self.context
        out = []
        f = MultibodyForces(p)
        for T, v, a in self._each(q, qd, qdd):
            p.SetVelocities(c, T @ v)
            p.CalcForceElementsContribution(c, f)  # gravity (damping is zero)
            out.append(T.T @ p.CalcInverseDynamics(c, T @ a, f))
        return np.array(out).reshape(-1, self.nv)

    def bias_forces(self, q, qd):
        out = []
        for T, v in self._each(q, qd):
            self.plant.SetVelocities(self.context, T @ v)
            out.append(T.T @ self._h())
        return np.array(out).reshape(-1, self.nv)

    def forward_dynamics(self, q, qd, tau):
        p, c = self.plant, self.context
        out = []
        for T, v, t in self._each(q, qd, tau):
            p.SetVelocities(c, T @ v)
            out.append(T.T @ np.linalg.solve(p.CalcMassMatrix(c), T @ t - self._h()))
        return np.array(out).reshape(-1, self.nv)

    def mass_matrix(self, q):
        p, c = self.plant, self.context
        return np.array([T.T @ p.CalcMassMatrix(c) @ T for (T,) in self._each(q)]
                        ).reshape(-1, self.nv, self.nv)

    def frame_poses(self, q):
        p, c = self.plant, self.context
        Rs, ps = [], []
        for _ in self._each(q):
            X = [p.CalcRelativeTransform(c, p.world_frame(), self._frames[f])
                 for f in self.frames]
            Rs.append([x.rotation().matrix() for x in X])
            ps.append([x.translation() for x in X])
        k = len(self.frames)
        return np.array(Rs).reshape(-1, k, 3, 3), np.array(ps).reshape(-1, k, 3)

    def frame_jacobians(self, q):
        p, c = self.plant, self.context
        world = p.world_frame()
        out = []
        for (T,) in self._each(q):
            Js = []
            for f in self.frames:
                J = p.CalcJacobianSpatialVelocity(c, JacobianWrtVariable.kV, self._frames[f],
                                                  np.zeros(3), world, world)
                Js.append(np.concatenate([J[3:], J[:3]]) @ T)  # Drake's rows: angular first
            out.append(Js)
        return np.array(out).reshape(-1, len(self.frames), 6, self.nv)

    def center_of_mass(self, q):
        p, c = self.plant, self.context
        return np.array([p.CalcCenterOfMassPositionInWorld(c).copy() for _ in self._each(q)]
                        ).reshape(-1, 3)

    def centroidal_momentum_matrix(self, q):
        p, c = self.plant, self.context
        out = []
        for (T,) in self._each(q):
            com = p.CalcCenterOfMassPositionInWorld(c)
            A = np.empty((6, self.nv))
            for j in range(self.nv):
                p.SetVelocities(c, T[:, j])
                h = p.CalcSpatialMomentumInWorldAboutPoint(c, com)
                A[:3, j], A[3:, j] = h.translational(), h.rotational()
            out.append(A)
        return np.array(out).reshape(-1, 6, self.nv)


def _quat_matrix(w: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    from pydrake.common.eigen_geometry import Quaternion

    return Quaternion(w).rotation()


def from_robot(robot, path: str | Path, *, gravity=None, name: str = "drake",
               model_name: str = "") -> DrakeRobotEngine:
    """Drake parsing a whole robot's file with its own URDF or MJCF parser: a fixed base's
    root welded to the world; a floating one left unwelded, so that Drake gives it its
    quaternion floating joint (an MJCF free joint is read so too).

    Args:
        robot: zrp's robot of the file.
        path: the user's URDF or MJCF file.
        gravity: world axes, SI; None: the file's (MJCF).
    """
    path = Path(path)
    plant, notes, _, replaced = _parsed(path, name, weld=not robot.floating)
    if robot.floating:
        notes.append(f"{name}: the root body left unwelded: Drake's quaternion floating joint")
    if replaced and path.suffix.lower() == ".urdf":
        notes.append(f"{name}: Drake's parser replaced an inertia it finds non-physical (its "
                     "warning above): Drake's model is NOT the file's there")
    plant_gravity(plant, mjcf_gravity(path) if gravity is None else gravity)
    return DrakeRobotEngine(plant, robot, name=name, model_name=model_name, notes=notes)
