"""ZRP <-> MJCF, and the exact MuJoCo model of an arm.

Writing (:func:`to_mjcf`): the same tree as the URDF, in SI, with the arm's names: a fixed body
``arm.base_link`` at the world's origin (none when it is ``world``, MuJoCo's own name for it);
body ``arm.link_names[k-1]`` (the link joint k moves, by default ``link{k+1}``) has its frame
at the joint centre, base-aligned at the zero position, with the ``hinge`` or ``slide`` joint k
at its origin along u_0k and an explicit ``<inertial pos=c mass fullinertia>``; a massless body
``arm.tip_link`` with a site of the same name carries the tool frame (x = u_0t, z = u_0a). The
compiler is told everything it would otherwise default: ``angle="radian"``,
``inertiafromgeom="false"``, ``autolimits="false"``; gravity is set; contacts are off;
stiffness is zero, and armature, damping and friction loss are the arm's passive terms (joint
``armature``, ``damping``, ``frictionloss``; zero unless the arm has them), so that the model's
rigid-body dynamics is exactly the arm's. Limits are written (``limited="true" range=...``)
where known, unless ``limits=False``.

Where MuJoCo's compiler refuses an exact arm, the file says so in a comment and
:func:`mujoco_model` compiles it and then restores the exact numbers in the compiled model:

- an inertia violating the triangle inequality (the paper's link 4): the compiler is asked to
  ``balanceinertia``; the exact tensor stays in the file's ``fullinertia``;
- a moving body whose mass or a principal moment is below the compiler's minimum (``mjMINVAL``;
  "mass and inertia of moving bodies must be larger than mjMINVAL"), e.g. a point mass or a
  massless link: a placeholder (mass 1e-6 kg, 1e-9 kg m^2 added to each moment) is written,
  and the exact mass and inertia are recorded as
  ``<custom><numeric name="zrp.exact.BODY" data="mass ixx iyy izz ixy ixz iyz"/></custom>``
  (base axes), which :func:`from_mjcf` reads back.

A massless link (mass and inertia exactly 0) that has another link after it is written exactly
instead: its joint goes into the next link's body, ahead of that link's own joint, with the joint
centre as the joint's ``pos``. MuJoCo applies a body's joints one after the other, each moving
the later joints' axes and anchors, which is a serial chain with massless links between the
joints. :func:`from_mjcf` reads such bodies back as massless links (mass centre at the joint
centre, since a massless link has none).

A prismatic joint's collar on the moved link (``distal``) is recorded as
``<custom><text name="zrp.collar.JOINT" data="distal"/></custom>``.

Reading (:func:`from_mjcf`): MuJoCo's own compiler (``MjSpec``) compiles the file and the
compiled model is read at ``qpos0``: the zero position is the model as written, and q is
``qpos - qpos0`` (zero unless a joint has ``ref``). Then :mod:`zrp.converters.tree` walks the chain.
"""

from __future__ import annotations

import contextlib
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from zrp.arm import Arm
from zrp.errors import ModelError, one_line
from zrp.io import utf8
from zrp.robot import Geom, Robot

from .tree import (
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
    principal_axes,
    read_limit,
    read_source,
    rigid,
    robot_from_tree,
    triangle_notes,
    write_limit,
)

#: MuJoCo's name of its world body
WORLD = "world"
#: custom text naming the collar of a prismatic joint: ``COLLAR_TEXT + joint name``
COLLAR_TEXT = "zrp.collar."
#: custom numeric with the exact mass and inertia of a body written with a placeholder:
#: ``EXACT_NUMERIC + body name``, data ``mass ixx iyy izz ixy ixz iyz``
EXACT_NUMERIC = "zrp.exact."
#: the arm's passive terms (:data:`zrp.arm.PASSIVE`) -> MJCF joint attribute (the compiled
#: model's array is ``"dof_" + attribute``)
MJCF_PASSIVE = {"armature": "armature", "damping": "damping", "friction": "frictionloss"}

# A moving body needs mass and principal moments above mjMINVAL = 1e-15 (MuJoCo's compiler);
# below this (with a margin for its own eigen-decomposition round-off) a placeholder is written.
_MIN_MASS = 1e-14
_MIN_MOMENT = 1e-14
_MOMENT_RTOL = 1e-12
# Placeholder mass (kg) and moment (kg m^2) for such bodies: far above MuJoCo's minimum and
# small beside any real link; mujoco_model() replaces them by the exact values.
PLACEHOLDER_MASS = 1e-6
PLACEHOLDER_MOMENT = 1e-9
# Triangle inequality margin, relative to the trace, below which the compiler is asked to
# balance (MuJoCo's eigen-decomposition may put an inertia at the limit just over it).
_TRIANGLE_MARGIN = 1e-12


@dataclass
class _Body:
    """A body of the MJCF being written."""

    name: str
    link: int  # arm index j of the link it carries (its last joint)
    joints: list[int]  # arm indices of its joints, in order
    pos: np.ndarray  # body frame origin in the parent body's frame
    mass: float  # as written
    inertia: np.ndarray  # as written
    placeholder: bool = False
    balanced: bool = False
    notes: list[str] = field(default_factory=list)


def _is_zero_link(arm: Arm, j: int) -> bool:
    return arm.mass[j] == 0.0 and not np.any(arm.inertia[j])


def _plan(arm: Arm) -> list[_Body]:
    """The bodies of the arm's MJCF (arm in SI)."""
    names = link_names(arm)[1]
    centres = arm.joint_centres
    bodies: list[_Body] = []
    pending: list[int] = []
    parent_origin = np.zeros(3)
    for j in range(arm.n):
        if _is_zero_link(arm, j) and j < arm.n - 1:
            pending.append(j)  # exact: goes into the next body ahead of its joint
            continue
        joints = pending + [j]
        pending = []
        mass, inertia = float(arm.mass[j]), arm.inertia[j].copy()
        moments = np.linalg.eigvalsh(inertia)
        body = _Body(names[j], j, joints, centres[j] - parent_origin, mass, inertia)
        tiny = _MIN_MOMENT + _MOMENT_RTOL * max(moments.sum(), 0.0)
        if mass < _MIN_MASS or moments[0] < tiny:
            body.placeholder = True
            body.mass = max(mass, PLACEHOLDER_MASS)
            body.inertia = inertia + PLACEHOLDER_MOMENT * np.eye(3)
            body.notes.append(
                f"link {j + 2} (joint {arm.joint_names[j]!r}): mass {mass:.6g} kg, principal "
                f"moments {', '.join(f'{x:.6g}' for x in moments)} kg m^2 are below what "
                f"MuJoCo's compiler accepts for a moving body; written with a placeholder "
                f"(mass >= {PLACEHOLDER_MASS:g} kg, {PLACEHOLDER_MOMENT:g} kg m^2 added to each "
                f"moment)"
            )
        a, b, c = np.linalg.eigvalsh(body.inertia)
        if a + b < c + _TRIANGLE_MARGIN * (a + b + c):
            body.balanced = True
            body.notes.append(
                f"link {j + 2} (joint {arm.joint_names[j]!r}): principal moments "
                f"{a:.6g} + {b:.6g} < {c:.6g} (violating or at the limit of the triangle "
                f"inequality); written as it is, compiled with balanceinertia"
            )
        for k in joints[:-1]:
            body.notes.append(
                f"link {k + 2} (joint {arm.joint_names[k]!r}) is massless: its joint is in body "
                f"{body.name!r} ahead of joint {arm.joint_names[j]!r} (exact)"
            )
        bodies.append(body)
        parent_origin = centres[j]
    return bodies


def _joint_terms(attrs: dict, si, j: int, limits: bool = True) -> dict:
    """Joint j's limits (where known, unless ``limits`` is off) and passive terms, of an arm
    or robot in SI, added to its MJCF attributes."""
    lo, hi = si.limits[j]
    if limits and (np.isfinite(lo) or np.isfinite(hi)):
        attrs.update(limited="true", range=f"{fmt(write_limit(lo))} {fmt(write_limit(hi))}")
    else:
        attrs["limited"] = "false"
    attrs.update({attr: fmt(getattr(si, fld)[j]) for fld, attr in MJCF_PASSIVE.items()
                  if getattr(si, fld)[j]})
    return attrs


def _write(arm: Arm, limits: bool) -> tuple[str, list[_Body]]:
    si = arm.to_si()
    check_names(si, "MJCF")
    plan = _plan(si)
    centres = si.joint_centres
    root = ET.Element("mujoco", model=si.name or "arm")
    root.append(ET.Comment(
        f" {si.name}: written by zrp from its zero reference position description, SI units "
        f"(m, kg, kg m^2, rad). Every body frame sits at its joint centre, base-aligned at the "
        f"zero position; explicit inertials at the mass centres; no contacts; armature, damping "
        f"and friction loss as the arm has them: the rigid-body dynamics is exactly the arm's. "
    ))
    balanced = [b for b in plan if b.balanced]
    if balanced:
        for msg in triangle_notes(si):
            root.append(ET.Comment(f" {msg} "))
        root.append(ET.Comment(
            " MuJoCo's compiler refuses such an inertia, so it is asked to balance it "
            "(balanceinertia): a model compiled from this file has the balanced inertia of "
            + ", ".join(repr(b.name) for b in balanced)
            + ". zrp.converters.mujoco_model(arm) compiles it and restores the exact inertia "
            "written here in the compiled model. "
        ))
    for b in plan:
        if b.placeholder:
            root.append(ET.Comment(
                f" {b.notes[0]}. zrp.converters.mujoco_model(arm) restores the exact values in the "
                f"compiled model. "
            ))
    compiler = {"angle": "radian", "inertiafromgeom": "false", "autolimits": "false"}
    if balanced:
        compiler["balanceinertia"] = "true"
    ET.SubElement(root, "compiler", compiler)
    option = ET.SubElement(root, "option", gravity=fmt_vec(si.gravity))
    ET.SubElement(option, "flag", contact="disable")
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "joint", armature="0", damping="0", frictionloss="0", stiffness="0")
    distal = [si.joint_names[j] for j in range(si.n) if si.prismatic[j] and si.distal[j]]
    placeholders = [b for b in plan if b.placeholder]
    if distal or placeholders:
        custom = ET.SubElement(root, "custom")
        for name in distal:
            ET.SubElement(custom, "text", name=COLLAR_TEXT + name, data="distal")
        for b in placeholders:
            I = si.inertia[b.link]
            ET.SubElement(custom, "numeric", name=EXACT_NUMERIC + b.name, data=fmt_vec(
                [si.mass[b.link], I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]))
    parent = ET.SubElement(root, "worldbody")
    if si.base_link != WORLD:
        parent = ET.SubElement(parent, "body", name=si.base_link)
        ET.SubElement(parent, "inertial", pos="0 0 0", mass="0", diaginertia="0 0 0")
    for b in plan:
        body = ET.SubElement(parent, "body", name=b.name, pos=fmt_vec(b.pos))
        origin = centres[b.link]
        for j in b.joints:
            attrs = {
                "name": si.joint_names[j],
                "type": "slide" if si.prismatic[j] else "hinge",
                "pos": fmt_vec(centres[j] - origin),
                "axis": fmt_vec(si.axes[j]),
            }
            ET.SubElement(body, "joint", _joint_terms(attrs, si, j, limits))
        I = b.inertia
        ET.SubElement(body, "inertial", pos=fmt_vec(si.c[b.link]), mass=fmt(b.mass),
                      fullinertia=fmt_vec([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]))
        parent = body
    R = si.hand_rotation
    hand = ET.SubElement(parent, "body", name=si.tip_link, pos=fmt_vec(si.b[-1]),
                         xyaxes=fmt_vec(np.concatenate([R[:, 0], R[:, 1]])))
    hand.append(ET.Comment(" the tool frame: x = u_0t, z = u_0a, at the hand point h "))
    # massless, said explicitly: Pinocchio's MJCF parser wants an inertial or a geom per body
    ET.SubElement(hand, "inertial", pos="0 0 0", mass="0", diaginertia="0 0 0")
    ET.SubElement(hand, "site", name=si.tip_link)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n", plan


def to_mjcf(arm: Arm, *, limits: bool = True) -> str:
    """The arm as MJCF text, in SI units (see the module docstring for the layout).

    Args:
        arm: the arm (any units; written in SI).
        limits: write the known joint limits (``limited="true" range=...``); with ``False``
            every joint is unlimited, as dynamics comparisons want.

    Raises:
        ModelError: duplicate joint names.
    """
    return _write(arm, limits)[0]


# -- MuJoCo's warnings -----------------------------------------------------------------------


@contextlib.contextmanager
def mujoco_warnings() -> Iterator[list[str]]:
    """Collect MuJoCo's warnings (``mju_warning``) in a list instead of letting MuJoCo print
    them and append them to ``MUJOCO_LOG.TXT`` in the working directory.

    MuJoCo's handler is process-wide; the previous one is put back on exit.

    >>> with mujoco_warnings() as said:
    ...     pass
    >>> said
    []
    """
    import mujoco

    said: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(said.append)
    try:
        yield said
    finally:
        mujoco.set_mju_user_warning(previous)


def _find_nan(data: bytes) -> str | None:
    """``"<body name='l2'> attribute mass='nan' (line 14)"``: the first attribute of an MJCF
    text holding a NaN, for the message MuJoCo's own warning cannot give (it names no element).
    None when the text itself has none (it may come from an included file)."""
    from lxml import etree

    try:
        root = etree.fromstring(data, etree.XMLParser(resolve_entities=False, no_network=True))
    except etree.XMLSyntaxError:
        return None
    for el in root.iter():
        if not isinstance(el.tag, str):
            continue
        for attr, value in el.attrib.items():
            if any(tok.lower().lstrip("+-") == "nan" for tok in value.split()):
                name = el.get("name")
                label = f"<{el.tag} name={name!r}>" if name else f"<{el.tag}>"
                return f"{label} attribute {attr}={value!r} (line {el.sourceline})"
    return None


# -- the exact MuJoCo model ------------------------------------------------------------------


class MujocoModel(NamedTuple):
    """:func:`mujoco_model`'s result: the compiled model (tool frame: body and site ``hand``)
    and what was done to make it exact."""

    model: object  # mujoco.MjModel
    notes: list[str]


def mujoco_model(arm: Arm, *, limits: bool = True) -> MujocoModel:
    """MuJoCo's compiled model of ``to_mjcf(arm)``, with the arm's exact mass properties.

    Every link body's ``body_mass``, ``body_ipos``, and the principal moments and axes of the
    exact inertia tensor (``body_inertia``, ``body_iquat``) are set in the compiled model, and
    its ``body_sameframe`` flag is cleared, for three reasons:

    - bodies the compiler refuses (see the module docstring) were compiled with a balanced
      inertia or a placeholder;
    - the compiler flags an inertial frame that is within a small tolerance of the body frame as
      the same frame (``body_sameframe``), and MuJoCo's kinematics then ignores ``body_iquat``
      (and ``body_ipos``): a product of inertia of 2e-9 relative was seen to vanish that way;
    - with the flag left set, restored values would be ignored for the same reason.

    ``mj_setConst`` recomputes the derived constants (``body_subtreemass``, ...). The flags
    ``body_simple``/``dof_simplenum`` (shortcuts chosen for the compiled inertias) are cleared
    before it (it refuses a "simple" body whose frames no longer agree) and ``body_sameframe``
    after it too (it derives the flag anew, with the compiler's tolerance).

    Args:
        arm: the arm (any units; the model is SI).
        limits: as for :func:`to_mjcf`.

    Returns:
        ``(model, notes)``; the notes say what was balanced or replaced and restored.
    """
    import mujoco

    xml, plan = _write(arm, limits)
    try:
        with mujoco_warnings() as said:  # e.g. a nearly singular mass matrix at qpos0
            model = mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:  # pragma: no cover - the writer's job is to avoid this
        raise ModelError(f"{arm.source}: MuJoCo refuses the MJCF written for it: "
                         f"{one_line(exc)}") from None
    si = arm.to_si()
    notes = [f"MuJoCo's compiler warned: {w}" for w in dict.fromkeys(said)]
    exact = {}
    for b in plan:
        fixes = int(b.placeholder) + int(b.balanced)
        if fixes:
            notes.append(f"{'; '.join(b.notes[:fixes])}; the compiled model's mass properties "
                         f"of body {b.name!r} were restored to the exact values")
        notes.extend(b.notes[fixes:])  # massless links merged into the body: exact
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b.name)
        exact[i] = (si.mass[b.link], si.c[b.link], si.inertia[b.link])  # body axes = base axes
    notes.extend(f"MuJoCo warned: {w}" for w in set_mass_properties(model, exact))
    notes.append("every link's mass, mass centre and inertia (principal moments and axes of the "
                 "exact tensor) were set in the compiled model, body_sameframe cleared")
    return MujocoModel(model, notes)


def set_mass_properties(model, exact: dict) -> list[str]:
    """Set bodies' mass properties in a compiled MuJoCo model (in place), bypassing the
    compiler's limits (see :func:`mujoco_model` for why each step is needed).

    Args:
        model: the compiled ``mujoco.MjModel``.
        exact: body id -> (mass, mass centre, inertia tensor about it), in the body's frame.

    Returns:
        what MuJoCo warned about while recomputing the derived constants (``mj_setConst``).
    """
    import mujoco

    patched = list(exact)
    for i, (mass, com, inertia) in exact.items():
        moments, axes = principal_axes(np.asarray(inertia, dtype=float))
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, axes.ravel())
        model.body_mass[i] = mass
        model.body_ipos[i] = com
        model.body_inertia[i] = np.maximum(moments, 0.0)
        model.body_iquat[i] = quat

    def clear_flags():
        model.body_sameframe[patched] = int(mujoco.mjtSameFrame.mjSAMEFRAME_NONE)
        model.body_simple[patched] = 0
        model.dof_simplenum[:] = 0

    clear_flags()  # mj_setConst refuses a body flagged simple whose frames no longer agree
    with mujoco_warnings() as said:
        mujoco.mj_setConst(model, mujoco.MjData(model))
    clear_flags()  # mj_setConst derives body_sameframe anew, with the compiler's tolerance
    return list(dict.fromkeys(said))


# -- reading --------------------------------------------------------------------------------


def _compile(source):
    """(spec, model, source name) of an MJCF path or text, compiled by MuJoCo.

    Raises:
        ModelError: MuJoCo refuses the file, or it holds a NaN (which MuJoCo compiles with
            only a warning); the message names the attribute where it can.
    """
    data, src, directory = read_source(source)
    utf8(data, src)  # MuJoCo's parser reads UTF-8 only, and its names would not decode
    refused = None
    with mujoco_warnings() as said:
        try:
            spec, model = _compile_spec(data, src, directory)
        except ValueError as exc:
            refused = one_line(exc)
        except UnicodeDecodeError as exc:
            raise ModelError(f"{src}: not text: {exc}") from None
    if any("NaN" in w for w in said):  # the cause of whatever else went wrong
        where = _find_nan(data)
        raise ModelError(f"{src}: {where}: not a number" if where else
                         f"{src}: MuJoCo found a NaN in it (in an included file?)")
    if refused is not None:
        raise ModelError(f"{src}: MuJoCo cannot compile it: {refused}")
    return spec, model, src


def _compile_spec(data: bytes, src: str, directory: str | None):
    """MuJoCo's spec and compiled model of MJCF text (``src``: its file, if any)."""
    import mujoco

    if src != "<string>" and src.lower().endswith(".xml"):
        spec = mujoco.MjSpec.from_file(src)  # assets and includes relative to the file
    else:  # MuJoCo reads files by extension and knows no .mjcf
        spec = mujoco.MjSpec.from_string(data.decode())
        if directory is not None:
            for attr in ("meshdir", "texturedir"):
                value = getattr(spec, attr) or ""
                if not Path(value).is_absolute():
                    setattr(spec, attr, str(Path(directory) / value))
    return spec, spec.compile()


def mjcf_tree(source):
    """A compiled MJCF model as a tree of bodies at ``qpos0`` (world frame).

    Returns:
        (bodies, model name, gravity, source name, notes, model, body names, joint ids by
        the names the bodies' joints carry).
    """
    import mujoco

    spec, m, src = _compile(source)
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    mujoco.mj_kinematics(m, d)
    collars = {}
    for t in range(m.ntext):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_TEXT, t) or ""
        if name.startswith(COLLAR_TEXT):
            adr, size = m.text_adr[t], m.text_size[t]
            collars[name[len(COLLAR_TEXT):]] = bytes(m.text_data[adr:adr + size - 1]).decode()
    recorded = {}  # body name -> (mass, inertia in body axes) written as a placeholder
    for k in range(m.nnumeric):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_NUMERIC, k) or ""
        adr, size = m.numeric_adr[k], m.numeric_size[k]
        if name.startswith(EXACT_NUMERIC) and size == 7:
            mass, ixx, iyy, izz, ixy, ixz, iyz = m.numeric_data[adr:adr + 7]
            recorded[name[len(EXACT_NUMERIC):]] = (float(mass), np.array(
                [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]))
    names = [m.body(i).name or f"<body {i}>" for i in range(m.nbody)]
    # Mass properties from the compiled model's stored values (body_ipos, body_iquat,
    # body_inertia), not from d.xipos/d.ximat: the kinematics skips body_iquat and body_ipos of a
    # body flagged body_sameframe, which the compiler sets within a tolerance.
    com_world, inertia_world = compiled_mass(m, d)
    notes = []
    if not spec.compiler.fusestatic:
        # An explicit fullinertia is exact in the file; the compiled principal moments and axes
        # are its eigen-decomposition (or, with balanceinertia, a balanced substitute).
        for sb in spec.bodies:
            full = np.asarray(sb.fullinertia, dtype=float)
            if not sb.explicitinertial or not np.isfinite(full[0]) or sb.name not in names:
                continue
            i = names.index(sb.name)
            ixx, iyy, izz, ixy, ixz, iyz = full
            F = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
            R = d.xmat[i].reshape(3, 3)
            exact = R @ F @ R.T
            scale = max(np.abs(exact).max(), 1e-300)
            moments = np.linalg.eigvalsh(F)
            if np.abs(exact - inertia_world[i]).max() <= 1e-6 * scale:
                inertia_world[i] = exact
            elif spec.compiler.balanceinertia and moments[0] + moments[1] < moments[2]:
                inertia_world[i] = exact
                notes.append(f"body {sb.name!r}: MuJoCo's compiler balanced its inertia "
                             f"(balanceinertia); the file's exact fullinertia was used")
    masses = m.body_mass.astype(float)
    for body, (mass, F) in recorded.items():
        if body in names:
            i = names.index(body)
            R = d.xmat[i].reshape(3, 3)
            masses[i], inertia_world[i] = mass, R @ F @ R.T
            notes.append(f"body {body!r}: the placeholder mass and inertia MuJoCo's compiler "
                         f"needs were replaced by the exact ones of <numeric "
                         f"name='{EXACT_NUMERIC}{body}'>")
    bodies, joint_ids = compiled_tree(m, d, masses, com_world, inertia_world, collars)
    notes += _read_geoms(spec, m, d, src, bodies)
    gravity = np.array(m.opt.gravity, dtype=float)
    if m.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_GRAVITY):
        gravity = np.zeros(3)
    return bodies, spec.modelname or "arm", gravity, src, notes, m, names, joint_ids


def _read_geoms(spec, m, d, src: str, bodies: list[TreeBody]) -> list[str]:
    """Put the compiled model's geoms on their bodies (:class:`zrp.robot.Geom`, world
    coordinates at ``qpos0``), and say what has no Geom kind (planes, ellipsoids, ...).

    Sizes and poses are the compiled ones (``fromto`` and defaults applied); a mesh geom's
    pose is the file's, not the compiled one, which MuJoCo moves to the mesh's own inertial
    frame (``mesh_pos``, ``mesh_quat``). A geom that touches nothing (``contype`` and
    ``conaffinity`` 0) is visual, any other collision; the colour is its material's, else its
    own."""
    import mujoco

    from .tree import resolve_mesh

    kinds = {int(mujoco.mjtGeom.mjGEOM_BOX): "box", int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
             int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
             int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule", int(mujoco.mjtGeom.mjGEOM_MESH): "mesh"}
    here = str(Path(src).parent) if not src.startswith("<") else None
    other = []
    for k in range(m.ngeom):
        kind = kinds.get(int(m.geom_type[k]))
        if kind is None:
            other.append(mujoco.mjtGeom(int(m.geom_type[k])).name[7:].lower())
            continue
        T = rigid(d.geom_xmat[k].reshape(3, 3), d.geom_xpos[k])
        mesh, scale = None, np.ones(3)
        if kind == "mesh":
            i = int(m.geom_dataid[k])
            R = np.zeros(9)
            mujoco.mju_quat2Mat(R, m.mesh_quat[i])
            offset = rigid(R.reshape(3, 3), m.mesh_pos[i])
            T = T @ rigid(offset[:3, :3].T, -offset[:3, :3].T @ offset[:3, 3])
            sm = spec.meshes[i]
            mesh = resolve_mesh(str(Path(spec.meshdir or "") / sm.file), here)
            scale = np.asarray(sm.scale, dtype=float)
        size = np.asarray(m.geom_size[k], dtype=float)
        size = {"box": 2 * size, "sphere": size[:1], "cylinder": size[:2] * (1, 2),
                "capsule": size[:2] * (1, 2), "mesh": np.zeros(0)}[kind]
        mat = int(m.geom_matid[k])
        rgba = m.mat_rgba[mat] if mat >= 0 else m.geom_rgba[k]
        visual = m.geom_contype[k] == 0 and m.geom_conaffinity[k] == 0
        bodies[int(m.geom_bodyid[k])].geoms.append(Geom(
            bodies[int(m.geom_bodyid[k])].name, kind, size, T[:3, 3].copy(), T[:3, :3].copy(),
            "visual" if visual else "collision", mesh, scale,
            tuple(float(x) for x in rgba), m.geom(k).name or None))
    return [f"geoms with no place in the robot's geometry left out: {', '.join(other)}"] \
        if other else []


def compiled_mass(m, d) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Each body's mass centre and inertia about it in world axes, at the kinematics in ``d``,
    from the compiled model's stored values (``body_ipos``, ``body_iquat``, ``body_inertia``)."""
    import mujoco

    com_world, inertia_world = [], []
    for i in range(m.nbody):
        R = d.xmat[i].reshape(3, 3)
        Q = np.zeros(9)
        mujoco.mju_quat2Mat(Q, m.body_iquat[i])
        Ri = R @ Q.reshape(3, 3)
        com_world.append(d.xpos[i] + R @ m.body_ipos[i])
        inertia_world.append(Ri @ np.diag(m.body_inertia[i]) @ Ri.T)
    return com_world, inertia_world


def compiled_tree(m, d, masses, com_world, inertia_world, collars=None
                  ) -> tuple[list[TreeBody], dict[str, int]]:
    """The bodies of a compiled model at the kinematics in ``d`` (world frame), with the given
    mass properties per body (``masses``, ``com_world``, ``inertia_world``), and the joint ids by
    the names the bodies' joints carry. What MuJoCo computes with, read from its own arrays:
    ``jnt_type``, ``xaxis``, ``xanchor``, ``jnt_range``, ``body_parentid``, ``xpos``, ``xmat``."""
    import mujoco

    collars = collars or {}
    kinds = {
        int(mujoco.mjtJoint.mjJNT_HINGE): "revolute",
        int(mujoco.mjtJoint.mjJNT_SLIDE): "prismatic",
        int(mujoco.mjtJoint.mjJNT_BALL): "ball",
        int(mujoco.mjtJoint.mjJNT_FREE): "free",
    }
    names = [m.body(i).name or f"<body {i}>" for i in range(m.nbody)]
    bodies = []
    joint_ids = {}
    for i in range(m.nbody):
        joints = []
        adr = m.body_jntadr[i]
        for jid in range(adr, adr + m.body_jntnum[i]) if adr >= 0 else ():
            jname = m.joint(jid).name or f"<joint {jid}>"
            joint_ids[jname] = jid
            kind = kinds[int(m.jnt_type[jid])]
            limits = (-np.inf, np.inf)
            if kind in ("revolute", "prismatic") and m.jnt_limited[jid]:
                q0 = m.qpos0[m.jnt_qposadr[jid]]
                lo, hi = read_limit(*m.jnt_range[jid])
                limits = (lo - q0, hi - q0)
            dof = m.jnt_dofadr[jid]
            joints.append(TreeJoint(
                name=jname, kind=kind, axis=d.xaxis[jid].copy(), anchor=d.xanchor[jid].copy(),
                element=f"joint {jname!r} (in body {names[i]!r})", limits=limits,
                distal=collars.get(jname) == "distal",
                # (a ball or free joint's several dofs: its first; it is refused on a chain)
                **{f: float(getattr(m, "dof_" + attr)[dof]) for f, attr in MJCF_PASSIVE.items()},
            ))
        bodies.append(TreeBody(
            name=names[i],
            parent=-1 if i == 0 else int(m.body_parentid[i]),
            frame=rigid(d.xmat[i].reshape(3, 3), d.xpos[i]),
            element=f"body {names[i]!r}",
            joints=joints,
            inertial=Inertial(float(masses[i]), com_world[i], inertia_world[i]),
        ))
    return bodies, joint_ids


def _dropped(m, joints, joint_ids, bodies, names: list[str]) -> list[str]:
    """What the ZRP description has no place for among these joints and bodies: stiffness,
    gravity compensation (armature, damping and friction loss are the joints' passive terms)."""
    dropped = [f"stiffness {m.jnt_stiffness[jid]:.6g} of joint {joints[k]!r}"
                for k, jid in enumerate(joint_ids) if m.jnt_stiffness[jid] != 0]
    dropped += [f"gravity compensation of body {b!r}" for b in bodies
                if m.body_gravcomp[names.index(b)] != 0]
    return dropped


def _check_dropped(m, chain: Chain, names: list[str], joint_ids: list[int], src: str) -> None:
    """Warn about what the ZRP description cannot hold; refuse loops through the chain."""
    import mujoco

    group = {}
    for k, bodies in enumerate(chain.links):
        for b in bodies:
            group[b] = k
    dropped = _dropped(m, chain.joints, joint_ids, group, names)
    if dropped:
        warnings.warn(f"{src}: the ZRP description has no place for: {'; '.join(dropped)}; "
                      f"dropped", ConversionWarning, stacklevel=5)
    in_chain = set(joint_ids)
    for e in range(m.neq):
        if not m.eq_active0[e]:
            continue
        ename = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_EQUALITY, e) or f"<equality {e}>"
        etype = int(m.eq_type[e])
        if etype == int(mujoco.mjtEq.mjEQ_JOINT):
            ids = [i for i in (m.eq_obj1id[e], m.eq_obj2id[e]) if i >= 0]
            coupled = [chain.joints[joint_ids.index(i)] for i in ids if i in in_chain]
        elif etype == int(mujoco.mjtEq.mjEQ_TENDON):
            coupled = []
            for t in (m.eq_obj1id[e], m.eq_obj2id[e]):
                if t < 0:
                    continue
                for w in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t]):
                    jid = m.wrap_objid[w]
                    if m.wrap_type[w] == int(mujoco.mjtWrap.mjWRAP_JOINT) and jid in in_chain:
                        coupled.append(chain.joints[joint_ids.index(jid)])
        elif etype in (int(mujoco.mjtEq.mjEQ_CONNECT), int(mujoco.mjtEq.mjEQ_WELD)):
            ends = []
            for obj in (m.eq_obj1id[e], m.eq_obj2id[e]):
                body = 0 if obj < 0 else obj
                if int(m.eq_objtype[e]) == int(mujoco.mjtObj.mjOBJ_SITE) and obj >= 0:
                    body = m.site_bodyid[obj]
                ends.append(group.get(names[body], -1))
            if ends[0] != ends[1]:
                raise ModelError(
                    f"{src}: equality constraint {ename!r} joins two bodies that move "
                    f"differently along the chain: it closes a loop, and zrp describes serial "
                    f"chains"
                )
            continue
        else:
            continue
        if coupled:
            raise ModelError(
                f"{src}: equality constraint {ename!r} couples chain joint {coupled[0]!r}; the "
                f"joints of a ZRP arm are independent"
            )


def _world_base(bodies: list[TreeBody]) -> str | None:
    """The one body fixed at the world's origin that everything else hangs from (the base
    link :func:`to_mjcf` writes), or None: the world's frame under the name the file gives it."""
    top = [b for b in bodies if b.parent == 0]
    if len(top) == 1 and not top[0].joints and np.array_equal(top[0].frame, np.eye(4)):
        return top[0].name
    return None


def _kinematics(m):
    """MuJoCo's data at ``qpos0`` (the zero position), kinematics computed."""
    import mujoco

    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    mujoco.mj_kinematics(m, d)
    return d


def import_mjcf(source, *, base_body: str | None = None, tip_body: str | None = None,
                base_link: str | None = None, tip_link: str | None = None) -> tuple[Arm, Chain]:
    """:func:`from_mjcf` that also returns the chain it found."""
    base = base_body if base_body is not None else base_link
    tip = tip_body if tip_body is not None else tip_link
    return _import_chain(mjcf_tree(source), base, tip)


def _import_chain(tree, base: str | None, tip: str | None) -> tuple[Arm, Chain]:
    """:func:`import_mjcf` of a compiled :func:`mjcf_tree`."""
    import mujoco

    bodies, name, gravity, src, notes, m, names, joint_ids = tree
    if base is None:
        base = _world_base(bodies)
    tip_frame = tip_name = None
    if tip is not None and tip not in names:
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, tip)
        if site >= 0:
            d = _kinematics(m)
            tip_frame = rigid(d.site_xmat[site].reshape(3, 3), d.site_xpos[site])
            tip, tip_name = names[m.site_bodyid[site]], tip
    arm, chain = arm_from_tree(bodies, base=base, tip=tip, name=name, gravity=gravity,
                               source=src, kind="body", tip_frame=tip_frame, tip_name=tip_name,
                               notes=tuple(notes))
    _check_dropped(m, chain, names, [joint_ids[j] for j in chain.joints], src)
    return arm, chain


def import_robot_mjcf(source) -> tuple[Robot, tuple[str, ...]]:
    """:func:`robot_from_mjcf` that also returns the notes on what was done."""
    return _import_robot(mjcf_tree(source))


def _import_robot(tree) -> tuple[Robot, tuple[str, ...]]:
    """:func:`import_robot_mjcf` of a compiled :func:`mjcf_tree`."""
    import mujoco

    bodies, name, gravity, src, notes, m, names, joint_ids = tree
    d = _kinematics(m)
    sites = tuple((m.site(k).name, int(m.site_bodyid[k]),
                   rigid(d.site_xmat[k].reshape(3, 3), d.site_xpos[k]))
                  for k in range(m.nsite) if m.site(k).name)
    robot, notes = robot_from_tree(bodies, name=name, gravity=gravity, source=src, kind="body",
                                   base=_world_base(bodies), sites=sites, notes=tuple(notes))
    joints = list(robot.joint_names)
    dropped = _dropped(m, joints, [joint_ids[j] for j in joints], names, names)
    mimics = []
    for e in range(m.neq):
        mm = _mimic(m, e)
        if mm is not None and {mm.joint, mm.leader} <= set(joints):
            mimics.append(mm)
        elif m.eq_active0[e]:
            ename = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_EQUALITY, e) or f"<equality {e}>"
            kind = mujoco.mjtEq(int(m.eq_type[e])).name[5:].lower()
            dropped.append(f"equality constraint {ename!r} ({kind})")
    if dropped:
        warnings.warn(f"{src}: the ZRP description has no place for: {'; '.join(dropped)}; "
                      f"dropped", ConversionWarning, stacklevel=3)
    if mimics:
        robot = robot.replace(mimics=tuple(mimics))
        notes = (*notes, "joint equalities kept as mimics, independent joints for the "
                 "dynamics: " + ", ".join(f"{mm.joint} (mimics {mm.leader})" for mm in mimics))
    return robot, notes


def _mimic(m, e: int):
    """Equality ``e`` as a :class:`zrp.robot.Mimic` (an active joint equality of two joints,
    linear: q1 = offset + multiplier q2), else None."""
    import mujoco

    from zrp.robot import Mimic

    if not m.eq_active0[e] or int(m.eq_type[e]) != int(mujoco.mjtEq.mjEQ_JOINT) or \
            m.eq_obj2id[e] < 0 or np.any(m.eq_data[e][2:5]):
        return None
    offset, multiplier = (float(x) for x in m.eq_data[e][:2])
    return Mimic(m.joint(int(m.eq_obj1id[e])).name, m.joint(int(m.eq_obj2id[e])).name,
                 multiplier, offset)


def robot_from_mjcf(source) -> Robot:
    """The whole MJCF model as a :class:`zrp.Robot` (SI), read at ``qpos0`` as
    :func:`from_mjcf` reads a chain.

    The rules are :func:`zrp.converters.tree.robot_from_tree`'s: a body hanging from the
    world with a ``<freejoint>`` is the floating base (its ``qpos`` is the base's pose in the
    world); else the world body, or the one body fixed at the world's origin, is the fixed
    base. Joints in MuJoCo's order; a body with several joints is massless links between
    them; bodies without joints and sites are frames. Armature, damping, friction loss,
    stiffness, gravity compensation and equality constraints are dropped with a
    :class:`ConversionWarning`.

    Raises:
        ModelError: MuJoCo's compiler refuses the file, ball joints, free joints that are not
            the base's.
    """
    return import_robot_mjcf(source)[0]


def read_robot_mjcf(source, *, floating_base: bool = False) -> Robot:
    """:func:`robot_from_mjcf` in the form of the formats' table (an MJCF says itself whether
    its base floats: ``floating_base`` is for a model with a ``<freejoint>``)."""
    robot = robot_from_mjcf(source)
    if floating_base and not robot.floating:
        raise ModelError(f"{robot.source}: floating_base: an MJCF model says itself whether "
                         f"its base floats; add a <freejoint/> to the body hanging from the world")
    return robot


def load_mjcf(source, *, floating_base: bool = False) -> Arm | Robot:
    """What :func:`zrp.load` reads from an MJCF: the arm :func:`from_mjcf` gives when the model
    is one serial chain on a fixed base, else the whole :func:`robot_from_mjcf`.

    Raises:
        ModelError: ``floating_base`` for a model without a free joint (an MJCF says itself
            whether its base floats), or what the readers refuse.
    """
    tree = mjcf_tree(source)
    bodies, src = tree[0], tree[3]
    if floating_base and not any(jt.kind == "free" for b in bodies for jt in b.joints):
        raise ModelError(f"{src}: floating_base: an MJCF model says itself whether its base "
                         f"floats; add a <freejoint/> to the body hanging from the world")
    if is_serial(bodies):
        return _import_chain(tree, None, None)[0]
    return _import_robot(tree)[0]


def from_mjcf(source, *, base_body: str | None = None, tip_body: str | None = None,
              base_link: str | None = None, tip_link: str | None = None) -> Arm:
    """The ZRP arm (SI) of an MJCF model's serial chain of hinge and slide joints.

    The file is compiled by MuJoCo and the compiled model read at ``qpos0`` (the model as
    written): joint anchors (``jnt_pos``, the joint centres) and axes, body mass centres and
    inertias, limits (``jnt_range - qpos0`` where ``jnt_limited``), gravity (``opt.gravity``, or
    zero when disabled), all expressed in the base body's frame. The locking rules are
    :func:`zrp.converters.from_urdf`'s: bodies fixed to the chain are folded into their links,
    branches are locked at ``qpos0`` and lumped; a body with several hinge/slide joints is a
    chain with massless links between its joints. The hand frame is the tip body's frame, or
    a site's frame when ``tip_body`` names a site.

    The chain joints' ``armature``, ``damping`` and ``frictionloss`` are the arm's passive terms
    (``dof_armature``, ``dof_damping``, ``dof_frictionloss``, default classes applied);
    stiffness and gravity compensation, which the ZRP description has no place for, are
    dropped with a :class:`ConversionWarning`.

    Args:
        source: a path, or the MJCF text itself.
        base_body: the body whose frame is the base frame (default: the world body, or the
            one body fixed at the world's origin that everything else hangs from, which is
            the same frame: the base link of a URDF as :func:`to_mjcf` writes it).
        tip_body: the hand body, or a site (default: the only leaf body below the base).
        base_link, tip_link: the same, under the names the URDF importer uses.

    Raises:
        ModelError: MuJoCo's compiler refuses the file (malformed XML, ...), a ball or free
            joint on the chain or in a branch of it, an equality constraint coupling chain
            joints or closing a loop, an ambiguous tip.
    """
    return import_mjcf(source, base_body=base_body, tip_body=tip_body, base_link=base_link,
                       tip_link=tip_link)[0]


def file_notes(arm: Arm) -> list[str]:
    """What :func:`to_mjcf` had to do for MuJoCo's compiler (balanced inertias, placeholders,
    massless links merged into the next body), as the file's comments say."""
    plan = _plan(arm.to_si())
    notes = [note for b in plan for note in b.notes]
    if any(b.balanced or b.placeholder for b in plan):
        notes.append("zrp.converters.mujoco_model restores the exact values in the compiled model")
    return notes


# -- a whole robot ----------------------------------------------------------------------------

#: a Geom's kind -> MuJoCo's geom type, and its sizes as MJCF writes them (half lengths)
MJCF_GEOM = {"box": ("box", 0.5), "cylinder": ("cylinder", (1.0, 0.5)),
             "capsule": ("capsule", (1.0, 0.5)), "sphere": ("sphere", 1.0), "mesh": ("mesh", 1.0)}
#: mesh files MuJoCo's compiler reads (by suffix)
MUJOCO_MESHES = (".stl", ".obj", ".msh")


def _pose(attrs: dict, T: np.ndarray) -> dict:
    """``pos`` and, unless the axes are the parent's, ``xyaxes``: a pose as MJCF writes it."""
    attrs["pos"] = fmt_vec(T[:3, 3])
    if not np.array_equal(T[:3, :3], np.eye(3)):
        attrs["xyaxes"] = fmt_vec(np.concatenate([T[:3, 0], T[:3, 1]]))
    return attrs


def _merged_joints(si: Robot, links) -> dict[int, list[int]]:
    """Massless links between the joints of one MJCF body (named ``f"{body}_{joint}"``, as
    :func:`zrp.converters.tree.robot_from_tree` names them), by the body they lead to: their
    joints are written in that body, ahead of its own, which is exact (MuJoCo applies a body's
    joints one after the other) and what MuJoCo compiles (it refuses a massless moving body)."""
    children: dict[int, list[int]] = {}
    for i, w in enumerate(links[1:], 1):
        children.setdefault(w.parent, []).append(i)

    def bare(i: int) -> bool:
        w = links[i]
        return (i > 0 and w.mass == 0 and not np.any(w.inertia) and not w.frames
                and not w.geoms and len(children.get(i, [])) == 1)

    out: dict[int, list[int]] = {}
    for i in range(1, len(links)):
        if not bare(i) or (links[i].parent >= 0 and bare(links[i].parent)):
            continue  # not the start of a run
        run, end = [], i
        while bare(end):
            run.append(end)
            end = children[end][0]
        owner = links[end].name
        if all(links[k].name == f"{owner}_{si.joint_names[links[k].joint]}" for k in run):
            out[end] = run
    return out


def _write_robot(robot: Robot, directory: str | None) -> tuple[str, list[str]]:
    """:func:`robot_to_mjcf` and notes on what it did."""
    from .tree import mesh_reference, relative, robot_layout

    si = robot.to_si()
    links, notes = robot_layout(si)
    root = ET.Element("mujoco", model=si.name or "robot")
    root.append(ET.Comment(
        f" {si.name}: written by zrp from its zero reference position description, SI units "
        f"(m, kg, kg m^2, rad). Every link is a body, every other named frame a body without "
        f"joints; explicit "
        f"inertials (fullinertia); gravity, limits, armature, damping and friction loss as the "
        f"robot has them. "))
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false",
                  autolimits="false")
    ET.SubElement(root, "option", gravity=fmt_vec(si.gravity))
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "joint", armature="0", damping="0", frictionloss="0", stiffness="0")
    asset = ET.Element("asset")
    custom = ET.Element("custom")
    meshes: dict[tuple, str] = {}
    skipped = []
    for j in range(si.n):
        if si.prismatic[j] and si.distal[j]:
            ET.SubElement(custom, "text", name=COLLAR_TEXT + si.joint_names[j], data="distal")
    parent_el = {-1: ET.SubElement(root, "worldbody")}
    base_world = si.base_link == WORLD and not si.floating
    ahead = _merged_joints(si, links)
    merged = {k for run in ahead.values() for k in run}
    frame_of = {-1: np.eye(4)}  # the frame of the body each link is written in
    for i, w in enumerate(links):
        up = frame_of[w.parent] if i else np.eye(4)
        if i in merged:  # its joint goes into the body it leads to, ahead of that one's own
            parent_el[i], frame_of[i] = parent_el[w.parent], up
            continue
        if i == 0 and base_world:
            body = parent_el[-1]
        else:
            body = ET.SubElement(parent_el[w.parent if i else -1], "body",
                                 _pose({"name": w.name}, relative(up, w.frame)))
        parent_el[i], frame_of[i] = body, w.frame
        if i == 0 and si.floating:
            ET.SubElement(body, "freejoint", name=f"{w.name}_freejoint")
        R, p = w.frame[:3, :3], w.frame[:3, 3]
        for j in [links[k].joint for k in ahead.get(i, [])] + ([w.joint] if w.joint >= 0 else []):
            attrs = {"name": si.joint_names[j], "type": "slide" if si.prismatic[j] else "hinge",
                     "pos": fmt_vec(R.T @ (si.centres[j] - p)), "axis": fmt_vec(R.T @ si.axes[j])}
            ET.SubElement(body, "joint", _joint_terms(attrs, si, j))
        if not (i == 0 and base_world):
            mass, I = w.mass, w.inertia
            moving = i > 0 or si.floating
            moments = np.linalg.eigvalsh(I)
            if moving and (mass < _MIN_MASS or moments[0] < _MIN_MOMENT + _MOMENT_RTOL *
                           max(moments.sum(), 0.0)):
                ET.SubElement(custom, "numeric", name=EXACT_NUMERIC + w.name, data=fmt_vec(
                    [mass, I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]))
                notes.append(f"body {w.name!r}: mass {mass:.6g} kg is below what MuJoCo's "
                             f"compiler accepts for a moving body; written with a placeholder, "
                             f"the exact values in <numeric name='{EXACT_NUMERIC}{w.name}'>")
                mass, I = max(mass, PLACEHOLDER_MASS), I + PLACEHOLDER_MOMENT * np.eye(3)
            ET.SubElement(body, "inertial", pos=fmt_vec(w.com), mass=fmt(mass),
                          fullinertia=fmt_vec([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2],
                                               I[1, 2]]))
        for g in w.geoms:
            kind, half = MJCF_GEOM[g.kind]
            attrs = {"name": g.name} if g.name else {}
            attrs["type"] = kind
            if g.kind == "mesh":
                if Path(g.mesh).suffix.lower() not in MUJOCO_MESHES:
                    skipped.append(g.mesh)
                    continue
                key = (g.mesh, tuple(g.scale))
                if key not in meshes:
                    stem = Path(g.mesh).stem
                    name, k = stem, 1
                    while name in meshes.values():
                        k += 1
                        name = f"{stem}_{k}"
                    meshes[key] = name
                    a = {"name": name, "file": mesh_reference(g.mesh, directory)}
                    if not np.array_equal(g.scale, np.ones(3)):
                        a["scale"] = fmt_vec(g.scale)
                    ET.SubElement(asset, "mesh", a)
                attrs["mesh"] = meshes[key]
            else:
                attrs["size"] = fmt_vec(g.size * np.asarray(half))
            _pose(attrs, rigid(g.rotation, g.position))
            if g.role == "visual":  # seen, never touched
                attrs.update(contype="0", conaffinity="0", group="1")
            else:
                attrs["group"] = "3"
            if g.rgba is not None:
                attrs["rgba"] = fmt_vec(g.rgba)
            ET.SubElement(body, "geom", attrs)
        for f in w.frames:  # a body without joints, as a URDF's fixed link (MuJoCo: massless)
            ET.SubElement(body, "body", _pose({"name": f.name}, rigid(f.rotation, f.position)))
    if si.mimics:
        equality = ET.Element("equality")
        for mm in si.mimics:
            ET.SubElement(equality, "joint", joint1=mm.joint, joint2=mm.leader,
                          polycoef=fmt_vec([mm.offset, mm.multiplier, 0.0, 0.0, 0.0]))
        root.append(equality)
    if skipped:
        notes.append(f"{len(skipped)} meshes MuJoCo cannot read ({', '.join(MUJOCO_MESHES)} "
                     f"only) left out, e.g. {skipped[0]}")
    at = 3
    for el in (asset, custom):
        if len(el):
            root.insert(at, el)
            at += 1
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n", notes


def robot_to_mjcf(robot: Robot, *, directory: str | None = None) -> str:
    """The whole robot as MJCF text, SI units, a usable simulation model: every link a body
    (its frame its own, else its joint's centre in base axes), every other named frame a
    body without joints (a fixed link, never fused away), a floating base a ``<freejoint>``,
    shapes as geoms (visual ones seen and never touched: ``contype="0" conaffinity="0"``,
    group 1; collision ones group 3), mimic joints as joint equalities, numbers written
    losslessly, gravity explicit, ``inertiafromgeom="false"``; contacts on, so that the file
    is a simulation model.

    Args:
        robot: the robot (any units; written in SI).
        directory: where the file goes: mesh files are named relative to it.
    """
    return _write_robot(robot, directory)[0]


def mujoco_shapes(geometry) -> tuple:
    """The shapes :func:`robot_to_mjcf` writes: all but meshes MuJoCo cannot read."""
    return tuple(g for g in geometry
                 if g.kind != "mesh" or Path(g.mesh).suffix.lower() in MUJOCO_MESHES)


def robot_notes(robot: Robot) -> list[str]:
    """What :func:`robot_to_mjcf` had to do (placeholders, meshes left out), as it says."""
    return _write_robot(robot, None)[1]
