"""``zrp show [ARM]``: print an arm the way the paper's Tables 1 and 2 do.

Table 1 has one row per joint k (type, u_0k, and link k+1's vectors c_0,k+1, d_0,k+1,
b_0,k+1); Table 2 one row per link k+1 = 2..n+1 (weight, mass and the inertia about its mass
centre in base axes at the zero position). Below them: units, gravity, the hand vectors, and
the joint centres at the zero position (partial sums of the b vectors).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from .arm import PASSIVE, Arm


def load_any(path: str | Path, *, base_link: str | None = None,
             tip_link: str | None = None) -> tuple[Arm, list[str]]:
    """Load an arm by file suffix, collecting warnings (e.g. a non-physical inertia); the
    chain chosen by ``zrp.converters.import_model``'s rule (``PATH::BASE..TIP``, else
    ``base_link``, ``tip_link``, else the file's root and only leaf).

    Returns:
        ``(arm, warning messages)``.

    Raises:
        ModelError: an unknown suffix, or a file that is not a valid description.
    """
    from . import converters  # its readers (yourdfpy, mujoco) are imported when used

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        arm = converters.load_model(path, base_link=base_link, tip_link=tip_link)
    return arm, [str(w.message) for w in caught]


#: An entry smaller than this fraction of the largest it is printed with (its vector, its
#: inertia tensor, or for lengths the arm's reach) is printed as 0: round-off of a rotation or
#: a sum (a unit axis turned by a file's rpy comes out as (-1, 4.44089e-16, 0)) is about 1e-16
#: of it, and the 6 digits printed could never show a real entry that small beside the others.
ROUND_OFF = 1e-12


def _num(x: float, scale: float = 0.0) -> str:
    """A number as the paper prints it: shortest form, no trailing zeros; 0 when below
    :data:`ROUND_OFF` of ``scale``."""
    x = float(x)
    if x == 0 or abs(x) < ROUND_OFF * scale:
        return "0"
    return f"{x:.6g}"


def _scale(*arrays) -> float:
    """The largest finite magnitude in ``arrays`` (what :data:`ROUND_OFF` is relative to)."""
    values = np.abs(np.concatenate([np.ravel(a) for a in arrays]).astype(float))
    return float(values[np.isfinite(values)].max(initial=0.0))


def _vec(v, scale: float = 0.0) -> str:
    """A vector, its round-off (relative to its own largest entry or ``scale``) as 0."""
    scale = max(scale, _scale(v))
    return "(" + ", ".join(_num(x, scale) for x in v) + ")"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]

    def line(cells: list[str]) -> str:
        return "  ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)).rstrip()

    return [line(header), line(["-" * w for w in widths]), *(line(r) for r in rows)]


def format_arm(arm: Arm, notes: list[str] | None = None) -> str:
    """The arm as text: Tables 1 and 2, units, gravity, hand vectors, joint centres.

    >>> import zrp
    >>> print(format_arm(zrp.examples.puma_type()).splitlines()[0])
    puma-type: 6 joints (RRRRRR), from zrp/examples/puma_type.toml
    """
    u = arm.units
    L, F = u.length, u.force
    src = arm.source
    if "zrp/examples/" in src.replace("\\", "/"):
        src = "zrp/examples/" + src.replace("\\", "/").rsplit("zrp/examples/", 1)[1]
    out = [f"{arm.name}: {arm.n} joints ({''.join(arm.joint_types)}), from {src}", ""]

    out.append(f"Table 1: joints and links at the zero position ({L})")
    header = ["k", "name", "type", "u_0k", "c_0,k+1", "d_0,k+1", "b_0,k+1"]
    extra_collar = bool(arm.prismatic.any())
    extra_limits = bool(np.isfinite(arm.limits).any())
    if extra_collar:
        header.append("collar")
    if extra_limits:
        header.append("limits")
    reach = _scale(arm.b, arm.origin)  # lengths: round-off of the arm's size
    rows = []
    for j in range(arm.n):
        row = [str(j + 1), arm.joint_names[j], arm.joint_types[j], _vec(arm.axes[j]),
               _vec(arm.c[j], reach), _vec(arm.d[j], reach), _vec(arm.b[j], reach)]
        if extra_collar:
            row.append(arm.collars[j] if arm.prismatic[j] else "")
        if extra_limits:
            row.append(_vec(arm.limits[j]))
        rows.append(row)
    out += _table(header, rows)
    out.append("")

    g0 = u.standard_gravity
    mass_unit, inertia_unit = ("kg", "kg*m^2") if u.is_si else (f"{F}*s^2/{L}", f"{F}*{L}*s^2")
    out.append(
        f"Table 2: mass and inertia of link k about its mass centre, base axes, zero position "
        f"(weight {F}, mass {mass_unit}, inertia {inertia_unit})"
    )
    header = ["k", "W_k", "m_k", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz"]
    rows = []
    for j in range(arm.n):
        I = arm.inertia[j]
        rows.append([str(j + 2), _num(arm.mass[j] * g0), _num(arm.mass[j]),
                     *(_num(I[a, b], _scale(I))
                       for a, b in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)))])
    out += _table(header, rows)
    out.append("")

    out.append(f"units: length {L}, force {F}, mass {mass_unit}, inertia {inertia_unit}, "
               f"time s, angles rad; weight = mass * {_num(g0)} {L}/s^2")
    out.append(f"gravity: {_vec(arm.gravity)} {L}/s^2")
    out.append(f"origin (centre of joint 1): {_vec(arm.origin, reach)} {L}")
    out.append(f"hand at the zero position: point h {_vec(arm.hand_point, reach)} {L}, "
               f"axial u_0a {_vec(arm.hand_axial)}, transverse u_0t {_vec(arm.hand_transverse)}")
    if any(getattr(arm, f).any() for f in PASSIVE):  # kept beside the rigid-body model
        out.append("")
        out.append(f"passive terms, not in the dynamics (damping {F}*{L}*s/rad or {F}*s/{L}, "
                   f"friction {F}*{L} or {F}, armature {F}*{L}*s^2 or {F}*s^2/{L}; R or P):")
        out += _table(["k", *PASSIVE], [[str(j + 1), *(_num(getattr(arm, f)[j]) for f in PASSIVE)]
                                        for j in range(arm.n)])
    out.append("")
    out.append(f"joint centres at the zero position ({L}):")
    out += _table(["k", "Q_0k"], [[str(j + 1), _vec(c, reach)]
                                  for j, c in enumerate(arm.joint_centres)])
    for note in (notes if notes is not None else arm.triangle_violations()):
        out.append(f"note: {note}")
    return "\n".join(out)


def show_command(args) -> int:
    """``zrp show [ARM]``: print ``args.arm`` (a path, or None for the paper's arm)."""
    if args.arm is None:
        from .examples import puma_type

        arm, notes = puma_type(), None
    else:
        arm, notes = load_any(args.arm, base_link=args.base_link, tip_link=args.tip_link)
    print(format_arm(arm, notes))
    return 0
