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

from .arm import Arm, _where
from .errors import ModelError, NonPhysicalInertiaWarning
from .units import FORCE_UNITS, LENGTH_UNITS, Units

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

_TOP_KEYS = {"name", "units", "gravity", "origin", "hand", "joint"}
_JOINT_KEYS = {
    "name", "type", "axis", "c", "d", "b", "weight", "mass", "inertia", "collar", "limits",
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
        text = path.read_text()
    except OSError as exc:
        raise ModelError(f"{path}: cannot read: {exc.strerror or exc}") from None
    return loads(text, strict=strict, source=str(path))


def loads(text: str, *, strict: bool = False, source: str = "<string>") -> Arm:
    """Read an arm from ZRP TOML text (see :func:`load`)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{source}: not valid TOML: {exc}") from None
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


def _vector(value: Any, where: str, length: int = 3) -> np.ndarray:
    if not isinstance(value, list) or len(value) != length:
        raise ModelError(f"{where}: expected a list of {length} numbers, got {value!r}")
    if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value):
        raise ModelError(f"{where}: expected numbers, got {value!r}")
    a = np.array(value, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ModelError(f"{where}: NaN or inf in {value!r}")
    return a


def _number(value: Any, where: str) -> float:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise ModelError(f"{where}: expected a number, got {value!r}")
    if not np.isfinite(value):
        raise ModelError(f"{where}: NaN or inf: {value!r}")
    return float(value)


def _inertia(value: Any, where: str) -> np.ndarray:
    """[Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (tensor components) or a 3x3 nested list."""
    if isinstance(value, list) and len(value) == 3 and all(isinstance(r, list) for r in value):
        rows = [_vector(r, where) for r in value]
        inertia = np.array(rows)
        if np.abs(inertia - inertia.T).max() > 1e-12 * max(np.abs(inertia).max(), 1e-300):
            raise ModelError(f"{where}: not symmetric: {value!r}")
        return inertia
    ixx, iyy, izz, ixy, ixz, iyz = _vector(value, where, 6)
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def _arm_from_doc(doc: dict, source: str) -> Arm:
    _unknown(doc, _TOP_KEYS, source)
    units_doc = doc.get("units", {})
    if not isinstance(units_doc, dict):
        raise ModelError(f"{source}: units: expected a table, got {units_doc!r}")
    _unknown(units_doc, {"length", "force"}, f"{source}: units")
    length = units_doc.get("length", "m")
    force = units_doc.get("force", "N")
    if length not in LENGTH_UNITS:
        raise ModelError(
            f"{source}: units.length: unknown unit {length!r}; valid: {list(LENGTH_UNITS)}"
        )
    if force not in FORCE_UNITS:
        raise ModelError(
            f"{source}: units.force: unknown unit {force!r}; valid: {list(FORCE_UNITS)}"
        )
    units = Units(length, force)
    name = doc.get("name", Path(source).stem if source != "<string>" else "arm")
    if not isinstance(name, str):
        raise ModelError(f"{source}: name: expected a string, got {name!r}")
    gravity = doc.get("gravity")
    gravity = None if gravity is None else _vector(gravity, f"{source}: gravity")
    origin = _vector(doc.get("origin", [0.0, 0.0, 0.0]), f"{source}: origin")
    hand = doc.get("hand", {})
    if not isinstance(hand, dict):
        raise ModelError(f"{source}: hand: expected a table, got {hand!r}")
    _unknown(hand, _HAND_KEYS, f"{source}: hand")
    axial = _vector(hand.get("axial", [0.0, 0.0, 1.0]), f"{source}: hand.axial")
    transverse = _vector(hand.get("transverse", [1.0, 0.0, 0.0]), f"{source}: hand.transverse")

    joints = doc.get("joint")
    if not isinstance(joints, list) or not joints:
        raise ModelError(f"{source}: joint: expected one or more [[joint]] tables")
    cols: dict[str, list] = {k: [] for k in ("axes", "c", "d", "mass", "inertia", "prismatic",
                                             "distal", "limits", "names")}
    size = 0.0
    for j, jd in enumerate(joints):
        jname = jd.get("name") if isinstance(jd, dict) else None
        w = lambda fld, j=j, jname=jname: _where(source, j, jname, fld)  # noqa: E731
        if not isinstance(jd, dict):
            raise ModelError(f"{w('joint')}: expected a table, got {jd!r}")
        _unknown(jd, _JOINT_KEYS, w("joint"))
        if jname is not None and not isinstance(jname, str):
            raise ModelError(f"{w('name')}: expected a string, got {jname!r}")
        for key in ("type", "axis", "c", "d", "inertia"):
            if key not in jd:
                raise ModelError(f"{w(key)}: missing")
        jtype = jd["type"]
        if jtype not in _TYPES:
            raise ModelError(f"{w('type')}: unknown joint type {jtype!r}; valid: ['R', 'P']")
        axis = _vector(jd["axis"], w("axis"))
        norm = np.linalg.norm(axis)
        if norm == 0.0:
            raise ModelError(f"{w('axis')}: zero vector {jd['axis']!r}")
        if abs(norm - 1.0) > 1e-9:
            raise ModelError(
                f"{w('axis')}: must be a unit vector, got {jd['axis']!r} (norm {norm:.12g})"
            )
        c = _vector(jd["c"], w("c"))
        d = _vector(jd["d"], w("d"))
        size = max(size, np.abs(c).max(), np.abs(d).max())
        if "b" in jd:
            b = _vector(jd["b"], w("b"))
            tol = 1e-9 * max(np.abs(b).max(), np.abs(c).max(), np.abs(d).max(), 1.0)
            if np.abs(b - (c + d)).max() > tol:
                raise ModelError(
                    f"{w('b')}: must equal c + d = {(c + d).tolist()}, got {jd['b']!r}"
                )
        if ("weight" in jd) == ("mass" in jd):
            raise ModelError(f"{w('weight')}: give exactly one of 'weight' and 'mass'")
        if "weight" in jd:
            weight = _number(jd["weight"], w("weight"))
            if weight <= 0:
                raise ModelError(f"{w('weight')}: must be positive, got {jd['weight']!r}")
            mass = weight / units.standard_gravity
        else:
            mass = _number(jd["mass"], w("mass"))
            if mass <= 0:
                raise ModelError(f"{w('mass')}: must be positive, got {jd['mass']!r}")
        inertia = _inertia(jd["inertia"], w("inertia"))
        moments = np.linalg.eigvalsh(inertia)
        if moments[0] <= 0:
            raise ModelError(
                f"{w('inertia')}: not positive definite, principal moments {moments.tolist()}"
            )
        collar = jd.get("collar", "proximal")
        if collar not in _COLLARS:
            raise ModelError(
                f"{w('collar')}: unknown collar {collar!r}; valid: ['proximal', 'distal']"
            )
        if collar == "distal" and jtype != "P":
            raise ModelError(f"{w('collar')}: only prismatic joints have a collar")
        limits = jd.get("limits")
        if limits is None:
            limits = np.array([-np.inf, np.inf])
        else:
            limits = _vector(limits, w("limits"), 2)
            if limits[0] > limits[1]:
                raise ModelError(f"{w('limits')}: lower > upper in {jd['limits']!r}")
        cols["axes"].append(axis)
        cols["c"].append(c)
        cols["d"].append(d)
        cols["mass"].append(mass)
        cols["inertia"].append(inertia)
        cols["prismatic"].append(_TYPES[jtype])
        cols["distal"].append(_COLLARS[collar])
        cols["limits"].append(limits)
        cols["names"].append(jname if jname is not None else f"joint{j + 1}")
    if len(set(cols["names"])) != len(cols["names"]):
        dup = next(x for x in cols["names"] if cols["names"].count(x) > 1)
        raise ModelError(f"{source}: joint name {dup!r} is used twice")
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
        if np.all(np.isfinite(arm.limits[j])):
            jd["limits"] = _floats(arm.limits[j])
        doc["joint"].append(jd)
    return tomli_w.dumps(doc)


def dump(arm: Arm, path: str | os.PathLike) -> None:
    """Write the arm to a ZRP TOML file, whole or not at all (renamed into place)."""
    from .files import write_atomically

    write_atomically(path, dumps(arm))
