"""The parser defects zrp knows: recognised by their signature in an engine's model read back.

An engine that reads a file with its own parser may read it wrong. When its model read back
(:mod:`zrp.validation.readback`) differs from the description in the way a known parser defect
makes it differ, the ``cause:`` line names the defect, the library's version and the upstream
reference instead of the bare ``zrp diff`` line. :data:`DEFECTS` is the one table of them
(README.md lists it, each with the test that finds it); a defect's ``explain`` checks its
signature in the file and the two models and returns the message, or None.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from zrp.diff import Difference, vector_text

#: the ``zrp diff`` quantities of a link's mass properties
INERTIAL = ("mass", "mass centre", "inertia")


@dataclass
class Context:
    """What a signature is checked on: one difference of one engine's model from the file's.

    Attributes:
        engine: the engine (its ``name``, ``version``).
        path: the file the engine's parser read.
        kind: its format (``"urdf"``, ``"mjcf"``).
        links: per joint, the file's bodies lumped into the ZRP link it moves.
        readback: the engine's model (:class:`zrp.validation.readback.ReadBack`).
        difference: the ``zrp diff`` difference of the engine's model from the description.
        differences: all of them, largest effect first (a defect that makes several is said
            once, under the first).
    """

    engine: object
    path: Path
    kind: str
    links: tuple[tuple[str, ...], ...]
    readback: object
    difference: Difference
    differences: tuple[Difference, ...] = ()

    @cached_property
    def xml(self):
        from lxml import etree

        return etree.parse(str(self.path), etree.XMLParser(
            resolve_entities=False, no_network=True, remove_comments=True)).getroot()

    @cached_property
    def mujoco(self):
        """The file as MuJoCo compiles it: (compiled model, data at ``qpos0``)."""
        import mujoco
        from zrp.converters.mjcf import _compile

        _, m, _ = _compile(self.path)
        d = mujoco.MjData(m)
        d.qpos[:] = m.qpos0
        mujoco.mj_kinematics(m, d)
        return m, d

    def body_element(self, name: str):
        return next((b for b in self.xml.iter("body") if b.get("name") == name), None)


def _tag(el, *attrs: str) -> str:
    """An element as the file writes it, with the attributes that matter: ``<body name="base"
    quat="1 0 0 1">``."""
    shown = " ".join(f'{a}="{el.get(a)}"' for a in ("name", *attrs) if el.get(a) is not None)
    return f"<{el.tag} {shown}>"


def _quat(R: np.ndarray) -> np.ndarray:
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(R, float).ravel())
    return q


def _relative(bodies, body) -> np.ndarray:
    """A tree body's pose in its parent's frame."""
    parent = bodies[body.parent].frame if body.parent >= 0 else np.eye(4)
    return np.linalg.inv(parent) @ body.frame


def _root_pose(ctx: Context) -> str | None:
    """Pinocchio's MJCF parser puts a fixed root body (a child of the world without a joint)
    at the world's origin, whatever its pos and quat."""
    if ctx.kind != "mjcf" or ctx.difference.quantity != "placement":
        return None
    m, d = ctx.mujoco
    for i in range(1, m.nbody):
        if m.body_parentid[i] != 0 or m.body_jntnum[i] != 0:
            continue
        name = m.body(i).name
        mine = ctx.readback.body(name)
        R, p = d.xmat[i].reshape(3, 3), d.xpos[i]
        if mine is None:
            continue
        held = _relative(ctx.readback.bodies, mine)
        if np.allclose(held, _pose(R, p), rtol=0, atol=1e-12):
            continue
        el = ctx.body_element(name)
        said = f" ({_tag(el, 'pos', 'quat', 'euler', 'axisangle', 'xyaxes', 'zaxis')})" \
            if el is not None else ""
        return (f"body {name!r}: placement: the file places it at pos {vector_text(p)} quat "
                f"{vector_text(_quat(R))}{said}, as MuJoCo compiles it; "
                f"{_library(ctx)}'s MJCF parser put it at pos {vector_text(held[:3, 3])} quat "
                f"{vector_text(_quat(held[:3, :3]))}: it drops a fixed root body's pos and "
                "quat")
    return None


def _pose(R, p) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _geom_mass(ctx: Context) -> str | None:
    """Pinocchio's MJCF parser gives a mesh geom 1 kg and a unit inertia, whatever its ``mass``
    attribute and its mesh, where a body has no ``<inertial>`` (MuJoCo computes the body's mass
    properties from its geoms)."""
    d = ctx.difference
    if ctx.kind != "mjcf" or d.quantity not in INERTIAL or d.joint is None:
        return None
    import mujoco

    m, _ = ctx.mujoco
    said = []
    for name in ctx.links[d.joint]:
        el = ctx.body_element(name)
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        if el is None or el.find("inertial") is not None or i < 0:
            continue
        geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == i]
        if not any(m.geom_type[g] == int(mujoco.mjtGeom.mjGEOM_MESH) for g in geoms):
            continue
        mine = ctx.readback.body(name)
        theirs = mine.inertial.mass if mine is not None and mine.inertial is not None else 0.0
        written = {g.get("name"): g.get("mass") for g in el.findall("geom")}
        parts = ", ".join(
            f"geom {m.geom(g).name!r}" + (f' (mass="{written[m.geom(g).name]}")'
                                           if written.get(m.geom(g).name) else " (mesh)")
            for g in geoms if m.geom(g).name in written or not m.geom(g).name)
        said.append(f"body {name!r} has no <inertial>: MuJoCo computes "
                    f"{float(m.body_mass[i]):.6g} kg from {parts or 'its geoms'}; "
                    f"{_library(ctx)}'s MJCF parser read {theirs:.6g} kg")
    if not said:
        return None
    mine = [x for x in ctx.differences if x.joint == d.joint and x.quantity in INERTIAL]
    if mine and mine[0] is not d:
        return ""  # said under the joint's first
    held = ", ".join(f"{x.quantity} {x.a} vs {x.b}" for x in mine or [d])
    return (f"{d.where}: mass: " + "; ".join(said) + f" (the file vs its model: {held}): it "
            "ignores a mesh geom's mass attribute and mesh-derived inertia")



def _default_class(ctx: Context) -> str | None:
    """Drake's MJCF parser loses joint attributes a default class sets when the joint's class
    inherits them through a class that has no ``<joint>`` element of its own."""
    d = ctx.difference
    if ctx.kind != "mjcf" or d.quantity != "axis" or d.joint is None:
        return None
    joint = next((j for j in ctx.xml.iter("joint") if j.get("name") == d.name), None)
    if joint is None or joint.get("axis") is not None:
        return None
    cls = joint.get("class")
    up = joint.getparent()
    while cls is None and up is not None:
        cls = up.get("childclass") if up.tag == "body" else None
        up = up.getparent()
    chain = _class_chain(ctx.xml, cls or "main")
    setter = next((k for k, el in enumerate(chain)
                   if el.find("joint") is not None and el.find("joint").get("axis")), None)
    if setter is None:
        return None
    gaps = [el.get("class", "main") for el in chain[:setter] if el.find("joint") is None]
    if not gaps:
        return None
    return (f"{d.where}: axis: joint {d.name!r} (class {cls!r}) takes its axis from default "
            f"class {chain[setter].get('class', 'main')!r} "
            f"(<joint axis=\"{chain[setter].find('joint').get('axis')}\">) through class "
            f"{gaps[0]!r}, which has no <joint> element; {_library(ctx)}'s MJCF parser loses "
            f"what is inherited through it: {d.a} in the file (MuJoCo), {d.b} in its model")


def _class_chain(root, cls: str) -> list:
    """The ``<default>`` elements from class ``cls`` up to the top one."""
    found = None
    for el in root.iter("default"):
        if el.get("class", "main" if el.getparent().tag != "default" else None) == cls:
            found = el
            break
    out = []
    while found is not None and found.tag == "default":
        out.append(found)
        found = found.getparent()
    return out


def _library(ctx: Context) -> str:
    return f"{type(ctx.engine).__name__.removesuffix('Engine')} {ctx.engine.version}"


def _version(v: str) -> tuple[int, ...]:
    return tuple(int(x) for x in v.split(".")[:3] if x.isdigit())


@dataclass(frozen=True)
class ParserDefect:
    """A known defect of a library's parser.

    Attributes:
        id: how zrp names it.
        engine: the registry name of the engine whose parser has it.
        versions: the versions it is known in (as text).
        affects: whether a version of the library has it.
        quantities: the ``zrp diff`` quantities its differences come as.
        reference: the upstream report or fix, or what is known of one.
        test: the test that finds it.
        explain: the signature check: the message (``where: quantity: ...``) or None.
    """

    id: str
    engine: str
    versions: str
    affects: Callable[[str], bool]
    quantities: tuple[str, ...]
    reference: str
    test: str
    explain: Callable[[Context], str | None]


#: the parser defects zrp knows (README.md lists them)
DEFECTS: tuple[ParserDefect, ...] = (
    ParserDefect(
        "pinocchio-mjcf-root-pose", "pinocchio", "4.1", lambda v: _version(v) < (4, 2),
        ("placement",), "pinocchio issue 2782, fixed upstream by pull request 2934",
        "tests/test_defects.py::test_pinocchio_drops_a_fixed_root_body_pose", _root_pose),
    ParserDefect(
        "pinocchio-mjcf-geom-mass", "pinocchio", "4.1", lambda v: _version(v) < (4, 2),
        INERTIAL, "no upstream report known to zrp",
        "tests/test_defects.py::test_pinocchio_ignores_a_mesh_geom_mass", _geom_mass),
    ParserDefect(
        "drake-mjcf-default-class", "drake", "1.51", lambda v: _version(v) < (1, 52),
        ("axis",), "no upstream report known to zrp",
        "tests/test_defects.py::test_drake_loses_joint_defaults_through_a_class_without_joint",
        _default_class),
)


def recognise(ctx: Context, kind: str) -> str | None:
    """The message of the known defect whose signature ``ctx`` shows (for an engine of registry
    name ``kind``), naming the defect, the library's version and the upstream reference; ``""``
    where the defect is said under another of its differences; or None."""
    for defect in DEFECTS:
        if defect.engine != kind or ctx.difference.quantity not in defect.quantities \
                or not defect.affects(ctx.engine.version):
            continue
        message = defect.explain(ctx)
        if message == "":
            return message
        if message:
            return (f"{message} (known parser defect {defect.id}, {defect.engine} "
                    f"{defect.versions}; {defect.reference})")
    return None
