"""The ZRP file format (TOML): one ``[[joint]]`` table per joint, as a row of Tables 1 and 2.

See the README for the format. Reading validates every key and value and raises
:class:`zrp.ModelError` naming the file, joint and field; writing is lossless (floats are
written with their shortest round-trip representation).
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
_TYPES = {"R": False, "P": True}
_COLLARS = {"proximal": False, "distal": True}


def load(path: str | os.PathLike, *, strict: bool = False) -> Arm:
    """Read an arm from a ZRP TOML file.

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


def loads(text: str, *, strict: bool = False, source: str = "<string>") -> Arm:
    """Read an arm from ZRP TOML text (see :func:`load`)."""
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
            return _arm_from_doc(doc, source)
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


def _arm_from_doc(doc: dict, source: str) -> Arm:
    _unknown(doc, _TOP_KEYS, source)
    units_doc = doc.get("units", {})
    if not isinstance(units_doc, dict):
        raise ModelError(f"{source}: units: expected a table, got {_show(units_doc)}")
    _unknown(units_doc, {"length", "force"}, f"{source}: units")
    length = _choice(units_doc.get("length", "m"), LENGTH_UNITS, f"{source}: units.length",
                     "unit")
    force = _choice(units_doc.get("force", "N"), FORCE_UNITS, f"{source}: units.force", "unit")
    units = Units(length, force)
    name = doc.get("name", Path(source).stem if source != "<string>" else "arm")
    if not isinstance(name, str):
        raise ModelError(f"{source}: name: expected a string, got {_show(name)}")
    gravity = doc.get("gravity")
    gravity = None if gravity is None else _vector(gravity, f"{source}: gravity")
    origin = _vector(doc.get("origin", [0.0, 0.0, 0.0]), f"{source}: origin")
    ends = {}
    for key in ("base_link", "tip_link"):
        if key in doc:
            if not isinstance(doc[key], str) or not doc[key]:
                raise ModelError(f"{source}: {key}: expected a name, got {doc[key]!r}")
            ends[key] = doc[key]
    hand = doc.get("hand", {})
    if not isinstance(hand, dict):
        raise ModelError(f"{source}: hand: expected a table, got {_show(hand)}")
    _unknown(hand, _HAND_KEYS, f"{source}: hand")
    axial = _vector(hand.get("axial", [0.0, 0.0, 1.0]), f"{source}: hand.axial")
    transverse = _vector(hand.get("transverse", [1.0, 0.0, 0.0]), f"{source}: hand.transverse")

    joints = doc.get("joint")
    if not isinstance(joints, list) or not joints:
        raise ModelError(f"{source}: joint: expected one or more [[joint]] tables")
    cols: dict[str, list] = {k: [] for k in ("axes", "c", "d", "mass", "inertia", "prismatic",
                                             "distal", "limits", "names", "links", *PASSIVE)}
    for j, jd in enumerate(joints):
        jname = jd.get("name") if isinstance(jd, dict) else None
        w = lambda fld, j=j, jname=jname: _where(source, j, jname, fld)  # noqa: E731
        if not isinstance(jd, dict):
            raise ModelError(f"{w('joint')}: expected a table, got {_show(jd)}")
        if jname is not None and not isinstance(jname, str):
            raise ModelError(f"{w('name')}: expected a string, got {_show(jd['name'])}")
        _unknown(jd, _JOINT_KEYS, w("joint"))
        for key in ("type", "axis", "c", "d", "inertia"):
            if key not in jd:
                raise ModelError(f"{w(key)}: missing")
        jtype = _choice(jd["type"], _TYPES, w("type"), "joint type")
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
        if ("weight" in jd) == ("mass" in jd):
            raise ModelError(f"{w('weight')}: give exactly one of 'weight' and 'mass'")
        if "weight" in jd:
            weight = _number(jd["weight"], w("weight"))
            if weight < 0:
                raise ModelError(f"{w('weight')}: must be >= 0, got {_show(jd['weight'])}")
            mass = weight / units.standard_gravity
        else:
            mass = _number(jd["mass"], w("mass"))
        limits = jd.get("limits")
        limits = (np.array([-np.inf, np.inf]) if limits is None  # -inf, inf: one-sided
                  else _vector(limits, w("limits"), 2, infinite=True))
        cols["axes"].append(_vector(jd["axis"], w("axis")))
        cols["c"].append(c)
        cols["d"].append(d)
        cols["mass"].append(mass)
        cols["inertia"].append(_inertia(jd["inertia"], w("inertia")))
        cols["prismatic"].append(_TYPES[jtype])
        cols["distal"].append(_COLLARS[_choice(jd.get("collar", "proximal"), _COLLARS,
                                               w("collar"), "collar")])
        cols["limits"].append(limits)
        cols["names"].append(jname if jname is not None else f"joint{j + 1}")
        link = jd.get("link", f"link{j + 2}")
        if not isinstance(link, str) or not link:
            raise ModelError(f"{w('link')}: expected a name, got {link!r}")
        cols["links"].append(link)
        for key in PASSIVE:  # optional; >= 0 is Arm's check
            cols[key].append(_number(jd[key], w(key)) if key in jd else 0.0)
    # the physical checks (unit axes, inertias, limits, collars, names, passive terms) are Arm's
    arm = Arm(
        axes=np.array(cols["axes"]),
        c=np.array(cols["c"]),
        d=np.array(cols["d"]),
        mass=np.array(cols["mass"]),
        inertia=np.array(cols["inertia"]),
        prismatic=np.array(cols["prismatic"]),
        distal=np.array(cols["distal"]),
        limits=np.array(cols["limits"]),
        joint_names=tuple(cols["names"]),
        link_names=tuple(cols["links"]),
        **ends,
        name=name,
        origin=origin,
        gravity=gravity,
        hand_axial=axial,
        hand_transverse=transverse,
        units=units,
        source=source,
        **{key: np.array(cols[key]) for key in PASSIVE},
    )
    for msg in arm.triangle_violations():
        warnings.warn(msg, NonPhysicalInertiaWarning, stacklevel=3)
    return arm


def _floats(a: np.ndarray) -> list:
    return [float(x) for x in np.asarray(a).ravel()]


def dumps(arm: Arm) -> str:
    """The arm as ZRP TOML text; :func:`loads` reads it back exactly."""
    import tomli_w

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
            "inertia": [float(inertia[0, 0]), float(inertia[1, 1]), float(inertia[2, 2]),
                        float(inertia[0, 1]), float(inertia[0, 2]), float(inertia[1, 2])],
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


def dump(arm: Arm, path: str | os.PathLike) -> None:
    """Write the arm to a ZRP TOML file, whole or not at all (renamed into place)."""
    from .files import write_atomically

    write_atomically(path, dumps(arm))
