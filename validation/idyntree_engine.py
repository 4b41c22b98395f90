"""iDynTree as an :class:`zrp.validation.engine.Engine` (``pip install 'zrp[idyntree]'``).

iDynTree reads URDF with its own parser (``ModelLoader``). Conventions converted here, each
stated in the engine's notes:

- the model is loaded reduced to the chain's joints (``loadReducedModelFromString``): the
  others are fixed at zero and their links lumped into the links they hang from, and the joint
  order is the arm's;
- iDynTree's models always float: the floating base is the chain's base link, held still at
  the world's origin (identity pose, zero velocity and acceleration), so that its world axes
  are zrp's base axes and gravity is given in them directly;
- velocities in ``MIXED_REPRESENTATION``: a frame's Jacobian rows are the velocity of its
  origin and its angular velocity, in world axes, zrp's rows; every quantity takes the joint
  block of the free-floating one (mass matrix, Jacobian) or the joint part (torques);
- forward dynamics is ``M^-1 (tau - h)`` from iDynTree's free-floating mass matrix and
  generalized bias forces (iDynTree has no forward dynamics of its own);
- iDynTree ignores URDF joint damping (nothing to switch off); visual, collision, mimic and
  transmission elements are dropped before parsing.

iDynTree is called once per state.
"""

from __future__ import annotations

from pathlib import Path

import idyntree.bindings as idt
import numpy as np
from zrp.converters.tree import TreeBody

from zrp.errors import ModelError

from .engine import captured_output, states_2d, urdf_for_dynamics, urdf_root_and_joints


def _version() -> str:
    from importlib import metadata

    return metadata.version("idyntree")


class IDynTreeEngine:
    """iDynTree's ``KinDynComputations`` on a model reduced to the arm's joints (SI).

    Args:
        text: URDF text.
        joint_names: the arm's joints, base to tip.
        base_link: the link held at the world's origin (zrp's base frame).
        tip_link: the frame whose pose is the tool frame.
        gravity: base axes, SI.
        base: pose of zrp's base frame in the URDF root's axes (for a tool frame in
            the root's axes; the identity when the base link is the root).
        name, model_name, notes: see :class:`zrp.validation.engine.Engine`.
    """

    def __init__(self, text: str, joint_names, *, base_link: str, tip_link: str, gravity,
                 source: str = "", name: str = "idyntree", model_name: str = "",
                 notes: list[str] | None = None):
        said: list[str] = []
        with captured_output(said, marker="[ERROR]"):  # iDynTree prints its errors
            loader = idt.ModelLoader()
            loaded = loader.loadReducedModelFromString(text, list(joint_names))
            if loaded:
                model = loader.model()
                self.kin = idt.KinDynComputations()
                self.kin.loadRobotModel(model)
                self.kin.setFrameVelocityRepresentation(idt.MIXED_REPRESENTATION)
                based = self.kin.setFloatingBase(base_link)
                self.tip = self.kin.getFrameIndex(tip_link)
        why = f" ({'; '.join(dict.fromkeys(said))})" if said else ""
        if not loaded:
            raise ModelError(f"{source}: iDynTree's URDF parser refuses it (reduced to the "
                             f"joints {', '.join(joint_names)}){why}")
        if not based:
            raise ModelError(f"{source}: iDynTree's model has no link {base_link!r}{why}")
        if self.tip < 0:
            raise ModelError(f"{source}: iDynTree's model has no frame {tip_link!r}{why}")
        self.name = name
        self.version = _version()
        self.model = model_name
        self.notes = list(notes or []) + [f"{name}: iDynTree said: {w}"
                                          for w in dict.fromkeys(said)]
        m = self.kin.model()
        self.n = m.getNrOfDOFs()
        if self.n != len(joint_names):
            raise ValueError(f"iDynTree's reduced model has {self.n} dofs, the arm "
                             f"{len(joint_names)} joints")
        self._idx = np.array([m.getJoint(m.getJointIndex(j)).getDOFsOffset()
                              for j in joint_names])
        self.gravity = np.asarray(gravity, dtype=float)
        self._world_H_base = idt.Transform.Identity()
        self._zero_twist = idt.Twist.Zero()
        self._zero_acc = idt.Vector6()
        self._zero_acc.zero()
        self._g = idt.Vector3.FromPython(self.gravity)
        self._M = idt.MatrixDynSize(6 + self.n, 6 + self.n)
        self._J = idt.MatrixDynSize(6, 6 + self.n)
        self._tau = idt.FreeFloatingGeneralizedTorques(m)
        self._ext = idt.LinkWrenches(m)
        self._ext.zero()

    def _dofs(self, x) -> np.ndarray:
        """Arm order -> iDynTree's dof order."""
        out = np.empty(self.n)
        out[self._idx] = x
        return out

    def _set(self, q, qd=None):
        s = idt.VectorDynSize.FromPython(self._dofs(q))
        ds = idt.VectorDynSize.FromPython(self._dofs(np.zeros(self.n) if qd is None else qd))
        self.kin.setRobotState(self._world_H_base, s, self._zero_twist, ds, self._g)

    def _joint_torques(self) -> np.ndarray:
        return self._tau.jointTorques().toNumPy()[self._idx]

    def inverse_dynamics(self, q, qd, qdd):
        q, qd, qdd = states_2d(q, qd, qdd, n=self.n)
        out = np.empty_like(q)
        for i in range(len(q)):
            self._set(q[i], qd[i])
            dds = idt.VectorDynSize.FromPython(self._dofs(qdd[i]))
            self.kin.inverseDynamics(self._zero_acc, dds, self._ext, self._tau)
            out[i] = self._joint_torques()
        return out

    def _mass(self) -> np.ndarray:
        self.kin.getFreeFloatingMassMatrix(self._M)
        M = self._M.toNumPy()[6:, 6:]
        return M[np.ix_(self._idx, self._idx)]

    def _bias(self) -> np.ndarray:
        self.kin.generalizedBiasForces(self._tau)
        return self._joint_torques()

    def forward_dynamics(self, q, qd, tau):
        q, qd, tau = states_2d(q, qd, tau, n=self.n)
        out = np.empty_like(q)
        for i in range(len(q)):
            self._set(q[i], qd[i])
            out[i] = np.linalg.solve(self._mass(), tau[i] - self._bias())
        return out

    def mass_matrix(self, q):
        (q,) = states_2d(q, n=self.n)
        out = np.empty((len(q), self.n, self.n))
        for i in range(len(q)):
            self._set(q[i])
            M = self._mass()
            out[i] = 0.5 * (M + M.T)  # symmetric to round-off; exactly, as the others
        return out

    def bias_forces(self, q, qd):
        q, qd = states_2d(q, qd, n=self.n)
        out = np.empty_like(q)
        for i in range(len(q)):
            self._set(q[i], qd[i])
            out[i] = self._bias()
        return out

    def hand_pose(self, q):
        (q,) = states_2d(q, n=self.n)
        R = np.empty((len(q), 3, 3))
        p = np.empty((len(q), 3))
        for i in range(len(q)):
            self._set(q[i])
            X = self.kin.getWorldTransform(self.tip)
            R[i] = X.getRotation().toNumPy()
            p[i] = X.getPosition().toNumPy()
        return R, p

    def hand_jacobian(self, q):
        (q,) = states_2d(q, n=self.n)
        J = np.empty((len(q), 6, self.n))
        for i in range(len(q)):
            self._set(q[i])
            self.kin.getFrameFreeFloatingJacobian(self.tip, self._J)
            J[i] = self._J.toNumPy()[:, 6:][:, self._idx]
        return J

    def read_back(self, base_link: str | None, tip_link: str):
        """The reduced model as iDynTree holds it, as the arm of the chain from ``base_link``
        to ``tip_link`` (:mod:`zrp.validation.readback`): its links from the floating base
        (held at the world's origin) along its joints, each link's world transform at the
        zero position (``getWorldTransform``), each joint's axis in its child link
        (``getAxis``), each link's ``SpatialInertia`` (mass, centre of mass, rotational
        inertia about it), the gravity given to ``setRobotState``."""
        from .readback import frame, joint_of, tree_arm, world_inertial

        m = self.kin.model()
        self._set(np.zeros(self.n))

        def pose(i):
            X = self.kin.getWorldTransform(i)
            return X.getRotation().toNumPy(), X.getPosition().toNumPy()

        # the base may be a frame of the reduced model (a link lumped into another): the root is
        # its link, placed and named as the base
        base = m.getFrameIndex(base_link) if base_link is not None else -1
        root = m.getFrameLink(base) if base >= 0 else m.getLinkIndex(self.kin.getFloatingBase())
        order, parent, joints = [root], {}, {}
        for link in order:  # breadth first from the floating base
            for j in range(m.getNrOfJoints()):
                J = m.getJoint(j)
                a, b = J.getFirstAttachedLink(), J.getSecondAttachedLink()
                child = b if a == link else a if b == link else None
                if child is None or child in parent or child == order[0]:
                    continue
                parent[child], R, x = link, *pose(child)
                order.append(child)
                moving = J.asRevoluteJoint() or J.asPrismaticJoint()
                if moving is not None and J.getNrOfDOFs() == 1:
                    axis = moving.getAxis(child)
                    kind = "revolute" if J.asRevoluteJoint() is not None else "prismatic"
                    joints[child] = [joint_of(m.getJointName(j), kind,
                                              R @ axis.getDirection().toNumPy(),
                                              x + R @ axis.getOrigin().toNumPy(), "iDynTree")]
        place = {link: k for k, link in enumerate(order)}
        bodies = []
        for link in order:
            R, x = pose(link)
            inertia = m.getLink(link).getInertia()
            name = m.getLinkName(link)
            if link == root and base >= 0:
                name, (Rb, xb) = base_link, pose(base)
            bodies.append(TreeBody(
                name, place.get(parent.get(link), -1), frame(Rb, xb) if link == root and
                base >= 0 else frame(R, x),
                f"iDynTree's link {m.getLinkName(link)!r}", joints.get(link, []),
                world_inertial(inertia.getMass(), inertia.getCenterOfMass().toNumPy(),
                               inertia.getRotationalInertiaWrtCenterOfMass().toNumPy(), R, x)))
        link = self.tip if self.tip < m.getNrOfLinks() else m.getFrameLink(self.tip)
        tip_frame = None if link == self.tip else frame(*pose(self.tip))
        return tree_arm(bodies, base=base_link, tip_body=m.getLinkName(link),
                        gravity=self.gravity, name=self.model or "arm",
                        source=f"{self.name}'s model", tip_frame=tip_frame,
                        tip_name=tip_link if tip_frame is not None else None)


_NOTES = ("reduced to the chain's joints (the others fixed at zero, their links lumped), "
          "floating base held still at the world's origin at the base link {base!r}, "
          "MIXED velocity representation; iDynTree ignores joint damping")


def from_arm(arm, *, name: str = "idyntree", model_name: str | None = None) -> IDynTreeEngine:
    """iDynTree parsing ``zrp.converters.to_urdf(arm)``; the tool frame is link ``arm.tip_link``."""
    from zrp.converters.urdf import to_urdf

    text = to_urdf(arm)
    base, joints = urdf_root_and_joints(text)
    return IDynTreeEngine(
        text, joints, base_link=base, tip_link=arm.tip_link, gravity=arm.to_si().gravity,
        source=f"{arm.name} (zrp.converters.to_urdf)", name=name,
        model_name=arm.name if model_name is None else model_name,
        notes=[f"{name}: the arm written as URDF by zrp.converters.to_urdf, parsed by iDynTree's "
               "URDF parser: " + _NOTES.format(base=base)])


def from_file(path: str | Path, *, joint_names, tip_link: str, base_link: str | None = None,
              gravity=None, name: str = "idyntree", model_name: str = "") -> IDynTreeEngine:
    """iDynTree parsing a user's URDF file with its own parser.

    Args:
        path: a ``.urdf`` file.
        joint_names: the chain's moving joints, base to tip; the others are fixed at zero.
        tip_link: the link whose frame is the tool frame.
        base_link: the link whose frame is zrp's base frame (default: the URDF root).
        gravity: base axes, SI; None: standard gravity along -z.
    """
    path = Path(path)
    text, changed = urdf_for_dynamics(path)
    if base_link is None:
        base_link = urdf_root_and_joints(text)[0]
    g = (0.0, 0.0, -9.80665) if gravity is None else gravity
    return IDynTreeEngine(
        text, joint_names, base_link=base_link, tip_link=tip_link, gravity=g,
        source=str(path), name=name, model_name=model_name,
        notes=[f"{name}: {path.name} parsed by iDynTree's URDF parser"
               + (f" ({changed})" if changed else "") + ": " + _NOTES.format(base=base_link)])
