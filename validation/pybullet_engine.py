"""PyBullet as an :class:`zrp.validation.engine.Engine` (``pip install 'zrp[pybullet]'``).

PyBullet reads URDF with its own parser (``loadURDF``), in a ``DIRECT`` physics client of its
own. Conventions converted here, each stated in the engine's notes:

- ``URDF_USE_INERTIA_FROM_FILE``: without it Bullet recomputes inertias from the collision
  shapes; Bullet then keeps each inertia as principal moments in a rotated frame, whose
  eigen-decomposition costs about 1e-10 relative on off-diagonal products of inertia: hence
  PyBullet's tolerance class (below);
- the base link is fixed (``useFixedBase``); joints off the chain are made fixed in the copy
  Bullet reads (locked at zero), visual, collision, mimic and transmission elements dropped
  (missing meshes fail the load);
- inverse dynamics and the mass matrix are ``calculateInverseDynamics`` and
  ``calculateMassMatrix`` (Bullet's Featherstone multibody, float64); bias forces are inverse
  dynamics at zero acceleration;
- forward dynamics has no call of its own: it is one ``stepSimulation`` of a semi-implicit
  Euler step from (q, qd) under the torques (motors disabled, torque control), ``qdd =
  (qd' - qd) / dt``; before it, joint damping, linear and angular damping and joint limits are
  switched off and the joint speed cap raised (Bullet applies all of them when stepping). The
  difference quotient loses about ``eps |qd| / dt`` (the tolerance class);
- the tool frame is the tip link's URDF frame (``getLinkState(..., computeForwardKinematics)``,
  ``worldLinkFramePosition``): PyBullet reports link poses in single precision (6e-8
  relative), hence the hand pose's tolerance class; the Jacobian is ``calculateJacobian`` at
  that frame's origin (its local point is in the link's URDF frame, not, as documented, in the
  centre-of-mass frame; translational, rotational blocks in world axes, as zrp's rows).

PyBullet is called once per state.
"""

from __future__ import annotations

import contextlib
import tempfile
from pathlib import Path

import numpy as np
from zrp.converters.tree import TreeBody

from zrp.errors import ModelError

from .engine import (
    BaseFrame,
    captured_output,
    states_2d,
    urdf_for_dynamics,
    urdf_root_and_joints,
)

#: the time step of the forward-dynamics step, s: the difference quotient's round-off is
#: eps |qd| / DT, 2e-14 relative for unit rates
DT = 1e-2

#: joints (fixed ones included) from which PyBullet's getJointStates and getLinkState fail on
#: a body: its shared-memory state has room for 128 degrees of freedom (tiago_dual.urdf has 129)
MAX_JOINTS = 128


with captured_output():
    import pybullet as pb


def _version() -> str:
    from importlib import metadata

    return metadata.version("pybullet")


class PyBulletEngine:
    """PyBullet on a URDF (text) whose movable joints are the arm's (SI).

    Args:
        text: URDF text (with only the chain's joints movable).
        joint_names: the arm's joints, base to tip.
        tip_link: the link whose frame is the tool frame.
        gravity: world axes (the URDF root's), SI.
        base: pose of zrp's base frame in the URDF root's axes.
        name, model_name, notes: see :class:`zrp.validation.engine.Engine`.
    """

    def __init__(self, text: str, joint_names, *, tip_link: str, gravity, source: str = "",
                 base: BaseFrame | None = None, name: str = "pybullet", model_name: str = "",
                 notes: list[str] | None = None):
        text, inertials = _for_bullet(text)
        with captured_output():  # it prints its build time
            self.client = pb.connect(pb.DIRECT)
        c = self.client
        said: list[str] = []
        with tempfile.TemporaryDirectory() as tmp:  # loadURDF reads files only
            urdf = Path(tmp) / "model.urdf"
            urdf.write_text(text)
            try:
                with captured_output(said):
                    self.body = pb.loadURDF(str(urdf), useFixedBase=True,
                                            flags=pb.URDF_USE_INERTIA_FROM_FILE,
                                            physicsClientId=c)
            except pb.error as exc:
                pb.disconnect(c)
                raise ModelError(f"{source}: PyBullet's URDF parser refuses it: {exc}") from None
        self.name = name
        self.version = _version()
        self.model = model_name
        self.notes = list(notes or [])
        self.notes += [f"{name}: PyBullet's URDF importer warned: {w}"
                       for w in dict.fromkeys(said)]
        self.base = base or BaseFrame()
        count = pb.getNumJoints(self.body, physicsClientId=c)
        if count >= MAX_JOINTS:
            pb.disconnect(c)
            raise ModelError(f"{source}: PyBullet cannot read the joint states of a body with "
                             f"{count} joints (fixed ones count; at most {MAX_JOINTS - 1}: its "
                             "state request fails from 128)")
        joints = [pb.getJointInfo(self.body, j, physicsClientId=c) for j in range(count)]
        movable = [j for j in joints if j[2] != pb.JOINT_FIXED]
        order = [j[1].decode() for j in movable]  # Bullet's dof order
        missing = [j for j in joint_names if j not in order]
        if missing or len(order) != len(joint_names):
            raise ModelError(f"{source}: PyBullet's movable joints {order} are not the chain's "
                             f"{list(joint_names)}")
        self.n = len(order)
        self._idx = np.array([order.index(j) for j in joint_names])  # arm -> Bullet dof
        self._joints = [j[0] for j in movable]
        links = {j[12].decode(): j[0] for j in joints}
        if tip_link not in links:
            raise ModelError(f"{source}: PyBullet's model has no link {tip_link!r}")
        self.tip = links[tip_link]
        pb.setGravity(*np.asarray(gravity, dtype=float), physicsClientId=c)
        pb.setTimeStep(DT, physicsClientId=c)
        pb.setPhysicsEngineParameter(numSubSteps=0, physicsClientId=c)
        for k in [-1, *range(len(joints))]:  # nothing but rigid-body dynamics when stepping
            pb.changeDynamics(self.body, k, linearDamping=0.0, angularDamping=0.0,
                              jointDamping=0.0, maxJointVelocity=1e10, physicsClientId=c)
        self._restore_zeroed(links, inertials, said)
        pb.setJointMotorControlArray(self.body, self._joints, pb.VELOCITY_CONTROL,
                                     forces=[0.0] * self.n, physicsClientId=c)

    def _restore_zeroed(self, links: dict[str, int], inertials: dict, said: list[str]):
        """Bullet zeroes an inertia it finds non-physical (the triangle inequality; it warns
        "Bad inertia tensor properties"); where the file's is diagonal in its inertial frame,
        as the paper's link 4, write it back (``changeDynamics(localInertiaDiagonal)``)."""
        bad = [w.rsplit(":", 1)[-1].strip() for w in said if "Bad inertia tensor" in w]
        for link in dict.fromkeys(bad):
            I = inertials.get(link)
            if link in links and I is not None and not np.any(I - np.diag(np.diag(I))):
                pb.changeDynamics(self.body, links[link], localInertiaDiagonal=np.diag(I)
                                  .tolist(), physicsClientId=self.client)
                self.notes.append(f"{self.name}: Bullet zeroed the inertia of {link} (it "
                                  "violates the triangle inequality); the file's diagonal "
                                  "one is written back with changeDynamics")
            else:
                self.notes.append(f"{self.name}: Bullet zeroed the inertia of {link} (it "
                                  "violates the triangle inequality; changeDynamics writes "
                                  "back only a diagonal one, the file's is not): PyBullet's "
                                  "model is NOT the file's")

    def __del__(self):
        with contextlib.suppress(Exception):
            pb.disconnect(self.client)

    def _bullet(self, x) -> list[float]:
        out = np.empty(self.n)
        out[self._idx] = x
        return out.tolist()

    def _set(self, q, qd=None):
        q = self._bullet(q)
        qd = self._bullet(np.zeros(self.n) if qd is None else qd)
        for j, a, v in zip(self._joints, q, qd, strict=True):
            pb.resetJointState(self.body, j, a, v, physicsClientId=self.client)

    def inverse_dynamics(self, q, qd, qdd):
        q, qd, qdd = states_2d(q, qd, qdd, n=self.n)
        out = np.empty_like(q)
        for i in range(len(q)):
            tau = pb.calculateInverseDynamics(self.body, self._bullet(q[i]), self._bullet(qd[i]),
                                              self._bullet(qdd[i]), physicsClientId=self.client)
            out[i] = np.asarray(tau)[self._idx]
        return out

    def forward_dynamics(self, q, qd, tau):
        q, qd, tau = states_2d(q, qd, tau, n=self.n)
        c, out = self.client, np.empty_like(q)
        for i in range(len(q)):
            self._set(q[i], qd[i])
            pb.setJointMotorControlArray(self.body, self._joints, pb.TORQUE_CONTROL,
                                         forces=self._bullet(tau[i]), physicsClientId=c)
            pb.stepSimulation(physicsClientId=c)
            v = np.array([s[1] for s in pb.getJointStates(self.body, self._joints,
                                                          physicsClientId=c)])
            out[i] = (v[self._idx] - qd[i]) / DT
        return out

    def mass_matrix(self, q):
        (q,) = states_2d(q, n=self.n)
        out = np.empty((len(q), self.n, self.n))
        ix = np.ix_(self._idx, self._idx)
        for i in range(len(q)):
            M = np.asarray(pb.calculateMassMatrix(self.body, self._bullet(q[i]),
                                                  physicsClientId=self.client))
            out[i] = 0.5 * (M + M.T)[ix]
        return out

    def bias_forces(self, q, qd):
        q, qd = states_2d(q, qd, n=self.n)
        return self.inverse_dynamics(q, qd, np.zeros_like(q))

    def _tip_world(self):
        s = pb.getLinkState(self.body, self.tip, computeForwardKinematics=True,
                            physicsClientId=self.client)
        R = np.asarray(pb.getMatrixFromQuaternion(s[5])).reshape(3, 3)
        return R, np.asarray(s[4])

    def hand_pose(self, q):
        (q,) = states_2d(q, n=self.n)
        R = np.empty((len(q), 3, 3))
        p = np.empty((len(q), 3))
        for i in range(len(q)):
            self._set(q[i])
            R[i], p[i] = self._tip_world()
        return self.base.pose(R, p)

    def hand_jacobian(self, q):
        (q,) = states_2d(q, n=self.n)
        J = np.empty((len(q), 6, self.n))
        zero = [0.0] * self.n
        # the point is given in the link's own (URDF) frame, whatever the documentation says
        # of its centre-of-mass frame: its origin is the tool frame's
        local = [0.0, 0.0, 0.0]
        for i in range(len(q)):
            lin, ang = pb.calculateJacobian(self.body, self.tip, local, self._bullet(q[i]),
                                            zero, zero, physicsClientId=self.client)
            J[i, :3] = np.asarray(lin)[:, self._idx]
            J[i, 3:] = np.asarray(ang)[:, self._idx]
        return self.base.jacobian(J)

    def read_back(self, base_link: str | None, tip_link: str):
        """The multibody as Bullet holds it after ``loadURDF``, as the arm of the chain from
        ``base_link`` to ``tip_link`` (:mod:`zrp.validation.readback`), composed in double
        precision from its own data (``getLinkState`` reports poses in single precision):
        ``getJointInfo``'s parent index, joint type and axis, and joint frame in the parent's
        centre-of-mass frame (``parentFramePos``, ``parentFrameOrn``), ``getDynamicsInfo``'s
        mass, principal moments and inertial frame; the fixed base's link frame at the
        world's origin."""
        from .readback import frame, joint_of, tree_arm, world_inertial

        c, body = self.client, self.body

        def matrix(quat):
            return np.asarray(pb.getMatrixFromQuaternion(quat), float).reshape(3, 3)

        def inertial(k, R, x):  # (inertial, centre-of-mass frame) of link k at frame (R, x)
            info = pb.getDynamicsInfo(body, k, physicsClientId=c)
            Ri = matrix(info[4])
            com = np.asarray(info[3], float)
            return (world_inertial(info[0], com, Ri @ np.diag(info[2]) @ Ri.T, R, x),
                    (R @ Ri, x + R @ com))

        base = pb.getBodyInfo(body, physicsClientId=c)[0].decode()
        mass, com_frame = inertial(-1, np.eye(3), np.zeros(3))
        bodies = [TreeBody(base, -1, np.eye(4), f"PyBullet's base {base!r}", [], mass)]
        coms, tree = {-1: com_frame}, {-1: 0}
        kinds = {pb.JOINT_REVOLUTE: "revolute", pb.JOINT_PRISMATIC: "prismatic"}
        for k in range(pb.getNumJoints(body, physicsClientId=c)):
            info = pb.getJointInfo(body, k, physicsClientId=c)
            Rp, xp = coms[info[16]]
            # parentFramePos is the joint's pivot (the link frame's origin) in the parent's
            # centre-of-mass frame; parentFrameOrn the turn from the child's centre-of-mass frame
            # to the parent's (conjugated), whose inertial frame then gives the link frame
            Rc = Rp @ matrix(info[15]).T
            R = Rc @ matrix(pb.getDynamicsInfo(body, k, physicsClientId=c)[4]).T
            x = xp + Rp @ np.asarray(info[14], float)
            joints = []
            if info[2] in kinds:  # jointAxis: in the child's centre-of-mass frame
                joints = [joint_of(info[1].decode(), kinds[info[2]],
                                   Rc @ np.asarray(info[13], float), x, "PyBullet")]
            elif info[2] != pb.JOINT_FIXED:
                joints = [joint_of(info[1].decode(), "free", np.zeros(3), x, "PyBullet")]
            mass, coms[k] = inertial(k, R, x)
            tree[k] = len(bodies)
            name = info[12].decode()
            bodies.append(TreeBody(name, tree[info[16]], frame(R, x),
                                   f"PyBullet's link {name!r}", joints, mass))
        said = pb.getPhysicsEngineParameters(physicsClientId=c)
        gravity = [said[f"gravityAcceleration{x}"] for x in "XYZ"]
        return tree_arm(bodies, base=base_link, tip_body=tip_link, gravity=gravity,
                        name=self.model or "arm", source=f"{self.name}'s model")


def _for_bullet(text: str) -> tuple[str, dict]:
    """URDF text as Bullet must read it for rigid-body dynamics alone: an explicit zero
    inertial on links without one (Bullet gives them 1 kg), joint ``<dynamics>`` (damping,
    friction) removed, joint limits lifted (revolute
    joints as continuous, prismatic ranges emptied; Bullet enforces limits when stepping),
    effort and velocity limits raised. Also the file's inertia tensors (link -> 3 x 3 in the
    inertial frame)."""
    from lxml import etree

    root = etree.fromstring(text.encode())
    tensors = {}
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            inertial = etree.SubElement(link, "inertial")
            etree.SubElement(inertial, "mass", value="0")
            etree.SubElement(inertial, "inertia", ixx="0", iyy="0", izz="0", ixy="0", ixz="0",
                             iyz="0")
        el = inertial.find("inertia")
        if el is not None:
            v = {k: float(el.get(k, 0)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
            tensors[link.get("name")] = np.array([[v["ixx"], v["ixy"], v["ixz"]],
                                                  [v["ixy"], v["iyy"], v["iyz"]],
                                                  [v["ixz"], v["iyz"], v["izz"]]])
    for joint in root.findall("joint"):
        for el in joint.findall("dynamics"):  # damping and friction: changeDynamics leaves
            joint.remove(el)                  # the URDF's damping in when stepping
        kind = joint.get("type")
        limit = joint.find("limit")
        if kind == "revolute":
            joint.set("type", "continuous")
        if limit is not None and kind in ("revolute", "prismatic", "continuous"):
            limit.set("effort", "1e30")
            limit.set("velocity", "1e30")
            if kind == "prismatic":
                limit.set("lower", "1")
                limit.set("upper", "-1")
    return etree.tostring(root, encoding="unicode"), tensors


_NOTES = ("URDF_USE_INERTIA_FROM_FILE, fixed base; forward dynamics by one stepSimulation "
          f"(dt = {DT:g} s) with joint, linear and angular damping, joint limits, effort "
          "limits and the joint speed cap switched off (URDF <dynamics> removed); links "
          "without inertial given zero mass (Bullet's default is 1 kg)")


def from_arm(arm, *, name: str = "pybullet", model_name: str | None = None) -> PyBulletEngine:
    """PyBullet loading ``zrp.converters.to_urdf(arm)``; the tool frame is link ``arm.tip_link``."""
    from zrp.converters.urdf import to_urdf

    text = to_urdf(arm)
    return PyBulletEngine(
        text, urdf_root_and_joints(text)[1], tip_link=arm.tip_link, gravity=arm.to_si().gravity,
        source=f"{arm.name} (zrp.converters.to_urdf)", name=name,
        model_name=arm.name if model_name is None else model_name,
        notes=[f"{name}: the arm written as URDF by zrp.converters.to_urdf, loaded by "
               f"pybullet.loadURDF: {_NOTES}"])


def from_file(path: str | Path, *, joint_names, tip_link: str, base_link: str | None = None,
              gravity=None, name: str = "pybullet", model_name: str = "") -> PyBulletEngine:
    """PyBullet loading a user's URDF file with its own parser.

    Args:
        path: a ``.urdf`` file.
        joint_names: the chain's moving joints, base to tip; the others are made fixed.
        tip_link: the link whose frame is the tool frame.
        base_link: the link whose frame is zrp's base frame (default: the URDF root).
        gravity: base axes, SI; None: standard gravity along -z.
    """
    path = Path(path)
    text, changed = urdf_for_dynamics(path, movable=joint_names)
    root = urdf_root_and_joints(text)[0]
    notes = [f"{name}: {path.name} loaded by pybullet.loadURDF"
             + (f" ({changed})" if changed else "") + f": {_NOTES}"]
    base = BaseFrame()
    g = np.array([0.0, 0.0, -9.80665]) if gravity is None else np.asarray(gravity, float)
    engine = PyBulletEngine(text, joint_names, tip_link=tip_link, gravity=g, source=str(path),
                            name=name, model_name=model_name, notes=notes)
    if base_link is not None and base_link != root:
        links = {pb.getJointInfo(engine.body, j, physicsClientId=engine.client)[12].decode(): j
                 for j in range(pb.getNumJoints(engine.body, physicsClientId=engine.client))}
        if base_link not in links:
            raise ModelError(f"{path}: PyBullet's model has no link {base_link!r}")
        s = pb.getLinkState(engine.body, links[base_link], computeForwardKinematics=True,
                            physicsClientId=engine.client)
        R0 = np.asarray(pb.getMatrixFromQuaternion(s[5])).reshape(3, 3)
        engine.base = base = BaseFrame(R0, np.asarray(s[4]))
        pb.setGravity(*base.to_world(g), physicsClientId=engine.client)
    return engine
