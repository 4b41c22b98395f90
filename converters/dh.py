"""ZRP <-> Denavit-Hartenberg parameters, and why ZRP needs none of them.

Conventions (one :class:`DHRow` per joint i = 1..n, angles in rad, lengths in m):

- ``"standard"`` (distal, Denavit and Hartenberg; Spong): frame i is fixed in link i (the link
  joint i moves), joint i turns about (slides along) z_{i-1}, and
  T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
- ``"modified"`` (proximal, Craig): frame i is fixed in link i with z_i along joint i, row i
  holds (a_{i-1}, alpha_{i-1}, d_i, theta_i), and T_{i-1,i} = Rx(alpha_{i-1}) Tx(a_{i-1})
  Rz(theta_i) Tz(d_i).

``theta`` of a revolute joint and ``d`` of a prismatic one are their values at q = 0 (the
offsets): the joint variable adds to them. A :class:`DHTable` also carries the pose of DH frame
0 in the ZRP base frame (``base``) and of the hand frame in DH frame n (``tool``), and each row
may carry its link's mass, mass centre and inertia in that link's DH frame, so that
``from_dh(to_dh(arm))`` is the same arm: same kinematics and same dynamics.

DH parameters hang on the common normal of neighbouring joint axes. When two axes are nearly
parallel the common normal is ill-defined: its feet run off to a distance of about
offset / angle, and a tiny tilt of one axis changes d (and a, theta) by huge amounts. This is the
paper's case for the zero reference position description, which needs no common normals: every
ZRP number (axes u_0k, body vectors b_0k) changes by the size of the tilt. :func:`to_dh` warns
(:class:`DHConditioningWarning`) when neighbouring axes are closer to parallel than
``parallel_tol`` without being parallel; exactly parallel axes get the usual convention (the
normal through the previous frame's origin, d = 0).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from zrp.arm import PASSIVE, Arm
from zrp.errors import ModelError

from .tree import rigid

#: neighbouring axes closer to parallel than this (rad), but not parallel, get a warning
PARALLEL_TOL = 1e-2
# Axes within this angle (rad) are parallel: the common normal through the previous origin.
_PARALLEL = 1e-12
# Default mass properties of a row that gives none: 1 kg at the origin of the link's DH frame
# with the inertia of a uniform 5 cm sphere (2/5 m r^2 = 1e-3 kg m^2).
DEFAULT_MASS = 1.0
DEFAULT_INERTIA = 1e-3

CONVENTIONS = ("standard", "modified")


class DHConditioningWarning(UserWarning):
    """Neighbouring joint axes nearly parallel: the DH parameters are ill-conditioned."""


@dataclass(frozen=True)
class DHRow:
    """One joint's DH parameters (see the module docstring for the conventions).

    Attributes:
        a, alpha, d, theta: the parameters (m, rad); theta (revolute) or d (prismatic) at q = 0.
        type: "R" or "P".
        name: the joint's name.
        mass: the mass of the link the joint moves, kg (None: :data:`DEFAULT_MASS`).
        com: its mass centre in the link's DH frame, m (None: the frame origin).
        inertia: about the mass centre in the DH frame's axes, 3x3 or (Ixx, Iyy, Izz, Ixy, Ixz,
            Iyz), kg m^2 (None: :data:`DEFAULT_INERTIA` times the identity).
        limits: joint range (rad or m), +-inf where unknown.
        damping, friction, armature: the joint's passive terms (``zrp.Arm``'s, SI), carried
            beside the table.
    """

    a: float
    alpha: float
    d: float
    theta: float
    type: str = "R"
    name: str | None = None
    mass: float | None = None
    com: tuple | None = None
    inertia: object = None
    limits: tuple[float, float] = (-np.inf, np.inf)
    damping: float = 0.0
    friction: float = 0.0
    armature: float = 0.0


@dataclass(frozen=True)
class DHTable:
    """DH rows plus the frames that tie them to a ZRP arm.

    Attributes:
        rows: one :class:`DHRow` per joint.
        convention: "standard" or "modified".
        base: DH frame 0 in the ZRP base frame (4x4).
        tool: the hand frame (x = u_0t, z = u_0a at the hand point) in DH frame n (4x4).
        name: the arm's name.
        gravity: in base axes, m/s^2.
    """

    rows: tuple[DHRow, ...]
    convention: str = "standard"
    base: np.ndarray = field(default_factory=lambda: np.eye(4))
    tool: np.ndarray = field(default_factory=lambda: np.eye(4))
    name: str = "dh-arm"
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.80665)


def _rx(alpha: float) -> np.ndarray:
    c, s = np.cos(alpha), np.sin(alpha)
    return rigid(np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]]), np.zeros(3))


def _rz(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return rigid(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), np.zeros(3))


def _tx(a: float) -> np.ndarray:
    return rigid(np.eye(3), np.array([a, 0.0, 0.0]))


def _tz(d: float) -> np.ndarray:
    return rigid(np.eye(3), np.array([0.0, 0.0, d]))


def dh_transform(row: DHRow, convention: str = "standard", q: float = 0.0) -> np.ndarray:
    """T_{i-1,i} of one row at joint value q."""
    theta = row.theta + (q if row.type == "R" else 0.0)
    d = row.d + (q if row.type == "P" else 0.0)
    if convention == "standard":
        return _rz(theta) @ _tz(d) @ _tx(row.a) @ _rx(row.alpha)
    return _rx(row.alpha) @ _tx(row.a) @ _rz(theta) @ _tz(d)


def _row(value, i: int) -> DHRow:
    if isinstance(value, DHRow):
        row = value
    else:
        try:
            items = list(value)
        except TypeError:
            raise ModelError(f"DH table: row {i + 1}: expected (a, alpha, d, theta[, type]), "
                             f"got {value!r}") from None
        if len(items) not in (4, 5):
            raise ModelError(f"DH table: row {i + 1}: expected (a, alpha, d, theta[, type]), "
                             f"got {value!r}")
        try:
            row = DHRow(*(float(x) for x in items[:4]), *(items[4:]))
        except (TypeError, ValueError):
            raise ModelError(f"DH table: row {i + 1}: not numeric: {value!r}") from None
    if row.type not in ("R", "P"):
        raise ModelError(f"DH table: row {i + 1}: type must be 'R' or 'P', got {row.type!r}")
    if not np.all(np.isfinite([row.a, row.alpha, row.d, row.theta])):
        raise ModelError(f"DH table: row {i + 1}: NaN or inf in {row!r}")
    return row


def _inertia(value, i: int) -> np.ndarray:
    if value is None:
        return DEFAULT_INERTIA * np.eye(3)
    a = np.asarray(value, dtype=float)
    if a.shape == (6,):
        ixx, iyy, izz, ixy, ixz, iyz = a
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    if a.shape != (3, 3):
        raise ModelError(f"DH table: row {i + 1}: inertia: expected 3x3 or 6 numbers, got "
                         f"shape {a.shape}")
    return a


def from_dh(
    table: DHTable | Sequence,
    convention: str | None = None,
    *,
    base: np.ndarray | None = None,
    tool: np.ndarray | None = None,
    name: str | None = None,
    gravity=None,
) -> Arm:
    """The ZRP arm (SI) of a DH table.

    The zero position is q = 0. Joint k's axis u_0k is z_{k-1} (standard) or z_k (modified) at
    q = 0, its centre that frame's origin; link k+1 is the link joint k moves, its mass
    properties given in its DH frame (or the defaults, see :class:`DHRow`). The hand frame is
    DH frame n times ``tool``.

    Args:
        table: a :class:`DHTable`, or rows: :class:`DHRow` or tuples (a, alpha, d, theta[, type]).
        convention: "standard" or "modified" (default: the table's, else "standard").
        base, tool, name, gravity: override the table's (defaults: identity, identity,
            "dh-arm", standard gravity along -z).

    Raises:
        ModelError: a malformed row or an unknown convention.
    """
    if isinstance(table, DHTable):
        if convention is not None and convention != table.convention:
            raise ModelError(f"DH table: convention {convention!r} given for a "
                             f"{table.convention!r} table")
        convention = table.convention
        rows, defaults = table.rows, table
    else:
        rows, defaults = table, DHTable(())
    convention = convention or "standard"
    if convention not in CONVENTIONS:
        raise ModelError(f"DH table: unknown convention {convention!r}; valid: {CONVENTIONS}")
    rows = [_row(r, i) for i, r in enumerate(rows)]
    if not rows:
        raise ModelError("DH table: no rows")
    base = np.asarray(defaults.base if base is None else base, dtype=float)
    tool = np.asarray(defaults.tool if tool is None else tool, dtype=float)
    frames = [base]
    for row in rows:
        frames.append(frames[-1] @ dh_transform(row, convention))
    n = len(rows)
    # joint i turns about z_{i-1} (standard) or z_i (modified), at that frame's origin
    joint_frames = frames[:-1] if convention == "standard" else frames[1:]
    centres = np.array([T[:3, 3] for T in joint_frames])
    axes = np.array([T[:3, 2] for T in joint_frames])
    G = np.empty((n, 3))
    inertia = np.empty((n, 3, 3))
    mass = np.empty(n)
    for i, row in enumerate(rows):
        T = frames[i + 1]  # link i's frame
        com = np.zeros(3) if row.com is None else np.asarray(row.com, dtype=float)
        G[i] = T[:3, :3] @ com + T[:3, 3]
        inertia[i] = T[:3, :3] @ _inertia(row.inertia, i) @ T[:3, :3].T
        mass[i] = DEFAULT_MASS if row.mass is None else float(row.mass)
    hand = frames[-1] @ tool
    h = hand[:3, 3]
    return Arm(
        axes=axes / np.linalg.norm(axes, axis=1, keepdims=True),
        c=G - centres,
        d=np.vstack([centres[1:], h[None]]) - G,
        mass=mass,
        inertia=0.5 * (inertia + inertia.transpose(0, 2, 1)),
        prismatic=np.array([r.type == "P" for r in rows]),
        limits=np.array([r.limits for r in rows], dtype=float),
        joint_names=tuple(r.name or f"joint{i + 1}" for i, r in enumerate(rows)),
        name=defaults.name if name is None else name,
        origin=centres[0],
        gravity=np.asarray(defaults.gravity if gravity is None else gravity, dtype=float),
        hand_axial=hand[:3, 2],
        hand_transverse=hand[:3, 0],
        source=f"<DH table, {convention}>",
        **{f: np.array([float(getattr(r, f)) for r in rows]) for f in PASSIVE},
    )


# -- ZRP -> DH ------------------------------------------------------------------------------


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _perpendicular(z: np.ndarray, hint: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to z, along the part of ``hint`` perpendicular to it."""
    for v in (hint, np.array([1.0, 0, 0]), np.array([0, 1.0, 0])):
        w = v - (v @ z) * z
        if np.linalg.norm(w) > 1e-6:
            return _unit(w)
    raise AssertionError("unreachable")


def _common_normal(o: np.ndarray, z: np.ndarray, p: np.ndarray, u: np.ndarray,
                   x_prev: np.ndarray, scale: float, k: int, names, parallel_tol: float):
    """Common normal of the lines (o, z) and (p, u): (x, foot on (o, z), foot on (p, u)).

    Parallel lines: the normal through o (so that the previous d is 0); coincident lines: the
    previous x.
    """
    n = np.cross(z, u)
    s = np.linalg.norm(n)
    angle = np.arctan2(s, abs(z @ u))
    if angle < _PARALLEL:
        w = p - o
        w_perp = w - (w @ z) * z
        if np.linalg.norm(w_perp) <= 1e-12 * scale:
            return x_prev, o, o
        return _unit(w_perp), o, o + w_perp
    if angle < parallel_tol:
        warnings.warn(
            f"joints {k} ({names[k - 1]}) and {k + 1} ({names[k]}): axes {angle:.3g} rad from "
            f"parallel; their common normal is ill-conditioned, so the DH parameters (d, a, "
            f"theta) change by about offset/angle for a change of the angle (the ZRP "
            f"description does not: it has no common normals)",
            DHConditioningWarning, stacklevel=4,
        )
    # closest points o + t1 z and p + t2 u (|z| = |u| = 1)
    w0 = o - p
    b, dd, e = z @ u, z @ w0, u @ w0
    denom = s * s  # = 1 - (z.u)^2, without its cancellation near parallel
    t1 = (b * e - dd) / denom
    t2 = (e - b * dd) / denom
    return n / s, o + t1 * z, p + t2 * u


def _angle(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> float:
    """Angle from a to b about axis (a, b perpendicular to axis)."""
    return float(np.arctan2(np.cross(a, b) @ axis, a @ b))


def _frame(x: np.ndarray, z: np.ndarray, o: np.ndarray) -> np.ndarray:
    x = _unit(x - (x @ z) * z)
    return rigid(np.column_stack([x, np.cross(z, x), z]), o)


def to_dh(arm: Arm, convention: str = "standard", *,
          parallel_tol: float = PARALLEL_TOL) -> DHTable:
    """DH parameters of the arm (SI) at its zero position, with base and tool frames and the
    links' mass properties in their DH frames, so that :func:`from_dh` gives the arm back.

    Frame 0 (standard) is on joint 1's axis at its centre, x along the base x axis's part
    perpendicular to it; the last frame's x points from the last axis to the hand point.

    Warns:
        DHConditioningWarning: neighbouring axes closer to parallel than ``parallel_tol`` (rad)
            but not parallel: the common normal, hence d and a, are ill-conditioned.
    """
    if convention not in CONVENTIONS:
        raise ModelError(f"to_dh: unknown convention {convention!r}; valid: {CONVENTIONS}")
    si = arm.to_si()
    n = si.n
    p, u = si.joint_centres, si.axes
    h = si.hand_point
    scale = max(np.abs(si.b).max(), np.abs(si.origin).max(), 1e-3)
    names = si.joint_names
    frames = []  # DH frames 0..n in base coordinates
    if convention == "standard":
        z = u[0]
        frames.append(_frame(_perpendicular(z, np.array([1.0, 0, 0])), z, p[0]))
        for i in range(1, n):  # frame i: z_i = u_{i+1}, x_i the normal z_{i-1} -> z_i
            T = frames[-1]
            x, _, foot = _common_normal(T[:3, 3], T[:3, 2], p[i], u[i], T[:3, 0], scale, i,
                                        names, parallel_tol)
            frames.append(_frame(x, u[i], foot))
        T = frames[-1]
        z = T[:3, 2]
        w = h - T[:3, 3]
        w_perp = w - (w @ z) * z
        x = _unit(w_perp) if np.linalg.norm(w_perp) > 1e-12 * scale else T[:3, 0]
        frames.append(_frame(x, z, h))
    else:
        feet = [p[0]]  # where the previous normal meets axis i (frame i's origin if d_i = 0)
        origins, xs = [], []
        x_prev = _perpendicular(u[0], np.array([1.0, 0, 0]))
        for i in range(n - 1):
            x, o, foot = _common_normal(feet[i], u[i], p[i + 1], u[i + 1], x_prev, scale,
                                        i + 1, names, parallel_tol)
            origins.append(o)
            xs.append(x)
            feet.append(foot)
            x_prev = x
        w = h - feet[-1]
        w_perp = w - (w @ u[-1]) * u[-1]
        xs.append(_unit(w_perp) if np.linalg.norm(w_perp) > 1e-12 * scale else x_prev)
        origins.append(feet[-1])
        link_frames = [_frame(x, u[i], origins[i]) for i, x in enumerate(xs)]
        frames = [link_frames[0], *link_frames]  # frame 0 = frame 1 at q = 0
    rows = []
    for i in range(n):
        A, B = frames[i], frames[i + 1]
        xa, za, oa = A[:3, 0], A[:3, 2], A[:3, 3]
        xb, zb, ob = B[:3, 0], B[:3, 2], B[:3, 3]
        if convention == "standard":
            theta = _angle(xa, xb, za)
            d = float((ob - oa) @ za)
            a = float((ob - oa) @ xb)
            alpha = _angle(za, zb, xb)
        else:
            a = float((ob - oa) @ xa)
            alpha = _angle(za, zb, xa)
            d = float((ob - oa) @ zb)
            theta = _angle(xa, xb, zb)
        R = B[:3, :3]
        rows.append(DHRow(
            a=a, alpha=alpha, d=d, theta=theta, type=si.joint_types[i], name=names[i],
            mass=float(si.mass[i]), com=tuple(R.T @ (si.mass_centres[i] - ob)),
            inertia=R.T @ si.inertia[i] @ R, limits=tuple(si.limits[i]),
            **{f: float(getattr(si, f)[i]) for f in PASSIVE},
        ))
    hand = rigid(si.hand_rotation, h)
    return DHTable(
        rows=tuple(rows), convention=convention, base=frames[0],
        tool=np.linalg.inv(frames[-1]) @ hand, name=si.name, gravity=tuple(si.gravity),
    )
