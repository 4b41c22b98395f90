"""ZRP <-> URDF.

Writing (:func:`to_urdf`): one link per ZRP link, all frames base-aligned at the zero position,
named as the arm names them (``arm.base_link``, ``arm.link_names``, ``arm.tip_link``; by
default ``base``, ``link2`` ... ``link{n+1}``, ``hand``). The base link carries joint 1 at
``arm.origin``; joint k's origin in link k's frame is the body vector b_0k (identity rotation),
its axis u_0k; link k+1's ``<inertial>`` sits at the mass centre (origin c_0,k+1) with the
inertia tensor in base axes; the hand is a fixed child link ``arm.tip_link`` at b_0,n+1 whose
frame is the tool frame (x = u_0t, z = u_0a). Floats are written with
``repr`` (lossless), always in SI.

URDF cannot say everything the ZRP description does; this is how the gaps are filled:

- an unlimited revolute joint is ``continuous`` (Pinocchio then uses an unbounded joint with two
  configuration entries, cos q and sin q);
- a prismatic joint must have ``<limit lower upper>``: an unknown limit is written as
  +-1.7976931348623157e308 (the largest double; Pinocchio's own value for "unbounded"), and any
  limit of magnitude >= 1e300 is read back as unknown; ``effort`` and ``velocity``, which ZRP does
  not know, are written the same way;
- gravity has no URDF element: it is written as the extension element ``<zrp gravity="..."/>``
  in ``<robot>`` (read back by :func:`from_urdf`; :func:`pinocchio_model` sets it in the model);
  a URDF without it has standard gravity along -z of its root link;
- a prismatic joint's collar on the moved link (``distal``) is written as the extension element
  ``<zrp collar="distal"/>`` inside the ``<joint>``;
- the passive terms: damping and friction are URDF's own ``<dynamics damping friction>``
  (which Pinocchio, MuJoCo and Drake read); armature has no URDF element (MuJoCo's ``<mujoco>``
  extension holds compiler, option and size settings only, nothing per joint), so it is the
  extension attribute ``<zrp armature="..."/>`` inside the ``<joint>``, beside the collar.

URDF parsers ignore elements they do not know (urdfdom, hence Pinocchio, yourdfpy, MuJoCo), as
they do ``<gazebo>`` and ``<transmission>``.

Reading (:func:`from_urdf`): yourdfpy parses the file (no meshes loaded) after a strict XML
parse, so malformed XML is refused rather than recovered; :mod:`zrp.converters.tree` walks the
chain.
"""

from __future__ import annotations

import io
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from zrp.arm import Arm
from zrp.errors import ModelError
from zrp.robot import Geom, Robot

from .tree import (
    UNLIMITED,
    Chain,
    ConversionWarning,
    Inertial,
    TreeBody,
    TreeJoint,
    arm_from_tree,
    check_names,
    fmt,
    fmt_vec,
    is_serial,
    link_names,
    matrix_rpy,
    read_limit,
    read_source,
    resolve_mesh,
    rigid,
    robot_from_tree,
    triangle_notes,
    write_limit,
)

_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


# -- writing --------------------------------------------------------------------------------


def _passive(joint, si, j: int) -> None:
    """Joint j's damping and friction (URDF's ``<dynamics>``), and its armature and collar
    (zrp's extension element ``<zrp>``), of an arm or robot in SI."""
    if si.damping[j] or si.friction[j]:
        ET.SubElement(joint, "dynamics", damping=fmt(si.damping[j]),
                      friction=fmt(si.friction[j]))
    extension = {"collar": "distal"} if si.prismatic[j] and si.distal[j] else {}
    if si.armature[j]:
        extension["armature"] = fmt(si.armature[j])
    if extension:
        ET.SubElement(joint, "zrp", extension)


def _joint_type(si, j: int, continuous: bool = True) -> str:
    """URDF's type of joint j: an unlimited revolute joint is ``continuous``."""
    if si.prismatic[j]:
        return "prismatic"
    lo, hi = si.limits[j]
    return "revolute" if np.isfinite(lo) or np.isfinite(hi) or not continuous else "continuous"


def _limit(joint, si, j: int, jtype: str) -> None:
    if jtype != "continuous":
        lo, hi = si.limits[j]
        ET.SubElement(joint, "limit", lower=fmt(write_limit(lo)), upper=fmt(write_limit(hi)),
                      effort=fmt(UNLIMITED), velocity=fmt(UNLIMITED))


def _origin(el, T: np.ndarray) -> None:
    ET.SubElement(el, "origin", xyz=fmt_vec(T[:3, 3]), rpy=fmt_vec(matrix_rpy(T[:3, :3])))


def robot_to_urdf(robot: Robot, *, directory: str | None = None) -> str:
    """The whole robot as URDF text, SI units: every link a link (its frame its own, else its
    joint's centre in base axes; a revolute joint's frame on its axis), every other named
    frame a fixed child link ``NAME`` by joint ``NAME_joint``, shapes as ``<visual>`` and
    ``<collision>`` (meshes named relative to ``directory``, colours as ``<material>``),
    gravity and armature in zrp's extension elements as :func:`to_urdf` writes them.

    URDF has no floating base: a floating robot is written as its tree, and read back with
    ``floating_base=True`` (``zrp convert --floating-base``); URDF has no capsule either: a
    capsule is written as the cylinder between its caps' centres (a comment says so).
    """
    from .tree import mesh_reference, relative, robot_layout

    si = robot.to_si()
    links, _ = robot_layout(si, on_axis=True)
    root = ET.Element("robot", name=si.name or "robot")
    root.append(ET.Comment(
        f" {si.name}: written by zrp from its zero reference position description, SI units "
        f"(m, kg, kg m^2, rad). URDF has no element for gravity: it is in zrp's extension "
        f"element <zrp>. "))
    if si.floating:
        root.append(ET.Comment(" the base floats: URDF has no element for it; read this file "
                               "with a floating base (zrp: the floating-base option, "
                               "Pinocchio: JointModelFreeFlyer) "))
    ET.SubElement(root, "zrp", gravity=fmt_vec(si.gravity))
    for msg in triangle_notes(si):
        root.append(ET.Comment(f" {msg} "))
    taken = {*si.joint_names}
    mimic = {mm.joint: mm for mm in si.mimics}
    for w in links:
        if w.joint >= 0:
            j = w.joint
            jtype = _joint_type(si, j)
            joint = ET.SubElement(root, "joint", name=si.joint_names[j], type=jtype)
            ET.SubElement(joint, "parent", link=links[w.parent].name)
            ET.SubElement(joint, "child", link=w.name)
            _origin(joint, relative(links[w.parent].frame, w.frame))
            ET.SubElement(joint, "axis", xyz=fmt_vec(w.frame[:3, :3].T @ si.axes[j]))
            _limit(joint, si, j, jtype)
            if si.joint_names[j] in mimic:
                mm = mimic[si.joint_names[j]]
                ET.SubElement(joint, "mimic", joint=mm.leader, multiplier=fmt(mm.multiplier),
                              offset=fmt(mm.offset))
            _passive(joint, si, j)
        link = ET.SubElement(root, "link", name=w.name)
        if w.mass or np.any(w.inertia):
            inertial = ET.SubElement(link, "inertial")
            ET.SubElement(inertial, "origin", xyz=fmt_vec(w.com), rpy="0.0 0.0 0.0")
            ET.SubElement(inertial, "mass", value=fmt(w.mass))
            I = w.inertia
            ET.SubElement(inertial, "inertia", ixx=fmt(I[0, 0]), ixy=fmt(I[0, 1]),
                          ixz=fmt(I[0, 2]), iyy=fmt(I[1, 1]), iyz=fmt(I[1, 2]), izz=fmt(I[2, 2]))
        for g in w.geoms:
            item = ET.SubElement(link, g.role, {"name": g.name} if g.name else {})
            _origin(item, rigid(g.rotation, g.position))
            shape = ET.SubElement(item, "geometry")
            if g.kind == "mesh":
                a = {"filename": mesh_reference(g.mesh, directory)}
                if not np.array_equal(g.scale, np.ones(3)):
                    a["scale"] = fmt_vec(g.scale)
                ET.SubElement(shape, "mesh", a)
            elif g.kind == "box":
                ET.SubElement(shape, "box", size=fmt_vec(g.size))
            elif g.kind == "sphere":
                ET.SubElement(shape, "sphere", radius=fmt(g.size[0]))
            else:
                if g.kind == "capsule":
                    item.insert(0, ET.Comment(" a capsule: URDF has none "))
                ET.SubElement(shape, "cylinder", radius=fmt(g.size[0]), length=fmt(g.size[1]))
            if g.role == "visual" and g.rgba is not None:
                material = ET.SubElement(item, "material", name=f"rgba {fmt_vec(g.rgba)}")
                ET.SubElement(material, "color", rgba=fmt_vec(g.rgba))
        for f in w.frames:
            name = f"{f.name}_joint"
            while name in taken:
                name += "_"
            taken.add(name)
            joint = ET.SubElement(root, "joint", name=name, type="fixed")
            ET.SubElement(joint, "parent", link=w.name)
            ET.SubElement(joint, "child", link=f.name)
            _origin(joint, rigid(f.rotation, f.position))
            ET.SubElement(root, "link", name=f.name)
    ET.indent(root, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def robot_notes(robot: Robot) -> list[str]:
    """What :func:`robot_to_urdf` had to do: a floating base and capsules URDF has no
    element for, link frames moved onto their joints' axes."""
    from .tree import robot_layout

    notes = robot_layout(robot.to_si(), on_axis=True)[1]
    if robot.floating:
        notes.append("URDF has no floating base: the tree is written; read it with "
                     "--floating-base")
    capsules = sum(g.kind == "capsule" for g in robot.geometry)
    if capsules:
        notes.append(f"URDF has no capsule: {capsules} written as cylinders")
    return notes


def to_urdf(arm: Arm, *, continuous: bool = True) -> str:
    """The arm as URDF text, in SI units (see the module docstring for the layout).

    Args:
        arm: the arm (any units; written in SI).
        continuous: write revolute joints without limits as ``continuous`` (URDF's type for
            them); ``False`` writes ``revolute`` with limits +-1.7976931348623157e308 instead,
            so that Pinocchio gives every joint one configuration entry.

    Raises:
        ModelError: duplicate joint names.
    """
    si = arm.to_si()
    check_names(si, "URDF")
    robot = ET.Element("robot", name=si.name or "arm")
    robot.append(ET.Comment(
        f" {si.name}: written by zrp from its zero reference position description, SI units "
        f"(m, kg, kg m^2, rad). Every frame is base-aligned at the zero position: joint k's "
        f"origin is the body vector b_0k, its axis u_0k; each inertial sits at the link's mass "
        f"centre. URDF has no element for gravity: it is in zrp's extension element <zrp>. "
    ))
    ET.SubElement(robot, "zrp", gravity=fmt_vec(si.gravity))
    for msg in triangle_notes(si):
        robot.append(ET.Comment(f" {msg} (written as given; Pinocchio accepts it, MuJoCo's "
                                f"compiler does not) "))
    base, links, tip = link_names(si)
    ET.SubElement(robot, "link", name=base)
    parent, offset = base, si.origin
    for j in range(si.n):
        child = links[j]
        jtype = _joint_type(si, j, continuous)
        joint = ET.SubElement(robot, "joint", name=si.joint_names[j], type=jtype)
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=child)
        ET.SubElement(joint, "origin", xyz=fmt_vec(offset), rpy="0.0 0.0 0.0")
        ET.SubElement(joint, "axis", xyz=fmt_vec(si.axes[j]))
        _limit(joint, si, j, jtype)
        _passive(joint, si, j)
        link = ET.SubElement(robot, "link", name=child)
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=fmt_vec(si.c[j]), rpy="0.0 0.0 0.0")
        ET.SubElement(inertial, "mass", value=fmt(si.mass[j]))
        I = si.inertia[j]
        ET.SubElement(inertial, "inertia", ixx=fmt(I[0, 0]), ixy=fmt(I[0, 1]), ixz=fmt(I[0, 2]),
                      iyy=fmt(I[1, 1]), iyz=fmt(I[1, 2]), izz=fmt(I[2, 2]))
        parent, offset = child, si.b[j]
    hand_joint = f"{tip}_joint"
    while hand_joint in si.joint_names:
        hand_joint += "_"
    robot.append(ET.Comment(" the hand: tool frame x = u_0t, z = u_0a at the hand point h "))
    joint = ET.SubElement(robot, "joint", name=hand_joint, type="fixed")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=tip)
    ET.SubElement(joint, "origin", xyz=fmt_vec(offset), rpy=fmt_vec(matrix_rpy(si.hand_rotation)))
    ET.SubElement(robot, "link", name=tip)
    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


# -- reading --------------------------------------------------------------------------------


def _where(el, what: str | None = None) -> str:
    """'joint 'elbow' (line 12)' for messages."""
    tag = el.tag if isinstance(el.tag, str) else "element"
    name = el.get("name")
    label = f"{tag} {name!r}" if name is not None else f"<{tag}>"
    if what:
        label += f": {what}"
    return label + (f" (line {el.sourceline})" if el.sourceline else "")


def _register(el, seen: dict, src: str) -> None:
    """Record a named <link> or <joint> in ``seen``; a missing or repeated name is an error."""
    name = el.get("name")
    if not name:
        raise ModelError(f"{src}: {_where(el)}: no name attribute")
    if name in seen:
        raise ModelError(f"{src}: {_where(el)}: a second {el.tag} named {name!r}")
    seen[name] = el


def _numbers(el, attr: str, count: int, src: str, owner, default: str | None = None):
    """Check that attribute ``attr`` of ``el`` holds ``count`` finite numbers."""
    text = el.get(attr, default)
    if text is None:
        return None
    try:
        values = [float(x) for x in text.split()]
    except ValueError:
        values = []
    if len(values) != count or not all(np.isfinite(values)):
        raise ModelError(
            f"{src}: {_where(owner, f'<{el.tag} {attr}>')}: expected {count} finite "
            f"number{'s' if count > 1 else ''}, got {text!r}"
        )
    return values


def _parse_xml(data: bytes, src: str):
    from lxml import etree

    try:
        parser = etree.XMLParser(remove_blank_text=True, resolve_entities=False, no_network=True)
        return etree.fromstring(data, parser=parser)
    except etree.XMLSyntaxError as exc:  # exc.msg ends with the line and column
        raise ModelError(f"{src}: malformed XML: {exc.msg or exc}") from None


def _check_document(root, src: str) -> tuple[dict, dict, dict]:
    """Everything yourdfpy would trip over, with messages naming the element and line.

    Returns the ``<link>`` and ``<joint>`` elements by name, and the defects that matter only
    where the chain uses the element (a negative mass, a zero axis, a ``<mimic>`` of a joint
    the file lacks), by link or joint name: :func:`zrp.converters.tree.find_chain` refuses them on
    the chain and warns about them off it.
    """
    defects: dict = {}
    if root.tag != "robot":
        raise ModelError(f"{src}: not a URDF: the root element is <{root.tag}>, not <robot>")
    if root.find("link") is None:  # before the name: an empty <robot> lacks both
        raise ModelError(f"{src}: <robot> (line {root.sourceline}): no <link>: the file "
                         f"describes no robot")
    if not root.get("name"):
        # URDF requires it and urdfdom (Pinocchio) refuses the file without it, but MuJoCo
        # reads it and the name carries no physics: named after the file, and said
        name = Path(src).stem if src != "<string>" else "robot"
        warnings.warn(f"{src}: <robot> (line {root.sourceline}): no name attribute (URDF "
                      f"requires one); named {name!r} after the file", ConversionWarning,
                      stacklevel=4)
        root.set("name", name)
    links: dict = {}
    for el in root.findall("link"):
        _register(el, links, src)
        inertial = el.find("inertial")
        if inertial is not None:
            origin = inertial.find("origin")
            if origin is not None:
                _numbers(origin, "xyz", 3, src, el, "0 0 0")
                _numbers(origin, "rpy", 3, src, el, "0 0 0")
            mass = inertial.find("mass")
            if mass is None:
                raise ModelError(f"{src}: {_where(el, '<inertial>')}: no <mass>")
            (m,) = _numbers(mass, "value", 1, src, el, "")
            if m < 0:
                defects[("link", el.get("name"))] = f"{_where(el, '<mass>')}: negative mass {m!r}"
            inertia = inertial.find("inertia")
            if inertia is None:
                raise ModelError(f"{src}: {_where(el, '<inertial>')}: no <inertia>")
            for a in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                if inertia.get(a) is None:
                    raise ModelError(f"{src}: {_where(el, '<inertia>')}: no {a} attribute")
                _numbers(inertia, a, 1, src, el)
    joints: dict = {}
    for el in root.findall("joint"):
        _register(el, joints, src)
        jtype = el.get("type")
        if jtype not in _JOINT_TYPES:
            raise ModelError(
                f"{src}: {_where(el)}: unknown joint type {jtype!r}; valid: {list(_JOINT_TYPES)}"
            )
        for tag in ("parent", "child"):
            sub = el.find(tag)
            if sub is None or not sub.get("link"):
                raise ModelError(f"{src}: {_where(el)}: no <{tag} link=...>")
            if sub.get("link") not in links:
                raise ModelError(
                    f"{src}: {_where(el)}: <{tag}> names link {sub.get('link')!r}, which the "
                    f"file does not have"
                )
        origin = el.find("origin")
        if origin is not None:
            _numbers(origin, "xyz", 3, src, el, "0 0 0")
            _numbers(origin, "rpy", 3, src, el, "0 0 0")
        axis = el.find("axis")
        if axis is not None:
            xyz = _numbers(axis, "xyz", 3, src, el, "1 0 0")
            if jtype in ("revolute", "continuous", "prismatic") and not np.any(xyz):
                defects[("joint", el.get("name"))] = (f"{_where(el, '<axis>')}: zero axis "
                                                      f"{axis.get('xyz')!r}")
        limit = el.find("limit")
        if limit is not None:
            for a in ("lower", "upper", "effort", "velocity"):
                _numbers(limit, a, 1, src, el)
        elif jtype in ("revolute", "prismatic"):
            raise ModelError(
                f"{src}: {_where(el)}: a {jtype} joint needs <limit> (URDF requires it; an "
                f"unlimited revolute joint is type 'continuous')"
            )
        dynamics = el.find("dynamics")  # not part of a ZRP arm, but compared beside it
        if dynamics is not None:
            for a in ("damping", "friction"):
                _numbers(dynamics, a, 1, src, el)
        collar = el.find("zrp")
        if collar is not None and collar.get("collar", "proximal") not in ("proximal", "distal"):
            raise ModelError(
                f"{src}: {_where(el, '<zrp collar>')}: expected 'proximal' or 'distal', got "
                f"{collar.get('collar')!r}"
            )
        if collar is not None:
            _numbers(collar, "armature", 1, src, el)
    for el in root.findall("zrp"):
        if el.get("gravity") is not None:
            _numbers(el, "gravity", 3, src, el)
    for el in joints.values():
        mimic = el.find("mimic")
        if mimic is not None and mimic.get("joint") not in joints:
            defects[("joint", el.get("name"))] = (
                f"{_where(el, '<mimic>')}: mimics joint {mimic.get('joint')!r}, which the file "
                f"does not have"
            )
    return links, joints, defects


def _limits(limit) -> tuple[float, float]:
    """A revolute or prismatic joint's range from its ``<limit>`` element (-inf/inf: unknown).

    A missing ``lower`` or ``upper`` is unknown, not 0 (urdfdom's default), and so is a range
    with ``lower == upper`` (a range of one point, which is what a ``<limit>`` giving only
    ``effort`` and ``velocity`` reads as): MuJoCo's URDF importer ignores such a limit too.
    The :data:`~zrp.converters.tree.UNLIMITED` stand-ins are read back as unknown.
    """
    lower, upper = (limit.get(a) for a in ("lower", "upper"))
    lo = -np.inf if lower is None else float(lower)
    hi = np.inf if upper is None else float(upper)
    if lo == hi:
        return -np.inf, np.inf
    return read_limit(lo, hi)


def _link_geoms(link, frame: np.ndarray, colours: dict, directory: str | None) -> list[Geom]:
    """A link's ``<visual>`` and ``<collision>`` shapes, poses in the root's frame (a
    ``<material>`` by name takes the colour the robot's own material of that name gives)."""
    out = []
    for role, items in (("visual", link.visuals), ("collision", link.collisions)):
        for item in items:
            g = item.geometry
            T = frame @ (np.eye(4) if item.origin is None else np.asarray(item.origin))
            if g.box is not None:
                kind, size = "box", g.box.size
            elif g.cylinder is not None:
                kind, size = "cylinder", (g.cylinder.radius, g.cylinder.length)
            elif g.sphere is not None:
                kind, size = "sphere", (g.sphere.radius,)
            elif g.mesh is not None:
                kind, size = "mesh", ()
            else:
                continue
            mesh, scale = None, np.ones(3)
            if kind == "mesh":
                mesh = resolve_mesh(g.mesh.filename, directory)
                if g.mesh.scale is not None:
                    scale = np.broadcast_to(np.asarray(g.mesh.scale, dtype=float), (3,))
            rgba = None
            material = getattr(item, "material", None)
            if material is not None:
                rgba = (material.color.rgba if material.color is not None
                        else colours.get(material.name))
            out.append(Geom(link.name, kind, np.asarray(size, dtype=float),
                            T[:3, 3].copy(), T[:3, :3].copy(), role, mesh, scale,
                            None if rgba is None else tuple(np.asarray(rgba, dtype=float)),
                            item.name or None))
    return out


def urdf_tree(source) -> tuple[list[TreeBody], str, str]:
    """A URDF (path or text) as a tree of bodies at the zero position (root frame).

    Returns:
        (bodies with the root first, robot name, gravity in root axes, source name).
    """
    import yourdfpy

    data, src, directory = read_source(source)
    root = _parse_xml(data, src)
    named = bool(root.get("name"))
    link_el, joint_el, defects = _check_document(root, src)
    if not named:  # yourdfpy needs the name _check_document gave it
        from lxml import etree

        data = etree.tostring(root)
    try:
        robot = yourdfpy.URDF.load(
            io.BytesIO(data), build_scene_graph=False, load_meshes=False,
            build_collision_scene_graph=False, load_collision_meshes=False,
        ).robot
    except Exception as exc:  # yourdfpy raises whatever its parser met
        raise ModelError(f"{src}: yourdfpy cannot read it: {exc}") from None

    parent_joint: dict[str, object] = {}
    for joint in robot.joints:
        if joint.child in parent_joint:
            raise ModelError(
                f"{src}: {_where(link_el[joint.child])}: child of both joint "
                f"{parent_joint[joint.child].name!r} and joint {joint.name!r}: the joints form a "
                f"loop, and zrp (like URDF) describes trees"
            )
        if joint.child == joint.parent:
            raise ModelError(f"{src}: {_where(joint_el[joint.name])}: a link's joint to itself")
        parent_joint[joint.child] = joint
    roots = [link.name for link in robot.links if link.name not in parent_joint]
    if not roots:
        raise ModelError(f"{src}: no root link: every link is some joint's child, so the joints "
                         f"form a loop")
    if len(roots) > 1:
        raise ModelError(
            f"{src}: several root links ({', '.join(map(repr, roots))}): a URDF must be one "
            f"tree; connect them with joints"
        )
    children: dict[str, list] = {link.name: [] for link in robot.links}
    for joint in robot.joints:
        children[joint.parent].append(joint)
    by_name = {link.name: link for link in robot.links}
    colours = {m.name: m.color.rgba for m in robot.materials if m.color is not None}

    bodies: list[TreeBody] = []
    index: dict[str, int] = {}
    queue = [(roots[0], -1, None, np.eye(4))]
    while queue:
        name, parent, joint, frame = queue.pop(0)
        link = by_name[name]
        joints = []
        if joint is not None and joint.type != "fixed":
            el = joint_el[joint.name]
            defect = defects.get(("joint", joint.name))
            axis = frame[:3, :3] @ np.asarray(joint.axis, dtype=float)
            if np.any(axis):
                axis = axis / np.linalg.norm(axis)
            limits = (-np.inf, np.inf)
            if joint.type in ("revolute", "prismatic"):
                limits = _limits(el.find("limit"))
                if limits[0] > limits[1]:
                    defect = (f"{_where(el, '<limit>')}: lower {limits[0]!r} > upper "
                              f"{limits[1]!r}")
            collar = el.find("zrp")
            dynamics = el.find("dynamics")
            passive = {"armature": _numbers(collar, "armature", 1, src, el, "0")[0]
                       if collar is not None else 0.0}
            passive.update({k: _numbers(dynamics, k, 1, src, el, "0")[0]
                            if dynamics is not None else 0.0 for k in ("damping", "friction")})
            joints.append(TreeJoint(
                name=joint.name,
                kind={"continuous": "revolute"}.get(joint.type, joint.type),
                axis=axis,
                anchor=frame[:3, 3].copy(),
                element=_where(el),
                limits=limits,
                mimic=joint.mimic.joint if joint.mimic is not None else None,
                mimic_multiplier=1.0 if joint.mimic is None or joint.mimic.multiplier is None
                else float(joint.mimic.multiplier),
                mimic_offset=0.0 if joint.mimic is None or joint.mimic.offset is None
                else float(joint.mimic.offset),
                distal=collar is not None and collar.get("collar") == "distal",
                defect=defect,
                **passive,
            ))
        inertial = None
        if link.inertial is not None:
            T = frame @ (np.eye(4) if link.inertial.origin is None else link.inertial.origin)
            R = T[:3, :3]
            inertial = Inertial(
                mass=float(link.inertial.mass),
                com=T[:3, 3].copy(),
                inertia=R @ np.asarray(link.inertial.inertia, dtype=float) @ R.T,
            )
        index[name] = len(bodies)
        bodies.append(TreeBody(name=name, parent=parent, frame=frame, element=_where(link_el[name]),
                               joints=joints, inertial=inertial,
                               defect=defects.get(("link", name)),
                               geoms=_link_geoms(link, frame, colours, directory)))
        for child_joint in children[name]:
            origin = np.eye(4) if child_joint.origin is None else np.asarray(child_joint.origin)
            queue.append((child_joint.child, index[name], child_joint, frame @ origin))
    if len(bodies) < len(robot.links):
        lost = next(link.name for link in robot.links if link.name not in index)
        raise ModelError(f"{src}: {_where(link_el[lost])}: not connected to the root "
                         f"{roots[0]!r}: the joints above it form a loop")
    gravity = np.array([0.0, 0.0, -9.80665])  # URDF has none: standard gravity along -z
    for el in root.findall("zrp"):
        if el.get("gravity") is not None:
            gravity = np.array(el.get("gravity").split(), dtype=float)
    return bodies, robot.name, gravity, src


def import_urdf(source, *, base_link: str | None = None,
                tip_link: str | None = None) -> tuple[Arm, Chain]:
    """:func:`from_urdf` that also returns the chain it found."""
    bodies, name, gravity, src = urdf_tree(source)
    return arm_from_tree(bodies, base=base_link, tip=tip_link, name=name, gravity=gravity,
                         source=src, kind="link")


def from_urdf(source, *, base_link: str | None = None, tip_link: str | None = None) -> Arm:
    """The ZRP arm (SI) of a URDF's serial chain from ``base_link`` to ``tip_link``.

    The description is the URDF at its zero configuration expressed in the base link's frame:
    u_0k are the joint axes, c and d run between the joint origins and the links' mass centres,
    inertias are rotated into base axes (joint-origin and inertial-origin ``rpy`` applied);
    ``continuous`` joints are revolute; fixed joints are folded into their links and branches
    (grippers, sensors, mimic fingers) are locked at zero and lumped into the link they hang
    from, masses combined exactly. The hand frame is the tip link's frame (h its origin,
    u_0a its z axis, u_0t its x axis). Joint names, limits and the robot's name are kept;
    gravity is standard gravity along -z of the root link (URDF has none), unless the file has
    zrp's ``<zrp gravity="..."/>``.

    Args:
        source: a path, or the URDF text itself.
        base_link: the link whose frame is the base frame (default: the root link).
        tip_link: the hand link (default: the only leaf below the base).

    Raises:
        ModelError: malformed XML, missing or non-numeric attributes, floating or planar joints
            on the chain, loops, several roots, a moving link without ``<inertial>``, an
            ambiguous tip, a zero axis; the message names the element and its line.
    """
    return import_urdf(source, base_link=base_link, tip_link=tip_link)[0]


def import_robot_urdf(source, *, floating_base: bool = False) -> tuple[Robot, tuple[str, ...]]:
    """:func:`robot_from_urdf` that also returns the notes on what was done."""
    bodies, name, gravity, src = urdf_tree(source)
    return robot_from_tree(bodies, name=name, gravity=gravity, source=src, kind="link",
                           floating_base=floating_base)


def robot_from_urdf(source, *, floating_base: bool = False) -> Robot:
    """The whole URDF as a :class:`zrp.Robot` (SI): every link, its base the root link.

    The rules are :func:`zrp.converters.tree.robot_from_tree`'s: joints depth-first in the
    file's order (MuJoCo's URDF order; Pinocchio orders a link's children by joint name,
    urdfdom's map), fixed links folded into their links and kept as frames, mimic joints
    independent.

    Args:
        source: a path, or the URDF text itself.
        floating_base: give the root link a free joint (URDF has no element for one).

    Raises:
        ModelError: as :func:`from_urdf`, and for planar joints and floating joints below the
            root.
    """
    return import_robot_urdf(source, floating_base=floating_base)[0]


def load_urdf(source, *, floating_base: bool = False) -> Arm | Robot:
    """What :func:`zrp.load` reads from a URDF: the arm :func:`from_urdf` gives when the file is
    one serial chain on a fixed base, else the whole :func:`robot_from_urdf`."""
    bodies, name, gravity, src = urdf_tree(source)
    if not floating_base and is_serial(bodies):
        return arm_from_tree(bodies, base=None, tip=None, name=name, gravity=gravity,
                             source=src, kind="link")[0]
    return robot_from_tree(bodies, name=name, gravity=gravity, source=src, kind="link",
                           floating_base=floating_base)[0]


# -- Pinocchio ------------------------------------------------------------------------------


def pinocchio_model(arm: Arm, *, continuous: bool = True):
    """Pinocchio's model of ``to_urdf(arm)`` (``pinocchio.buildModelFromXML``), SI units.

    Gravity is set to the arm's (URDF has none). Unlimited revolute joints are ``continuous``
    (``continuous=True``), which Pinocchio models with two configuration entries (cos q, sin q);
    see :func:`pinocchio_configuration`.

    Returns:
        ``(model, hand_frame_id)``: the frame of the ``arm.tip_link`` link, the tool frame.
    """
    import pinocchio as pin

    model = pin.buildModelFromXML(to_urdf(arm, continuous=continuous))
    model.gravity = pin.Motion(np.asarray(arm.to_si().gravity, dtype=float), np.zeros(3))
    return model, model.getFrameId(arm.tip_link, pin.FrameType.BODY)


def pinocchio_joint_order(robot: Robot) -> tuple[str, ...]:
    """The robot's joint names in the order Pinocchio's URDF parser gives them: depth-first as
    zrp's, but a link's children sorted by joint name (urdfdom keeps a file's joints in a
    ``std::map``), where zrp and MuJoCo keep the file's order. Index ``v`` of zrp's joint
    coordinates as ``[robot.joint_names.index(n) for n in pinocchio_joint_order(robot)]``.

    >>> import zrp
    >>> pinocchio_joint_order(zrp.examples.torso())[:2]
    ('torso_yaw', 'left_shoulder_pitch')
    """
    names = robot.joint_names
    children = robot.children
    order: list[str] = []
    stack = sorted((j for j in range(robot.n) if robot.parents[j] < 0),
                   key=lambda j: names[j].encode(), reverse=True)
    while stack:
        j = stack.pop()
        order.append(names[j])
        stack.extend(sorted(children[j], key=lambda k: names[k].encode(), reverse=True))
    return tuple(order)


def pinocchio_configuration(model, q) -> np.ndarray:
    """Joint values ``q`` (..., nv), in the model's joint order, as Pinocchio configurations
    (..., nq): one entry per joint, or (cos q, sin q) for an unbounded (continuous) joint."""
    q = np.asarray(q, dtype=float)
    out = np.zeros(q.shape[:-1] + (model.nq,))
    for joint in list(model.joints)[1:]:
        if joint.nv != 1:
            raise ModelError(f"pinocchio_configuration: joint {joint.shortname()} has "
                             f"{joint.nv} dofs")
        x = q[..., joint.idx_v]
        if joint.nq == 2:
            out[..., joint.idx_q], out[..., joint.idx_q + 1] = np.cos(x), np.sin(x)
        else:
            out[..., joint.idx_q] = x
    return out
