"""The ZRP file format (TOML): one ``[[joint]]`` table per joint, as a row of Tables 1 and 2.

See the README for the format. A file is in one of two forms:

- the serial form (the paper's arm, :class:`zrp.Arm`): joints in order from the base, each
  placed by the body vectors ``c`` and ``d`` (and ``b``); ``origin``, ``[hand]``,
  ``base_link``, ``tip_link``. A ``parent`` key, if given, must name the joint before (the
  first joint's: the base link), so that every file reads as it always did;
- the tree form (:class:`zrp.Robot`), which a file is in when it has a ``[base]`` table,
  ``[[frame]]`` tables or joints with ``centre``/``com``: each joint names its ``parent`` (a
  joint, or the base link; default: the joint listed before it, the first joint's the base)
  and gives its ``centre`` and its link's ``com`` as points in base coordinates at the zero
  position, since a tree has no "next joint" for ``d`` to point at. ``c``, ``d``, ``b``,
  ``origin``, ``[hand]``, ``base_link`` and ``tip_link`` are refused there: ``[base]`` holds
  ``link``, ``floating`` and the base link's ``mass``/``weight``, ``com``, ``inertia``; a tool
  frame is a ``[[frame]]`` (``name``, ``link``, ``position``, and ``rotation``, row by row,
  or URDF's ``rpy``). Joints may be listed in any order; the robot has them depth-first in
  the file's order. Unknown parents, cycles (named joint by joint) and names used twice are
  refused.

Reading validates every key and value and raises :class:`zrp.ModelError` naming the file,
joint and field (the physical checks are the model's, :class:`zrp.Arm` or :class:`zrp.Robot`);
writing is lossless (floats are written with their shortest round-trip representation).
"""

from __future__ import annotations

import os
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .arm import PASSIVE, Arm, _where
from .errors import ModelError, NonPhysicalInertiaWarning, printable
from .robot import Frame, Robot
from .robot import _where as robot_where
from .rotation import rpy_matrix
from .units import FORCE_UNITS, LENGTH_UNITS, Units

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

_TOP_KEYS = {"name", "units", "gravity", "origin", "hand", "joint", "base_link", "tip_link"}
_JOINT_KEYS = {
    "name", "type", "axis", "c", "d", "b", "weight", "mass", "inertia", "collar", "limits",
    "link", *PASSIVE,
}
_HAND_KEYS = {"axial", "transverse"}
_TREE_TOP_KEYS = {"name", "units", "gravity", "base", "frame", "joint"}
_TREE_JOINT_KEYS = (_JOINT_KEYS - {"c", "d", "b"}) | {"centre", "com", "parent"} | {
    "c", "d", "b"}  # c, d, b: refused with the reason
_BASE_KEYS = {"floating", "link", "mass", "weight", "com", "inertia"}
_FRAME_KEYS = {"name", "link", "position", "rotation", "rpy"}
#: what a tree file says instead of the serial form's keys
_TREE_INSTEAD = {
    "origin": "each joint gives its centre",
    "hand": "a tool frame is a [[frame]] table",
    "tip_link": "a tool frame is a [[frame]] table",
    "base_link": "the base link is named by [base] link",
}
_TYPES = {"R": False, "P": True}
_COLLARS = {"proximal": False, "distal": True}


def load(path: str | os.PathLike, *, strict: bool = False) -> Arm | Robot:
    """Read an arm (the serial form) or a robot (the tree form) from a ZRP TOML file.

    Args:
        path: the file.
        strict: turn the triangle-inequality warning (:class:`NonPhysicalInertiaWarning`) into
            a :class:`ModelError`.

    Raises:
        ModelError: naming the file, joint and field of the first problem found.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ModelError(f"{path}: cannot read: {exc.strerror or exc}") from None
    return loads(utf8(data, str(path)), strict=strict, source=str(path))


def utf8(data: bytes, source: str) -> str:
    """``data`` decoded as UTF-8 (what TOML and MuJoCo's XML parser read), or a ModelError
    naming the line and the first byte that is not."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise ModelError(f"{source}: line {line}: not UTF-8 text (byte {data[exc.start]:#04x} "
                         f"at offset {exc.start})") from None


def loads(text: str, *, strict: bool = False, source: str = "<string>") -> Arm | Robot:
    """Read an arm or a robot from ZRP TOML text (see :func:`load`)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{source}: not valid TOML: {printable(exc)}") from None
    except RecursionError:
        raise ModelError(f"{source}: not valid TOML: arrays or tables nested too deeply") from None
    with warnings.catch_warnings():
        if strict:
            warnings.simplefilter("error", NonPhysicalInertiaWarning)
        try:
            return (_robot_from_doc if is_tree(doc) else _arm_from_doc)(doc, source)
        except NonPhysicalInertiaWarning as w:
            raise ModelError(f"{w} (strict)") from None


def _unknown(keys, allowed, where):
    extra = sorted(set(keys) - allowed)
    if extra:
        raise ModelError(f"{where}: unknown key {extra[0]!r}; valid keys: {sorted(allowed)}")


def _show(value: Any) -> str:
    """A value for a message: repr, escaped, and cut short (a file may hold anything)."""
    text = printable(repr(value))
    return text if len(text) <= 80 else text[:77] + "..."


def _vector(value: Any, where: str, length: int = 3, infinite: bool = False) -> np.ndarray:
    if not isinstance(value, list) or len(value) != length:
        raise ModelError(f"{where}: expected a list of {length} numbers, got {_show(value)}")
    return np.array([_number(x, where, infinite, value) for x in value])


def _number(value: Any, where: str, infinite: bool = False, within: Any = None) -> float:
    """A float from a TOML number (NaN refused, inf too unless ``infinite``)."""
    shown = _show(value if within is None else within)
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise ModelError(f"{where}: expected {'numbers' if within else 'a number'}, "
                         f"got {shown}")
    try:
        x = float(value)
    except OverflowError:
        raise ModelError(f"{where}: {_show(value)} is too large for a float") from None
    if np.isnan(x) or (np.isinf(x) and not infinite):
        raise ModelError(f"{where}: NaN or inf{' in' if within else ':'} {shown}")
    return x


def _choice(value: Any, valid, where: str, what: str) -> Any:
    """``value`` if it is one of ``valid`` (strings), else a ModelError listing them."""
    if not isinstance(value, str) or value not in valid:
        raise ModelError(f"{where}: unknown {what} {_show(value)}; valid: {list(valid)}")
    return value


def _inertia(value: Any, where: str) -> np.ndarray:
    """[Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (tensor components) or a 3x3 nested list."""
    if isinstance(value, list) and len(value) == 3 and all(isinstance(r, list) for r in value):
        return np.array([_vector(r, where) for r in value])  # symmetry: checked by Arm
    ixx, iyy, izz, ixy, ixz, iyz = _vector(value, where, 6)
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def _header(doc: dict, source: str) -> tuple[Units, str, np.ndarray | None]:
    """The keys every file has: units, name, gravity."""
    units_doc = doc.get("units", {})
    if not isinstance(units_doc, dict):
        raise ModelError(f"{source}: units: expected a table, got {_show(units_doc)}")
    _unknown(units_doc, {"length", "force"}, f"{source}: units")
    length = _choice(units_doc.get("length", "m"), LENGTH_UNITS, f"{source}: units.length",
                     "unit")
    force = _choice(units_doc.get("force", "N"), FORCE_UNITS, f"{source}: units.force", "unit")
    name = doc.get("name", Path(source).stem if source != "<string>" else "arm")
    if not isinstance(name, str):
        raise ModelError(f"{source}: name: expected a string, got {_show(name)}")
    gravity = doc.get("gravity")
    gravity = None if gravity is None else _vector(gravity, f"{source}: gravity")
    return Units(length, force), name, gravity


def _mass(table: dict, where, units: Units) -> float:
    """``weight`` (force units) or ``mass``: exactly one of them."""
    if ("weight" in table) == ("mass" in table):
        raise ModelError(f"{where('weight')}: give exactly one of 'weight' and 'mass'")
    if "weight" in table:
        weight = _number(table["weight"], where("weight"))
        if weight < 0:
            raise ModelError(f"{where('weight')}: must be >= 0, got {_show(table['weight'])}")
        return weight / units.standard_gravity
    return _number(table["mass"], where("mass"))


def _name(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise ModelError(f"{where}: expected a name, got {_show(value)}")
    return value


def _joints(doc: dict, source: str, keys: set, required: tuple, units: Units, where_of,
            least: int = 1):
    """The ``[[joint]]`` tables: (table, where(field), the fields both forms share) each;
    ``least``: how many there must be (an arm has one, a robot may be one floating body)."""
    joints = doc.get("joint", [] if least == 0 else None)
    if not isinstance(joints, list) or len(joints) < least:
        raise ModelError(f"{source}: joint: expected one or more [[joint]] tables")
    out = []
    for j, jd in enumerate(joints):
        jname = jd.get("name") if isinstance(jd, dict) else None
        w = lambda fld, j=j, jname=jname: where_of(source, j, jname, fld)  # noqa: E731
        if not isinstance(jd, dict):
            raise ModelError(f"{w('joint')}: expected a table, got {_show(jd)}")
        if jname is not None and not isinstance(jname, str):
            raise ModelError(f"{w('name')}: expected a string, got {_show(jd['name'])}")
        _unknown(jd, keys, w("joint"))
        for key in required:
            if key not in jd:
                raise ModelError(f"{w(key)}: missing")
        jtype = _choice(jd["type"], _TYPES, w("type"), "joint type")
        limits = jd.get("limits")
        out.append((jd, w, {
            "axes": _vector(jd["axis"], w("axis")),
            "mass": _mass(jd, w, units),
            "inertia": _inertia(jd["inertia"], w("inertia")),
            "prismatic": _TYPES[jtype],
            "distal": _COLLARS[_choice(jd.get("collar", "proximal"), _COLLARS, w("collar"),
                                       "collar")],
            "limits": (np.array([-np.inf, np.inf]) if limits is None  # -inf, inf: one-sided
                       else _vector(limits, w("limits"), 2, infinite=True)),
            "names": jname if jname is not None else f"joint{j + 1}",
            "links": _name(jd.get("link", f"link{j + 2}"), w("link")),
            # optional; >= 0 is the model's check
            **{key: _number(jd.get(key, 0.0), w(key)) for key in PASSIVE},
        }))
    return out


def _columns(rows: list[dict], empty: dict[str, tuple] | None = None) -> dict[str, Any]:
    """Per-joint rows as columns: arrays, or tuples of names; ``empty``: each column's shape
    per row, for no rows."""
    if not rows:
        return {k: () if shape is None else np.zeros((0, *shape)) for k, shape in
                (empty or {}).items()}
    return {k: tuple(r[k] for r in rows) if isinstance(rows[0][k], str) else
            np.array([r[k] for r in rows]) for k in rows[0]}


def _arm_from_doc(doc: dict, source: str) -> Arm:
    _unknown(doc, _TOP_KEYS, source)
    units, name, gravity = _header(doc, source)
    origin = _vector(doc.get("origin", [0.0, 0.0, 0.0]), f"{source}: origin")
    ends = {key: _name(doc[key], f"{source}: {key}") for key in ("base_link", "tip_link")
            if key in doc}
    hand = doc.get("hand", {})
    if not isinstance(hand, dict):
        raise ModelError(f"{source}: hand: expected a table, got {_show(hand)}")
    _unknown(hand, _HAND_KEYS, f"{source}: hand")
    axial = _vector(hand.get("axial", [0.0, 0.0, 1.0]), f"{source}: hand.axial")
    transverse = _vector(hand.get("transverse", [1.0, 0.0, 0.0]), f"{source}: hand.transverse")

    rows = []
    joints = _joints(doc, source, _JOINT_KEYS | {"parent"}, ("type", "axis", "c", "d", "inertia"),
                     units, _where)
    for j, (jd, w, row) in enumerate(joints):
        if "parent" in jd and jd["parent"] != (joints[j - 1][2]["names"] if j else
                                               ends.get("base_link", "base")):
            raise ModelError(f"{w('parent')}: {_show(jd['parent'])} is not the joint before; a "
                             f"branching file places its joints by centre and com (the tree "
                             f"form), not by c and d")
        c = _vector(jd["c"], w("c"))
        d = _vector(jd["d"], w("d"))
        if "b" in jd:  # redundant in the file (b = c + d), so it must agree
            b = _vector(jd["b"], w("b"))
            tol = 1e-9 * max(np.abs(b).max(), np.abs(c).max(), np.abs(d).max(), 1.0)
            with np.errstate(over="ignore", invalid="ignore"):
                if not np.abs(b - (c + d)).max() <= tol:
                    raise ModelError(
                        f"{w('b')}: must equal c + d = {(c + d).tolist()}, got {_show(jd['b'])}"
                    )
        rows.append({**row, "c": c, "d": d})
    cols = _columns(rows)
    # the physical checks (unit axes, inertias, limits, collars, names, passive terms) are Arm's
    arm = Arm(
        axes=cols["axes"],
        c=cols["c"],
        d=cols["d"],
        mass=cols["mass"],
        inertia=cols["inertia"],
        prismatic=cols["prismatic"],
        distal=cols["distal"],
        limits=cols["limits"],
        joint_names=tuple(cols["names"]),
        link_names=tuple(cols["links"]),
        **{key: cols[key] for key in PASSIVE},
        **ends,
        name=name,
        origin=origin,
        gravity=gravity,
        hand_axial=axial,
        hand_transverse=transverse,
        units=units,
        source=source,
    )
    for msg in arm.triangle_violations():
        warnings.warn(msg, NonPhysicalInertiaWarning, stacklevel=3)
    return arm


def is_tree(doc: dict) -> bool:
    """Whether a parsed file is in the tree form: it has ``[base]`` or ``[[frame]]`` tables, or
    joints placed by ``centre`` (see the module docstring)."""
    joints = doc.get("joint")
    return "base" in doc or "frame" in doc or isinstance(joints, list) and any(
        isinstance(jd, dict) and ("centre" in jd or "com" in jd) for jd in joints)


def _depth_first(parents: list[int | None], names: list[str], where) -> list[int]:
    """File indices in depth-first order (children in file order); ``parents``: file index of
    each joint's parent, None for the base. Joints that never reach the base form a cycle:
    refused, naming its joints."""
    children: list[list[int]] = [[] for _ in parents]
    roots = []
    for k, p in enumerate(parents):
        (roots if p is None else children[p]).append(k)
    order, stack = [], roots[::-1]
    while stack:
        k = stack.pop()
        order.append(k)
        stack.extend(reversed(children[k]))
    if len(order) < len(parents):
        seen = set(order)
        k = next(i for i in range(len(parents)) if i not in seen)
        path = []
        while k not in path:
            path.append(k)
            k = parents[k]
        cycle = path[path.index(k):] + [k]
        raise ModelError(f"{where(cycle[0], 'parent')}: the parents form a cycle: "
                         + " -> ".join(repr(names[i]) for i in cycle))
    return order


def _rotation(table: dict, where) -> np.ndarray:
    """A frame's ``rotation`` (3x3, row by row) or ``rpy`` (URDF's roll, pitch, yaw)."""
    if "rotation" in table and "rpy" in table:
        raise ModelError(f"{where('rotation')}: give one of 'rotation' and 'rpy'")
    if "rpy" in table:
        return rpy_matrix(_vector(table["rpy"], where("rpy")))
    value = table.get("rotation")
    if value is None:
        return np.eye(3)
    if not (isinstance(value, list) and len(value) == 3):
        raise ModelError(f"{where('rotation')}: expected 3 rows of 3 numbers, got "
                         f"{_show(value)}")
    return np.array([_vector(r, where("rotation")) for r in value])


def _robot_from_doc(doc: dict, source: str) -> Robot:
    """A file in the tree form (see the module docstring) as a :class:`zrp.Robot`."""
    for key in ("origin", "hand", "tip_link", "base_link"):
        if key in doc:
            raise ModelError(f"{source}: {key}: not a key of a tree file (it has [base], "
                             f"[[frame]] or joint centres): {_TREE_INSTEAD[key]}")
    _unknown(doc, _TREE_TOP_KEYS, source)
    units, name, gravity = _header(doc, source)
    base = doc.get("base", {})
    if not isinstance(base, dict):
        raise ModelError(f"{source}: base: expected a table, got {_show(base)}")
    _unknown(base, _BASE_KEYS, f"{source}: base")
    bw = lambda fld: f"{source}: base: {fld}"  # noqa: E731
    floating = base.get("floating", False)
    if not isinstance(floating, bool):
        raise ModelError(f"{bw('floating')}: expected true or false, got {_show(floating)}")
    base_link = _name(base.get("link", "base"), bw("link"))
    base_mass = _mass(base, bw, units) if "mass" in base or "weight" in base else 0.0
    base_com = _vector(base.get("com", [0.0, 0.0, 0.0]), bw("com"))
    base_inertia = (_inertia(base["inertia"], bw("inertia")) if "inertia" in base
                    else np.zeros((3, 3)))

    joints = _joints(doc, source, _TREE_JOINT_KEYS, ("type", "axis", "centre", "com", "inertia"),
                     units, robot_where, least=0)
    for jd, w, _ in joints:
        for key in ("c", "d", "b"):
            if key in jd:
                raise ModelError(f"{w(key)}: a tree file (it has [base], [[frame]] or joint "
                                 f"centres) places each joint by its centre and each link's "
                                 f"mass centre by com, not by c, d or b")
    names = [row["names"] for _, _, row in joints]
    index: dict[str, int] = {}
    for k, (_, w, row) in enumerate(joints):
        if row["names"] in index:
            raise ModelError(f"{w('name')}: {row['names']!r} is used twice (joint "
                             f"{index[row['names']] + 1} too)")
        index[row["names"]] = k
    if base_link in index:
        raise ModelError(f"{bw('link')}: {base_link!r} is also a joint's name, so a parent of "
                         f"that name would be ambiguous")
    parents: list[int | None] = []
    for k, (jd, w, _) in enumerate(joints):
        p = jd.get("parent", names[k - 1] if k else base_link)
        if not isinstance(p, str) or (p != base_link and p not in index):
            raise ModelError(f"{w('parent')}: no joint {_show(p)}; a parent is a joint's name "
                             f"or the base link {base_link!r}")
        parents.append(None if p == base_link else index[p])
    order = _depth_first(parents, names, lambda k, fld: joints[k][1](fld))
    at = {k: j for j, k in enumerate(order)}
    rows = []
    for k in order:
        jd, w, row = joints[k]
        rows.append({**row, "centres": _vector(jd["centre"], w("centre")),
                     "com": _vector(jd["com"], w("com")),
                     "parents": -1 if parents[k] is None else at[parents[k]]})
    cols = _columns(rows, {"parents": (), "axes": (3,), "centres": (3,), "prismatic": (),
                           "mass": (), "com": (3,), "inertia": (3, 3), "distal": (),
                           "limits": (2,), "names": None, "links": None,
                           **{key: () for key in PASSIVE}})
    frames = doc.get("frame", [])
    if not isinstance(frames, list):
        raise ModelError(f"{source}: frame: expected [[frame]] tables, got {_show(frames)}")
    out = []
    for i, fd in enumerate(frames):
        fname = fd.get("name") if isinstance(fd, dict) else None
        label = f"frame {printable(fname)!r}" if isinstance(fname, str) else f"frame {i + 1}"
        fw = lambda fld, label=label: f"{source}: {label}: {fld}"  # noqa: E731
        if not isinstance(fd, dict):
            raise ModelError(f"{fw('frame')}: expected a table, got {_show(fd)}")
        _unknown(fd, _FRAME_KEYS, fw("frame"))
        for key in ("name", "link", "position"):
            if key not in fd:
                raise ModelError(f"{fw(key)}: missing")
        out.append(Frame(_name(fd["name"], fw("name")), _name(fd["link"], fw("link")),
                         _vector(fd["position"], fw("position")), _rotation(fd, fw)))
    # the physical checks (unit axes, inertias, limits, frames, names) are Robot's
    robot = Robot(
        parents=cols["parents"], axes=cols["axes"], centres=cols["centres"],
        prismatic=cols["prismatic"], mass=cols["mass"], com=cols["com"],
        inertia=cols["inertia"], distal=cols["distal"], limits=cols["limits"],
        **{key: cols[key] for key in PASSIVE},
        joint_names=tuple(cols["names"]), link_names=tuple(cols["links"]),
        base_link=base_link, base_mass=base_mass, base_com=base_com, base_inertia=base_inertia,
        floating=floating, frames=tuple(out), name=name, gravity=gravity, units=units,
        source=source,
    )
    for msg in robot.triangle_violations():
        warnings.warn(msg, NonPhysicalInertiaWarning, stacklevel=3)
    return robot


def _floats(a: np.ndarray) -> list:
    return [float(x) for x in np.asarray(a).ravel()]


def _inertia_list(inertia: np.ndarray) -> list[float]:
    """[Ixx, Iyy, Izz, Ixy, Ixz, Iyz], as files write it."""
    return [float(inertia[0, 0]), float(inertia[1, 1]), float(inertia[2, 2]),
            float(inertia[0, 1]), float(inertia[0, 2]), float(inertia[1, 2])]


def _robot_doc(robot: Robot) -> dict[str, Any]:
    """A robot in the tree form (see the module docstring)."""
    doc: dict[str, Any] = {
        "name": robot.name,
        "units": {"length": robot.units.length, "force": robot.units.force},
        "gravity": _floats(robot.gravity),
        "base": {"link": robot.base_link, "floating": robot.floating,
                 "mass": robot.base_mass, "com": _floats(robot.base_com),
                 "inertia": _inertia_list(robot.base_inertia)},
        "joint": [],
    }
    names = robot.joint_names
    for j in range(robot.n):
        p = int(robot.parents[j])
        jd: dict[str, Any] = {"name": names[j]}
        if p != j - 1:
            jd["parent"] = names[p] if p >= 0 else robot.base_link
        jd.update({
            "type": robot.joint_types[j],
            "axis": _floats(robot.axes[j]),
            "centre": _floats(robot.centres[j]),
            "com": _floats(robot.com[j]),
            "mass": float(robot.mass[j]),
            "inertia": _inertia_list(robot.inertia[j]),
        })
        if robot.prismatic[j]:
            jd["collar"] = "distal" if robot.distal[j] else "proximal"
        if np.any(np.isfinite(robot.limits[j])):
            jd["limits"] = _floats(robot.limits[j])
        for key in PASSIVE:
            if getattr(robot, key)[j] != 0:
                jd[key] = float(getattr(robot, key)[j])
        if robot.link_names[j] != f"link{j + 2}":
            jd["link"] = robot.link_names[j]
        doc["joint"].append(jd)
    if robot.frames:
        doc["frame"] = []
    for f in robot.frames:
        fd: dict[str, Any] = {"name": f.name, "link": f.link, "position": _floats(f.position)}
        if not np.array_equal(f.rotation, np.eye(3)):
            fd["rotation"] = [_floats(row) for row in f.rotation]
        doc["frame"].append(fd)
    return doc


def dumps(arm: Arm | Robot) -> str:
    """The arm (or robot, in the tree form) as ZRP TOML text; :func:`loads` reads it back
    exactly."""
    import tomli_w

    if isinstance(arm, Robot):
        return tomli_w.dumps(_robot_doc(arm))
    doc: dict[str, Any] = {
        "name": arm.name,
        "units": {"length": arm.units.length, "force": arm.units.force},
        "gravity": _floats(arm.gravity),
        "origin": _floats(arm.origin),
        "hand": {"axial": _floats(arm.hand_axial), "transverse": _floats(arm.hand_transverse)},
        "joint": [],
    }
    for key, default in (("base_link", "base"), ("tip_link", "hand")):
        if getattr(arm, key) != default:
            doc[key] = getattr(arm, key)
    for j in range(arm.n):
        inertia = arm.inertia[j]
        jd: dict[str, Any] = {
            "name": arm.joint_names[j],
            "type": arm.joint_types[j],
            "axis": _floats(arm.axes[j]),
            "c": _floats(arm.c[j]),
            "d": _floats(arm.d[j]),
            "mass": float(arm.mass[j]),
            "inertia": _inertia_list(inertia),
        }
        if arm.prismatic[j]:
            jd["collar"] = arm.collars[j]
        if np.any(np.isfinite(arm.limits[j])):  # one-sided limits as [-inf, upper]
            jd["limits"] = _floats(arm.limits[j])
        if arm.link_names[j] != f"link{j + 2}":
            jd["link"] = arm.link_names[j]
        for key in PASSIVE:
            if getattr(arm, key)[j] != 0:
                jd[key] = float(getattr(arm, key)[j])
        doc["joint"].append(jd)
    return tomli_w.dumps(doc)


def dump(arm: Arm | Robot, path: str | os.PathLike) -> None:
    """Write the arm (or robot) to a ZRP TOML file, whole or not at all (renamed into place)."""
    from .files import write_atomically

    write_atomically(path, dumps(arm))
