"""A URDF or MJCF model as a tree of rigid bodies at its zero position, and the serial chain in it.

Both importers (:mod:`zrp.converters.urdf`, :mod:`zrp.converters.mjcf`) first describe the
model as a list of :class:`TreeBody`, every quantity already in the model's world (root)
coordinates at the zero position; :func:`arm_from_tree` then does what the two formats have in
common:

1. the chain is the path from the base body to the tip body (the tip must hang below the base);
2. every moving joint on the path becomes a ZRP joint k, its anchor the joint centre, its axis
   u_0k; a body with several joints (MJCF) is a chain whose links between the joints are
   massless, which is exactly how MuJoCo applies a body's joints, one after the other;
3. the link that joint k moves (ZRP link k+1) is the body the joint leads to, plus every body
   fixed to it further down the path (fixed joints are folded), plus every branch that hangs off
   those bodies (grippers, sensors, mimic fingers), its joints locked at their zero position;
   masses, mass centres and inertias combine exactly (parallel axis theorem);
4. whatever hangs off the base, or off bodies fixed to it before the first moving joint, belongs
   to the fixed base and is ignored;
   a body without mass data (a URDF link without ``<inertial>``, which URDF allows) is
   massless; a defect in an element the chain does not use (a locked branch's ``<mimic>`` of
   a joint the file lacks, a body off the chain) is a :class:`ConversionWarning`, not a refusal;
5. everything is expressed in the base body's frame: the ZRP base frame is the base link's frame;
   the hand frame (point h, u_0a = z axis, u_0t = x axis) is the tip's frame.

The chain found is reported as a :class:`Chain` (base, tip, joints, the model links lumped into
each ZRP link, the locked joints), returned by :func:`zrp.converters.chain`.

The whole tree is a :class:`zrp.Robot` (:func:`robot_from_tree`, by the same rules: fixed
bodies folded into the link carrying them, a body with several joints made massless links
between them). :meth:`zrp.Robot.chain` goes back through :func:`robot_bodies` and
:func:`arm_from_tree`, so that a chain of the robot is the chain of the file, and the chain
rules are written once, here.
"""

from __future__ import annotations

import sys
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from zrp.arm import PASSIVE, Arm
from zrp.errors import ModelError, NonPhysicalInertiaWarning
from zrp.robot import GEOM_ROLES, Frame, Geom, Mimic, Robot
from zrp.rotation import rpy_matrix  # noqa: F401  (the converters' name for it)
from zrp.units import SI, Units

#: written for a joint limit that is not known where a format needs a number (URDF prismatic
#: joints must have ``<limit lower upper>``): the largest double, as Pinocchio uses for
#: unbounded joints
UNLIMITED = sys.float_info.max
#: a limit at least this large in magnitude is read back as unknown (+-inf)
UNLIMITED_READ = 1e300

#: joint kinds a ZRP chain can hold (also when locked in a branch)
MOVING_KINDS = ("revolute", "prismatic")


class ConversionWarning(UserWarning):
    """Something in a URDF or MJCF file that the ZRP description cannot hold and was dropped
    (MJCF springs, gravity compensation), or a defect in a part of the file that the chain
    does not use."""


@dataclass
class Inertial:
    """A rigid body's mass properties in world coordinates at the zero position."""

    mass: float
    com: np.ndarray  # (3,) mass centre
    inertia: np.ndarray  # (3, 3) about the mass centre, world axes


@dataclass
class TreeJoint:
    """One joint between a body and its parent, in world coordinates at the zero position."""

    name: str
    kind: str  # "revolute", "prismatic"; refused: "floating", "planar", "ball", "free"
    axis: np.ndarray  # (3,) unit vector
    anchor: np.ndarray  # (3,) a point on the axis: the ZRP joint centre
    element: str  # how messages name it: "joint 'elbow' (line 12)"
    limits: tuple[float, float] = (-np.inf, np.inf)
    mimic: str | None = None  # name of the joint it mimics (URDF <mimic>)
    mimic_multiplier: float = 1.0  # q = multiplier * q_mimicked + offset
    mimic_offset: float = 0.0
    distal: bool = False  # prismatic collar on the moved link (zrp's own extension element)
    defect: str | None = None  # what is wrong with it: refused on the chain, a warning off it
    # the passive terms (zrp.Arm's armature, damping, friction), SI, as the file gives them
    armature: float = 0.0
    damping: float = 0.0
    friction: float = 0.0


@dataclass
class TreeBody:
    """A URDF link or MJCF body: its frame and mass at the zero position, its parent joints."""

    name: str
    parent: int  # index of the parent body, -1 for the root
    frame: np.ndarray  # (4, 4) pose in world coordinates
    element: str  # how messages name it: "link 'forearm' (line 30)"
    joints: list[TreeJoint] = field(default_factory=list)  # parent -> body, in order; [] = fixed
    inertial: Inertial | None = None  # None: the file gives no mass properties (massless)
    defect: str | None = None  # what is wrong with its mass data: refused when the chain uses
    # it, a warning otherwise
    geoms: list[Geom] = field(default_factory=list)  # its shapes, poses in world coordinates


@dataclass(frozen=True)
class Chain:
    """The serial chain an importer found in a model.

    Attributes:
        base: the link (body) whose frame is the ZRP base frame.
        tip: the link (body, or MJCF site) whose frame is the hand frame.
        joints: the chain's moving joints, base to tip (the arm's joint names).
        links: for each joint, the model links lumped into the ZRP link it moves.
        locked: joints of branches, locked at their zero position.
        ignored: links fixed to the base (or hanging off it), which belong to the fixed base.
        source: the file (or "<string>").
        notes: anything else the importer did (e.g. an inertia read back exactly).
    """

    base: str
    tip: str
    joints: tuple[str, ...]
    links: tuple[tuple[str, ...], ...]
    locked: tuple[str, ...]
    ignored: tuple[str, ...]
    source: str
    notes: tuple[str, ...] = ()


# -- rotations ------------------------------------------------------------------------------


def matrix_rpy(R: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw of a rotation matrix, the inverse of :func:`rpy_matrix` to round-off.

    Yaw first, from the first column; then M = Rz(yaw)^T R = Ry(pitch) Rx(roll) gives pitch
    from M's first column and roll from its second row. Near gimbal lock (pitch = +-pi/2) yaw
    is ill-defined, but roll is computed for the yaw chosen, so R is still reproduced.
    """
    R = np.asarray(R, dtype=float)
    yaw = float(np.arctan2(R[1, 0], R[0, 0])) if np.hypot(R[1, 0], R[0, 0]) > 0 else 0.0
    cy, sy = np.cos(yaw), np.sin(yaw)
    M = np.array([[cy, sy, 0.0], [-sy, cy, 0.0], [0.0, 0.0, 1.0]]) @ R
    pitch = np.arctan2(-M[2, 0], M[0, 0])
    roll = np.arctan2(-M[1, 2], M[1, 1])
    return np.array([roll, pitch, yaw])


def principal_axes(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments (ascending) and a proper rotation whose columns are the axes."""
    moments, axes = np.linalg.eigh(0.5 * (inertia + inertia.T))
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    return moments, axes


def rigid(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """4x4 homogeneous transform from a rotation and a translation."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


# -- combining rigid bodies -----------------------------------------------------------------


def combine(parts: list[Inertial]) -> tuple[float, np.ndarray | None, np.ndarray]:
    """Total mass, mass centre and inertia about it of rigidly joined bodies (world axes).

    Parallel axis theorem: I_G = sum_i [I_i + m_i (|r_i|^2 E - r_i r_i^T)], r_i = G_i - G.
    Massless parts add their (rotational) inertia only; with no mass at all the mass centre is
    undefined (None).
    """
    mass = float(sum(p.mass for p in parts))
    inertia = np.zeros((3, 3))
    massive = [p for p in parts if p.mass > 0]
    if len(massive) == 1:  # no arithmetic, so that a lone body comes back bit for bit
        com = massive[0].com.copy()
    elif massive:
        com = sum(p.mass * p.com for p in massive) / mass
    else:
        com = None
    for p in parts:
        inertia = inertia + p.inertia
        if p.mass > 0 and len(massive) > 1:
            r = p.com - com
            inertia = inertia + p.mass * (r @ r * np.eye(3) - np.outer(r, r))
    return mass, com, 0.5 * (inertia + inertia.T)


# -- the chain ------------------------------------------------------------------------------


def _children(bodies: list[TreeBody]) -> list[list[int]]:
    out: list[list[int]] = [[] for _ in bodies]
    for i, b in enumerate(bodies):
        if b.parent >= 0:
            out[b.parent].append(i)
    return out


def _subtree(i: int, children: list[list[int]]) -> list[int]:
    out, stack = [], [i]
    while stack:
        k = stack.pop()
        out.append(k)
        stack.extend(reversed(children[k]))
    return out


def _plural(kind: str) -> str:
    return "bodies" if kind == "body" else f"{kind}s"


#: how messages name the chain's ends: the command line's options (the Python API's
#: ``base_link``/``tip_link`` and MJCF's ``base_body``/``tip_body`` are the same two ends)
_BASE, _TIP = "--base-link", "--tip-link"


def _chain_text(source: str, base: str, tip: str) -> str:
    """``"go2.xml::base..FL_calf"``: a chain in the command line's ``PATH::BASE..TIP`` form."""
    from zrp.formats import CHAIN_SEPARATOR

    path = "PATH" if source.startswith("<") else source
    return f"{path}{CHAIN_SEPARATOR}{base}..{tip}"


def _below_fixed_base(bodies: list[TreeBody], path: list[int]) -> int:
    """The body a serial chain along ``path`` (body indices, base first) can start at: the
    one below its last joint that zrp cannot hold (a free, floating, ball or planar joint:
    the trunk of a legged robot), or the path's first body."""
    start = path[0]
    for i in path[1:]:
        if any(jt.kind not in MOVING_KINDS for jt in bodies[i].joints):
            start = i
    return start


def _find(bodies: list[TreeBody], name: str, what: str, source: str, kind: str) -> int:
    for i, b in enumerate(bodies):
        if b.name == name:
            return i
    names = ", ".join(repr(b.name) for b in bodies)
    raise ModelError(f"{source}: {what}: no {kind} named {name!r}; {_plural(kind)}: {names}")


@dataclass
class _Link:
    """A ZRP link being assembled: the joint that moves it and the bodies lumped into it."""

    joint: TreeJoint
    owner: TreeBody  # the body the joint leads to
    bodies: list[str] = field(default_factory=list)
    parts: list[Inertial] = field(default_factory=list)
    intermediate: bool = False  # massless link between two joints of one MJCF body


def find_chain(
    bodies: list[TreeBody],
    *,
    base: str | None,
    tip: str | None,
    source: str,
    kind: str = "link",
    tip_frame: np.ndarray | None = None,
    tip_name: str | None = None,
) -> tuple[Chain, list[_Link], int, np.ndarray]:
    """Walk from the base to the tip (see the module docstring).

    Args:
        bodies: the tree, bodies[0] its root.
        base, tip: names of the base and tip bodies (None: the root, the only leaf).
        kind: "link" (URDF) or "body" (MJCF), for messages.
        tip_frame: world pose of the hand frame when it is not the tip body's frame (a site).
        tip_name: how the chain names the tip when it is not the body (the site's name).

    Returns:
        (chain, links, base index, world pose of the hand frame).
    """
    children = _children(bodies)
    base_i = 0 if base is None else _find(bodies, base, _BASE, source, kind)
    below = _subtree(base_i, children)

    def path_to(i: int) -> list[int]:
        out = [i]
        while out[-1] != base_i and out[-1] >= 0:
            out.append(bodies[out[-1]].parent)
        return out[::-1]

    if tip is None:
        leaves = [k for k in below if not children[k]]
        if len(leaves) != 1:
            names = ", ".join(repr(bodies[k].name) for k in leaves)
            first = bodies[_below_fixed_base(bodies, path_to(leaves[0]))].name
            raise ModelError(
                f"{source}: ambiguous tip: the {_plural(kind)} below {bodies[base_i].name!r} "
                f"end in several leaves ({names}); choose one with {_TIP} NAME or "
                f"PATH::BASE..TIP, e.g. {_chain_text(source, first, bodies[leaves[0]].name)}"
            )
        tip_i = leaves[0]
    else:
        tip_i = _find(bodies, tip, _TIP, source, kind)
    path = path_to(tip_i)
    if path[0] != base_i:
        raise ModelError(
            f"{source}: {_TIP} {bodies[tip_i].name!r} does not hang below {_BASE} "
            f"{bodies[base_i].name!r}"
        )
    on_path = set(path)

    links: list[_Link] = []
    locked: list[str] = []
    ignored: list[str] = []
    lumped: set[int] = set()  # bodies whose mass the arm uses
    current: _Link | None = None
    for i in path[1:]:
        body = bodies[i]
        for jt in body.joints:
            if jt.defect is not None:
                raise ModelError(f"{source}: {jt.defect}")
            if jt.kind not in MOVING_KINDS:
                start = bodies[_below_fixed_base(bodies, path)].name
                raise ModelError(
                    f"{source}: {jt.element}: a {jt.kind} joint on the chain; zrp describes "
                    f"serial chains of revolute and prismatic joints from a fixed base: start "
                    f"the chain below it, e.g. "
                    f"{_chain_text(source, start, tip_name or bodies[tip_i].name)}"
                )
            if jt.mimic is not None:
                raise ModelError(
                    f"{source}: {jt.element}: mimics joint {jt.mimic!r} but lies on the chain; "
                    f"the joints of a ZRP arm are independent"
                )
        for jt in body.joints[:-1]:
            links.append(_Link(jt, body, intermediate=True))
        if body.joints:
            current = _Link(body.joints[-1], body)
            links.append(current)
        group = [i] + [k for c in children[i] if c not in on_path for k in _subtree(c, children)]
        if current is None:
            ignored.extend(bodies[k].name for k in group)
            continue
        for k in group:
            if bodies[k].defect is not None:
                raise ModelError(f"{source}: {bodies[k].defect}")
            if k != i:
                for jt in bodies[k].joints:
                    if jt.kind not in MOVING_KINDS:
                        raise ModelError(
                            f"{source}: {jt.element}: a {jt.kind} joint in a branch of the "
                            f"chain cannot be locked; remove it or choose another tip"
                        )
                    locked.append(jt.name)
            lumped.add(k)
            current.bodies.append(bodies[k].name)
            if bodies[k].inertial is not None:
                current.parts.append(bodies[k].inertial)
    if not links:
        raise ModelError(
            f"{source}: no moving joint between {_BASE} {bodies[base_i].name!r} and "
            f"{_TIP} {bodies[tip_i].name!r}"
        )
    for k in children[base_i]:
        if k not in on_path:
            ignored.extend(bodies[x].name for x in _subtree(k, children))
    # Defects the chain does not use (a locked branch's joint, a body off the chain): the
    # import is exact without them, so they are said, not refused.
    chain_joints = {id(jt) for i in path[1:] for jt in bodies[i].joints}
    unused = [b.defect for k, b in enumerate(bodies) if b.defect and k not in lumped]
    unused += [jt.defect for b in bodies for jt in b.joints
               if jt.defect and id(jt) not in chain_joints]
    if unused:
        warnings.warn(f"{source}: not used by the chain {bodies[base_i].name} -> "
                      f"{tip_name or bodies[tip_i].name}, so not refused: " + "; ".join(unused),
                      ConversionWarning, stacklevel=4)
    massless = [lk.owner.name for lk in links if not lk.intermediate and not lk.parts]
    notes = []
    if massless:  # URDF allows links without <inertial> (virtual links between joints)
        notes.append(f"no mass data (no <inertial>), read as massless: {', '.join(massless)}")
    frame = bodies[tip_i].frame if tip_frame is None else tip_frame
    chain = Chain(
        base=bodies[base_i].name,
        tip=tip_name or bodies[tip_i].name,
        joints=tuple(lk.joint.name for lk in links),
        links=tuple(tuple(lk.bodies) for lk in links),
        locked=tuple(locked),
        ignored=tuple(ignored),
        source=source,
        notes=tuple(notes),
    )
    return chain, links, base_i, frame


def arm_from_tree(
    bodies: list[TreeBody],
    *,
    base: str | None,
    tip: str | None,
    name: str,
    gravity: np.ndarray,
    source: str,
    kind: str = "link",
    tip_frame: np.ndarray | None = None,
    tip_name: str | None = None,
    notes: tuple[str, ...] = (),
    units: Units = SI,
) -> tuple[Arm, Chain]:
    """The ZRP arm (SI) of the chain from ``base`` to ``tip`` (see the module docstring).

    Args:
        bodies: the tree (world coordinates at the zero position), bodies[0] its root.
        base, tip: body names, or None for the root and the only leaf.
        name: the arm's name.
        gravity: acceleration of gravity in world axes, m/s^2.
        source: file name for messages.
        kind: "link" or "body", for messages.
        tip_frame, tip_name: the hand frame and its name when it is not the tip body's (a site).
        notes: passed on to the chain record.
        units: the units the tree's numbers are in (a file's: SI; a :class:`zrp.Robot`'s own).

    Raises:
        ModelError: naming the element (see :func:`find_chain`).
    """
    chain, links, base_i, hand = find_chain(
        bodies, base=base, tip=tip, source=source, kind=kind, tip_frame=tip_frame,
        tip_name=tip_name,
    )
    # ZRP base frame = the base body's frame: x_base = R_b^T (x_world - t_b)
    R_b = bodies[base_i].frame[:3, :3]
    t_b = bodies[base_i].frame[:3, 3]

    def point(x):
        return R_b.T @ (x - t_b)

    n = len(links)
    centres = np.array([point(lk.joint.anchor) for lk in links])
    axes = np.array([R_b.T @ lk.joint.axis for lk in links])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    mass = np.zeros(n)
    inertia = np.zeros((n, 3, 3))
    G = centres.copy()  # massless links: mass centre at the joint centre
    for j, lk in enumerate(links):
        if not lk.parts:
            continue
        m, com, I = combine(lk.parts)
        mass[j] = m
        inertia[j] = R_b.T @ I @ R_b
        if com is None:  # massless: keep where the file put it, if anywhere
            com = lk.parts[0].com
        G[j] = point(com)
    h = point(hand[:3, 3])
    R_h = R_b.T @ hand[:3, :3]
    next_centres = np.vstack([centres[1:], h[None]])
    arm = Arm(
        axes=axes,
        c=G - centres,
        d=next_centres - G,
        mass=mass,
        inertia=0.5 * (inertia + inertia.transpose(0, 2, 1)),
        prismatic=np.array([lk.joint.kind == "prismatic" for lk in links]),
        distal=np.array([lk.joint.kind == "prismatic" and lk.joint.distal for lk in links]),
        limits=np.array([lk.joint.limits for lk in links], dtype=float),
        joint_names=tuple(lk.joint.name for lk in links),
        link_names=tuple(f"{lk.owner.name}_{lk.joint.name}" if lk.intermediate else lk.owner.name
                         for lk in links),
        base_link=chain.base,
        tip_link=chain.tip,
        name=name,
        origin=centres[0],
        gravity=R_b.T @ np.asarray(gravity, dtype=float),
        hand_axial=R_h[:, 2] / np.linalg.norm(R_h[:, 2]),
        hand_transverse=R_h[:, 0] / np.linalg.norm(R_h[:, 0]),
        units=units,
        source=source,
        **{f: np.array([getattr(lk.joint, f) for lk in links]) for f in PASSIVE},
    )
    for msg in arm.triangle_violations():
        warnings.warn(msg, NonPhysicalInertiaWarning, stacklevel=4)
    if notes:
        chain = replace(chain, notes=chain.notes + tuple(notes))
    return arm, chain


# -- the whole tree -------------------------------------------------------------------------

#: joint kinds a :class:`zrp.Robot` cannot hold yet (the one place they are refused)
_NOT_YET = {"ball": "ball joints", "planar": "planar joints"}
#: the 6-DoF joints: a floating base when the root's, refused anywhere else
FREE_KINDS = ("free", "floating")


def _check_kind(jt: TreeJoint, source: str) -> None:
    """A joint of the tree must be one a :class:`zrp.Robot` holds (revolute or prismatic; a
    free joint only as the floating base, which :func:`robot_from_tree` takes first)."""
    if jt.kind in _NOT_YET:
        raise ModelError(f"{source}: {jt.element}: a {jt.kind} joint; {_NOT_YET[jt.kind]} are "
                         f"not supported yet")
    if jt.kind in FREE_KINDS:
        raise ModelError(f"{source}: {jt.element}: a {jt.kind} joint below the root; a floating "
                         f"base is the free joint of the one body hanging from the world (or a "
                         f"URDF's root link, with floating_base=True)")
    if jt.kind not in MOVING_KINDS:
        raise ModelError(f"{source}: {jt.element}: unknown joint kind {jt.kind!r}")


def _free_base(bodies: list[TreeBody], children: list[list[int]], source: str) -> int | None:
    """The body carrying the file's floating base: the root's child whose only joint is free
    (MJCF ``<freejoint>``, a URDF ``floating`` joint from a world link), or None."""
    free = [c for c in children[0] if any(jt.kind in FREE_KINDS for jt in bodies[c].joints)]
    if not free:
        return None
    c = free[0]
    jt = next(jt for jt in bodies[c].joints if jt.kind in FREE_KINDS)
    if len(free) > 1:
        raise ModelError(f"{source}: {jt.element}: several bodies with a free joint hang from "
                         f"the root ({', '.join(repr(bodies[k].name) for k in free)}); zrp "
                         f"describes one robot with one floating base")
    if len(bodies[c].joints) > 1:
        raise ModelError(f"{source}: {jt.element}: body {bodies[c].name!r} has other joints "
                         f"beside its free joint; a floating base is one free joint")
    for k in children[0]:
        for i in _subtree(k, children) if k != c else ():
            for other in bodies[i].joints:
                raise ModelError(f"{source}: {other.element}: moves a body beside the floating "
                                 f"base {bodies[c].name!r}; zrp describes one robot, every "
                                 f"joint below its base")
    return c


def is_serial(bodies: list[TreeBody]) -> bool:
    """Whether the tree is one serial chain on a fixed base: every body has at most one child
    and no joint is free (what :func:`zrp.load` returns as an :class:`Arm`)."""
    return all(len(c) <= 1 for c in _children(bodies)) and not any(
        jt.kind in FREE_KINDS for b in bodies for jt in b.joints)


def robot_from_tree(
    bodies: list[TreeBody],
    *,
    name: str,
    gravity: np.ndarray,
    source: str,
    kind: str = "link",
    floating_base: bool = False,
    base: str | None = None,
    sites: tuple[tuple[str, int, np.ndarray], ...] = (),
    notes: tuple[str, ...] = (),
) -> tuple[Robot, tuple[str, ...]]:
    """The whole tree as a :class:`zrp.Robot` (SI), and notes on what was done.

    The rules (see :mod:`zrp.robot` for the description):

    - the base link is the root body (``base``: a body everything outside whose subtree is
      fixed to, MJCF's one body fixed at the world's origin); when a body hanging from the root
      carries a free joint (MJCF ``<freejoint>``), that body is the base and it floats, and
      bodies fixed to the world beside it are left out (a note says which); a URDF's root
      floats with ``floating_base``. Coordinates are the base body's frame at the zero
      position; for a file's floating base, gravity is in the file's world axes (the world in
      which MuJoCo's ``qpos`` gives the free joint's pose);
    - joints depth-first in the file's order, within a body in its order: MuJoCo's dof order
      (for a URDF, also MuJoCo's; Pinocchio orders a link's children by joint name);
    - a joint's parent is the joint moving the nearest ancestor body that moves; a body with
      several joints is massless links ``f"{body}_{joint}"`` between them, its last joint moving
      the body itself (as :func:`arm_from_tree` does);
    - a body without joints is folded into the link carrying it, masses combined exactly, and
      keeps its name as a :class:`zrp.robot.Frame` at its frame; a moving link whose body frame
      is not at its joint centre in base axes has a Frame of its own name, so that
      :meth:`zrp.Robot.chain` gives back exactly what :func:`arm_from_tree` gives from the file;
      ``sites`` (name, body index, world pose) are Frames too, unless a body has the name;
    - ball and planar joints, and free joints anywhere but at the base, are refused
      (:func:`_check_kind`); mimic joints are independent joints (a note says so); a defect in
      any element is refused (the robot uses every element), but a ``<mimic>`` of a joint the
      file lacks, which is dropped, is a :class:`ConversionWarning`.

    Args:
        bodies: the tree (world coordinates at the zero position), bodies[0] its root.
        name, gravity, source, kind: as for :func:`arm_from_tree`.
        floating_base: give the base a free joint (a URDF's root; a file's own free joint
            floats anyway).
        base: the base body when it is not the root (see above).
        sites: further named frames.
        notes: passed on (the reader's own, e.g. an inertia read back exactly).

    Raises:
        ModelError: naming the element.
    """
    children = _children(bodies)
    free = _free_base(bodies, children, source)
    notes = list(notes)
    if free is not None:
        base_i, floating = free, True
        outside = [bodies[k].name for k in range(len(bodies)) if k not in
                   set(_subtree(free, children))]
        if len(outside) > 1 or bodies[0].inertial is not None and bodies[0].inertial.mass > 0:
            notes.append(f"fixed to the world, not part of the floating robot, left out: "
                         f"{', '.join(outside)}")
    else:
        base_i = 0 if base is None else _find(bodies, base, f"base_{kind}", source, kind)
        floating = floating_base
    below = _subtree(base_i, children)
    R_b, t_b = bodies[base_i].frame[:3, :3], bodies[base_i].frame[:3, 3]

    def point(x):
        return R_b.T @ (x - t_b)

    def pose(T):
        return R_b.T @ T[:3, :3], point(T[:3, 3])

    names = {jt.name for b in bodies for jt in b.joints}
    for i in below[1:]:
        for jt in bodies[i].joints:
            _check_kind(jt, source)
    dropped = []  # defects of elements the robot does not use: said, not refused
    for i in below:
        b = bodies[i]
        if b.defect is not None:
            raise ModelError(f"{source}: {b.defect}")
        for jt in b.joints:
            if jt.defect is None:
                continue
            if jt.mimic is not None and jt.mimic not in names:
                dropped.append(jt.defect)
            else:
                raise ModelError(f"{source}: {jt.defect}")
    if dropped:
        warnings.warn(f"{source}: dropped, as the robot's joints are independent: "
                      + "; ".join(dropped), ConversionWarning, stacklevel=3)

    base_name = bodies[base_i].name
    link_of = {base_i: -1}  # body -> index of the link carrying it (-1: the base link)
    joints: list[tuple[TreeJoint, int, TreeBody, bool]] = []  # joint, parent, owner, intermediate
    parts: list[list[Inertial]] = []
    base_parts: list[Inertial] = []
    for i in below:
        b = bodies[i]
        carrier = -1 if i == base_i else link_of[b.parent]
        for k, jt in enumerate(b.joints if i != base_i else ()):
            joints.append((jt, carrier, b, k < len(b.joints) - 1))
            parts.append([])
            carrier = len(joints) - 1
        link_of[i] = carrier
        if b.inertial is not None:
            (base_parts if carrier < 0 else parts[carrier]).append(b.inertial)
    frames: list[Frame] = []
    if free is None:  # the rest is fixed to a base below the root (MJCF: the world)
        for i in range(len(bodies)):
            if i in link_of:
                continue
            for jt in bodies[i].joints:
                raise ModelError(f"{source}: {jt.element}: above the base {kind} {base_name!r}")
            R, p = pose(bodies[i].frame)
            frames.append(Frame(bodies[i].name, base_name, p, R))
            link_of[i] = -1
            if bodies[i].inertial is not None:
                base_parts.append(bodies[i].inertial)
    link_names = [f"{b.name}_{jt.name}" if mid else b.name for jt, _, b, mid in joints]
    n = len(joints)
    centres = np.array([point(jt.anchor) for jt, *_ in joints]).reshape(n, 3)
    axes = np.array([R_b.T @ jt.axis for jt, *_ in joints]).reshape(n, 3)
    if n:
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    mass, com, inertia = np.zeros(n), centres.copy(), np.zeros((n, 3, 3))

    def lumped(group: list[Inertial]):
        m, G, I = combine(group)
        if G is None:  # massless: keep where the file put it, as arm_from_tree does
            G = group[0].com
        I = R_b.T @ I @ R_b
        return m, point(G), 0.5 * (I + I.T)

    for j, group in enumerate(parts):
        if group:
            mass[j], com[j], inertia[j] = lumped(group)
    base_mass, base_com, base_inertia = (lumped(base_parts) if base_parts else
                                         (0.0, np.zeros(3), np.zeros((3, 3))))
    eye = np.eye(3)
    for i in below[1:]:
        b = bodies[i]
        R, p = pose(b.frame)
        carrier = link_of[i]
        if not b.joints:
            frames.append(Frame(b.name, link_names[carrier] if carrier >= 0 else base_name, p, R))
        elif not (np.array_equal(R, eye) and np.array_equal(p, centres[carrier])):
            frames.append(Frame(b.name, b.name, p, R))  # the link's own frame
    taken = {base_name, *link_names, *(f.name for f in frames)}
    for site, i, T in sites:
        if site in taken or i not in link_of:
            continue
        R, p = pose(T)
        carrier = link_of[i]
        frames.append(Frame(site, link_names[carrier] if carrier >= 0 else base_name, p, R))
        taken.add(site)
    shapes = []  # the bodies' shapes on the links carrying them (those of bodies left out go)
    for i, g in ((i, g) for i, b in enumerate(bodies) for g in b.geoms):
        if i in link_of:
            carrier = link_of[i]
            R, p = pose(rigid(g.rotation, g.position))
            shapes.append(replace(g, link=link_names[carrier] if carrier >= 0 else base_name,
                                  position=p, rotation=R))
    order = {name: k for k, name in enumerate([base_name, *link_names])}
    # by link in the robot's order, visual before collision: the same order from any file
    shapes.sort(key=lambda g: (order[g.link], GEOM_ROLES.index(g.role)))
    moving = {jt.name for jt, *_ in joints}
    mimics = tuple(Mimic(jt.name, jt.mimic, jt.mimic_multiplier, jt.mimic_offset)
                   for jt, *_ in joints if jt.mimic is not None and jt.mimic in moving)
    if mimics:
        notes.append("mimic joints kept as mimics, independent joints for the dynamics: "
                     + ", ".join(f"{mm.joint} (mimics {mm.leader})" for mm in mimics))
    robot = Robot(
        parents=np.array([p for _, p, _, _ in joints], dtype=np.int64),
        axes=axes,
        centres=centres,
        prismatic=np.array([jt.kind == "prismatic" for jt, *_ in joints], dtype=bool),
        mass=mass,
        com=com,
        inertia=inertia,
        distal=np.array([jt.kind == "prismatic" and jt.distal for jt, *_ in joints], dtype=bool),
        limits=np.array([jt.limits for jt, *_ in joints], dtype=float).reshape(n, 2),
        **{f: np.array([getattr(jt, f) for jt, *_ in joints], dtype=float).reshape(n)
           for f in PASSIVE},
        joint_names=tuple(jt.name for jt, *_ in joints),
        link_names=tuple(link_names),
        base_link=base_name,
        base_mass=base_mass,
        base_com=base_com,
        base_inertia=base_inertia,
        floating=floating,
        frames=tuple(frames),
        name=name,
        # a floating base's world is the file's: MuJoCo's qpos (p, quat) of the free joint is
        # the base's pose in it, so gravity stays in world axes
        gravity=np.asarray(gravity, dtype=float) if free is not None else
        R_b.T @ np.asarray(gravity, dtype=float),
        source=source,
        geometry=tuple(shapes),
        mimics=mimics,
    )
    for msg in robot.triangle_violations():
        warnings.warn(msg, NonPhysicalInertiaWarning, stacklevel=3)
    return robot, tuple(notes)


def robot_bodies(robot: Robot) -> list[TreeBody]:
    """The robot as a tree of bodies (its coordinates, its units): one body per link, the base
    link first, each moving link's frame its own Frame or its joint centre in base axes.

    The inverse of :func:`robot_from_tree` as far as the chain rules of :func:`find_chain` see:
    the bodies a file fixes to a link are folded into it (their names are frames of the
    robot, which :func:`chain_from_robot` takes as base or tip).
    """
    own = {f.name: f for f in robot.frames if f.name == f.link}
    bodies = [TreeBody(robot.base_link, -1, np.eye(4), f"link {robot.base_link!r}",
                       inertial=Inertial(robot.base_mass, robot.base_com.copy(),
                                         robot.base_inertia.copy()))]
    for j in range(robot.n):
        link, joint = robot.link_names[j], robot.joint_names[j]
        f = own.get(link)
        frame = rigid(np.eye(3), robot.centres[j]) if f is None else rigid(f.rotation, f.position)
        bodies.append(TreeBody(
            link, int(robot.parents[j]) + 1, frame, f"link {link!r}",
            joints=[TreeJoint(joint, "prismatic" if robot.prismatic[j] else "revolute",
                              robot.axes[j].copy(), robot.centres[j].copy(), f"joint {joint!r}",
                              limits=tuple(robot.limits[j]), distal=bool(robot.distal[j]),
                              **{f: float(getattr(robot, f)[j]) for f in PASSIVE})],
            inertial=Inertial(float(robot.mass[j]), robot.com[j].copy(),
                              robot.inertia[j].copy()),
        ))
    return bodies


def chain_from_robot(robot: Robot, *, base: str | None = None,
                     tip: str | None = None) -> tuple[Arm, Chain]:
    """:func:`arm_from_robot` that also returns the chain it took.

    The chain rules are :func:`find_chain`'s, applied to :func:`robot_bodies`: a frame as the
    tip is the hand frame on the link carrying it (as an MJCF site is); a frame as the base
    is the base frame of the link carrying it. Without a tip: the only leaf link, or the one
    frame on it (a tool frame), if it carries one.
    """
    bodies = robot_bodies(robot)
    links = {b.name: i for i, b in enumerate(bodies)}
    frames = {f.name: f for f in robot.frames if f.name not in links}
    if base is not None and base not in links:
        if base not in frames:
            raise ModelError(f"{robot.source}: base_link: no link or frame named {base!r}; "
                             f"links: {', '.join(map(repr, links))}")
        f = frames[base]
        bodies[links[f.link]] = replace(bodies[links[f.link]], name=base,
                                        frame=rigid(f.rotation, f.position))
    if tip is None:
        children = _children(bodies)
        below = _subtree(0 if base is None else next(
            i for i, b in enumerate(bodies) if b.name == base), children)
        leaves = [bodies[k].name for k in below if not children[k]]
        if len(leaves) == 1:
            on_leaf = [f.name for f in frames.values() if f.link == leaves[0]]
            tip = on_leaf[0] if len(on_leaf) == 1 else leaves[0]
    tip_frame = tip_name = None
    if tip is not None and tip not in links and tip in frames:
        f = frames[tip]
        tip_frame, tip_name, tip = rigid(f.rotation, f.position), tip, f.link
    return arm_from_tree(bodies, base=base, tip=tip, name=robot.name, gravity=robot.gravity,
                         source=robot.source, kind="link", tip_frame=tip_frame,
                         tip_name=tip_name, units=robot.units)


def arm_from_robot(robot: Robot, *, base: str | None = None, tip: str | None = None) -> Arm:
    """The serial arm from link (or frame) ``base`` to link or frame ``tip`` of a robot
    (:meth:`zrp.Robot.chain`): the arm :func:`arm_from_tree` makes of the same chain of the
    file the robot was read from (see :func:`chain_from_robot`)."""
    return chain_from_robot(robot, base=base, tip=tip)[0]


def read_limit(lower: float, upper: float) -> tuple[float, float]:
    """A file's joint range with the :data:`UNLIMITED` stand-ins read back as +-inf."""
    lo = -np.inf if lower <= -UNLIMITED_READ else float(lower)
    hi = np.inf if upper >= UNLIMITED_READ else float(upper)
    return lo, hi


def write_limit(value: float) -> float:
    """A joint limit for a file that needs a number: +-inf -> +-:data:`UNLIMITED`."""
    return float(np.clip(value, -UNLIMITED, UNLIMITED))


def fmt(x: float) -> str:
    """A float written losslessly (shortest round-trip repr; -0.0 written as 0.0)."""
    return repr(float(x) + 0.0)


def fmt_vec(v) -> str:
    """A vector as space-separated lossless floats."""
    return " ".join(fmt(x) for x in np.ravel(v))


def check_names(arm: Arm, what: str) -> None:
    """Formats need unique joint names."""
    seen = set()
    for name in arm.joint_names:
        if name in seen:
            raise ModelError(f"{arm.source}: joint name {name!r} is used twice; {what} needs "
                             f"unique joint names")
        seen.add(name)


def link_names(arm: Arm) -> tuple[str, list[str], str]:
    """(base, moved links, tip): the arm's link names as a file writes them, unique.

    The tip keeps its name (it names the tool frame); a moved link whose name is taken (the
    tip is often the link the last joint moves, whose written frame is not the tool frame)
    gets ``_link`` appended until it is free.
    """
    taken = {arm.base_link, arm.tip_link}
    links = []
    for name in arm.link_names:
        while name in taken:
            name += "_link"
        taken.add(name)
        links.append(name)
    return arm.base_link, links, arm.tip_link


def resolve_mesh(filename: str, directory: str | None) -> str:
    """A mesh reference of a file -> an absolute path where the mesh is found, else as given.

    ``package://PKG/REST`` is looked for in the folders above the file (a folder named PKG, or
    one holding PKG: example-robot-data installs ``share/example-robot-data/robots/*/meshes``
    beside the URDFs that name ``package://example-robot-data/robots/...``) and in
    ``ROS_PACKAGE_PATH``; ``file://`` and relative paths are taken from the file's folder.
    """
    import os
    from pathlib import Path

    here = Path(directory or ".").resolve()
    if filename.startswith("package://"):
        pkg, _, rest = filename[len("package://"):].partition("/")
        roots = [here, *here.parents]
        roots += [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
        for root in roots:
            for top in (root, root / pkg):
                if top.name == pkg and (top / rest).is_file():
                    return os.path.normpath(top / rest)
        return filename
    path = Path(filename[len("file://"):] if filename.startswith("file://") else filename)
    path = path if path.is_absolute() else here / path
    return os.path.normpath(path) if path.is_file() else filename


def mesh_reference(mesh: str, directory: str | None) -> str:
    """How a file written in ``directory`` names a mesh: relative to it where the mesh was
    found (an absolute path), else as the source gave it."""
    import os
    from pathlib import Path

    if directory is None or not Path(mesh).is_absolute():
        return mesh
    return os.path.relpath(mesh, Path(directory).resolve())


def read_source(source) -> tuple[bytes, str, str | None]:
    """A path or the text itself -> (bytes, name for messages, directory or None).

    A ``str`` that starts with ``<`` (after blanks) is taken as XML text, any other ``str`` or
    ``os.PathLike`` as a path.
    """
    import os
    from pathlib import Path

    if isinstance(source, bytes):
        return source, "<string>", None
    if isinstance(source, str) and source.lstrip().startswith("<"):
        return source.encode(), "<string>", None
    if not isinstance(source, (str, os.PathLike)):
        raise ModelError(f"expected a path or XML text, got {type(source).__name__}")
    path = Path(source)
    try:
        return path.read_bytes(), str(path), str(path.parent)
    except OSError as exc:
        raise ModelError(f"{path}: cannot read: {exc.strerror or exc}") from None


def triangle_notes(arm: Arm) -> list[str]:
    """:meth:`Arm.triangle_violations` without the source file prefix, for file comments."""
    prefix = f"{arm.source}: "
    return [m[len(prefix):] if m.startswith(prefix) else m for m in arm.triangle_violations()]


# -- writing a whole robot ------------------------------------------------------------------


@dataclass
class Written:
    """One link of a whole robot as a file writes it (:func:`robot_layout`)."""

    name: str
    parent: int  # index in the layout of the link it hangs from, -1 for the base link
    frame: np.ndarray  # (4, 4) its frame in base coordinates at the zero position
    joint: int  # the robot's joint that moves it, -1 for the base link
    mass: float
    com: np.ndarray  # in its frame
    inertia: np.ndarray  # about the mass centre, its axes
    frames: list[Frame] = field(default_factory=list)  # named frames on it, in its frame
    geoms: list[Geom] = field(default_factory=list)  # its shapes, in its frame


def robot_layout(robot: Robot, *, on_axis: bool = False) -> tuple[list[Written], list[str]]:
    """The robot's links as files write them, each quantity in its link's frame, and notes.

    A link's frame is its own :class:`Frame` where it has one, else its joint's centre in base
    axes. ``on_axis`` (URDF, whose link frame is its joint's frame): a revolute joint's link
    frame must lie on the joint's axis, so one that does not (an MJCF body whose joint has a
    ``pos``) is moved to the joint's centre, its axes kept, and a note says so.
    """
    own = {f.name: f for f in robot.frames if f.name == f.link}
    links = [Written(robot.base_link, -1, np.eye(4), -1, robot.base_mass, robot.base_com,
                     robot.base_inertia)]
    notes = []
    for j in range(robot.n):
        name, f = robot.link_names[j], own.get(robot.link_names[j])
        T = rigid(np.eye(3), robot.centres[j]) if f is None else rigid(f.rotation, f.position)
        if on_axis and f is not None and not robot.prismatic[j]:
            r = f.position - robot.centres[j]
            off = r - (r @ robot.axes[j]) * robot.axes[j]
            if np.linalg.norm(off) > 1e-12 * max(1.0, float(np.abs(f.position).max())):
                T = rigid(f.rotation, robot.centres[j])
                notes.append(f"link {name!r}: its frame is off its joint's axis; written at "
                             f"the joint's centre")
        R, p = T[:3, :3], T[:3, 3]
        links.append(Written(name, int(robot.parents[j]) + 1, T, j, float(robot.mass[j]),
                             R.T @ (robot.com[j] - p), R.T @ robot.inertia[j] @ R))
    index = {w.name: i for i, w in enumerate(links)}
    for w in links[:1]:
        R, p = w.frame[:3, :3], w.frame[:3, 3]
        w.com, w.inertia = R.T @ (w.com - p), R.T @ w.inertia @ R
    for f in robot.frames:
        if f.name in index:
            continue
        w = links[index[f.link]]
        R, p = w.frame[:3, :3], w.frame[:3, 3]
        w.frames.append(Frame(f.name, f.link, R.T @ (f.position - p), R.T @ f.rotation))
    for g in robot.geometry:
        w = links[index[g.link]]
        R, p = w.frame[:3, :3], w.frame[:3, 3]
        w.geoms.append(replace(g, position=R.T @ (g.position - p), rotation=R.T @ g.rotation))
    return links, notes


def relative(parent: np.ndarray, child: np.ndarray) -> np.ndarray:
    """A frame's pose in its parent's frame (both 4x4 in one coordinate system)."""
    R = parent[:3, :3]
    return rigid(R.T @ child[:3, :3], R.T @ (child[:3, 3] - parent[:3, 3]))
