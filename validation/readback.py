"""Each engine's model read back: the model as its library holds it after parsing, as a zrp.Arm.

An engine that disagrees with the description of its arm has either read a different model
or computes the same model differently. The first is answered exactly by reading the model
back out of the library's own data structures (Pinocchio's ``jointPlacements`` and
``inertias``, MuJoCo's ``body_pos``/``body_quat``/``body_ipos``/``body_inertia``/``jnt_axis``,
Drake's ``MultibodyPlant``, iDynTree's ``Model``, PyBullet's ``getJointInfo`` and
``getDynamicsInfo``): every adapter's ``read_back(base_link, tip_link)`` describes its
library's bodies as :class:`zrp.converters.tree.TreeBody` (parent, joints with type, axis and
anchor, pose and mass properties at the zero position, all in world coordinates) and
:func:`tree_arm` turns them into the arm of the same chain by the very rules zrp's importers
use (:func:`zrp.converters.tree.arm_from_tree`: fixed bodies folded, branches locked and lumped,
everything in the base body's frame). ``zrp diff`` of that arm against the description
(:func:`zrp.diff.diff_arms`) then gives exact values where torques could only give fits.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from zrp.converters.tree import Inertial, TreeBody, TreeJoint, arm_from_tree, combine, rigid

from zrp.arm import Arm


@dataclass
class ReadBack:
    """An engine's model of a chain as its library holds it.

    Attributes:
        arm: the chain as a zrp.Arm (SI, the base body's axes).
        bodies: the library's bodies at the zero position (world coordinates), by the names
            the library gives them, for naming where a difference comes from.
    """

    arm: Arm
    bodies: list[TreeBody]

    def body(self, name: str) -> TreeBody | None:
        return next((b for b in self.bodies if b.name == name), None)


def world_inertial(mass: float, com, inertia, R, p) -> Inertial:
    """A body's mass properties given in a frame (mass centre ``com``, inertia about it, both in
    the frame's axes) whose world pose is ``(R, p)``: in world coordinates."""
    R = np.asarray(R, float)
    return Inertial(float(mass), np.asarray(p, float) + R @ np.asarray(com, float),
                    R @ np.asarray(inertia, float) @ R.T)


def combined(parts: list[Inertial]) -> Inertial | None:
    """Several rigidly joined parts as one :class:`Inertial` (None: no parts)."""
    if not parts:
        return None
    mass, com, inertia = combine(parts)
    return Inertial(mass, parts[0].com if com is None else com, inertia)


def joint_of(name: str, kind: str, axis, anchor, library: str) -> TreeJoint:
    """A library's joint (world axis and anchor at the zero position) as a tree joint."""
    axis = np.asarray(axis, float)
    norm = np.linalg.norm(axis)
    return TreeJoint(name=name, kind=kind, axis=axis / norm if norm > 0 else axis,
                     anchor=np.asarray(anchor, float), element=f"{library}'s joint {name!r}")


def frame(R, p) -> np.ndarray:
    return rigid(np.asarray(R, float), np.asarray(p, float))


def tree_arm(bodies: list[TreeBody], *, base: str | None, tip_body: str, gravity, name: str,
             source: str, tip_frame: np.ndarray | None = None,
             tip_name: str | None = None) -> ReadBack:
    """The chain from ``base`` to ``tip_body`` of a library's bodies (world coordinates at the
    zero position, ``bodies[0]`` the root), by :func:`zrp.converters.tree.arm_from_tree`.

    Args:
        base: the base body's name (None: the root).
        tip_body: the body carrying the tool frame.
        gravity: world axes, SI.
        tip_frame, tip_name: the tool frame's world pose and name where it is not the tip
            body's own frame (an MJCF site, an operational frame).

    Raises:
        ModelError: the library's model has no such chain (as the importers raise it).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a library's own model: its defects are the point
        arm, _ = arm_from_tree(bodies, base=base, tip=tip_body, name=name,
                               gravity=np.asarray(gravity, float), source=source,
                               kind="body", tip_frame=tip_frame, tip_name=tip_name)
    return ReadBack(arm, bodies)


def read_back(engine, base_link: str | None, tip_link: str) -> ReadBack | None:
    """``engine``'s model of the chain from ``base_link`` to ``tip_link``, or None when the
    engine cannot be read back (it has no ``read_back``)."""
    method = getattr(engine, "read_back", None)
    return None if method is None else method(base_link, tip_link)
