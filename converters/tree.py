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
"""

from __future__ import annotations

import sys
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from zrp.arm import PASSIVE, Arm
from zrp.errors import ModelError, NonPhysicalInertiaWarning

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


def rpy_matrix(rpy) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(x) for x in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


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
        source=source,
        **{f: np.array([getattr(lk.joint, f) for lk in links]) for f in PASSIVE},
    )
    for msg in arm.triangle_violations():
        warnings.warn(msg, NonPhysicalInertiaWarning, stacklevel=4)
    if notes:
        chain = replace(chain, notes=chain.notes + tuple(notes))
    return arm, chain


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
