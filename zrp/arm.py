"""The ZRP arm: the data model that every zrp algorithm reads.

Numbering follows the paper: joints k = 1..n; link 1 is the fixed base, joint k connects link k
to link k+1, link n+1 is the hand. In code the joints are indexed ``j = k - 1 = 0..n-1``, and
the row ``j`` of every per-joint array describes joint k together with the link it moves,
link k+1, exactly as a row of the paper's Tables 1 and 2 does.

All vectors are in base coordinates at the zero reference position.

============  ==================  ===========  ==============================================
field         paper symbol        shape        meaning
============  ==================  ===========  ==============================================
``axes``      u_0k                (n, 3)       unit vector along joint k
``c``         c_0,k+1             (n, 3)       centre of joint k -> mass centre G_k+1
``d``         d_0,k+1             (n, 3)       G_k+1 -> centre of joint k+1 (hand point h
                                               after the last joint)
``b``         b_0,k+1 = c + d     (n, 3)       body vector of link k+1
``mass``      m_k+1 = W_k+1 / g   (n,)         mass of link k+1, force*s^2/length
``inertia``   [I^G_0,k+1]         (n, 3, 3)    inertia of link k+1 about G_k+1, base axes,
                                               force*length*s^2
``prismatic`` type of joint k     (n,)         True for "P", False for "R"
``distal``    collar of joint k   (n,)         True when the prismatic collar is on link k+1
                                               (eqs 7, 8); ignored for revolute joints
``limits``                        (n, 2)       joint range, -inf/inf where unknown
``origin``    centre of joint 1   (3,)         in base coordinates
``gravity``   g                   (3,)         length/s^2, base axes
``hand_axial``       u_0a         (3,)         hand's axial unit vector at the zero position
``hand_transverse``  u_0t         (3,)         hand's transverse unit vector
``damping``                       (n,)         viscous joint damping, effort per unit rate
``friction``                      (n,)         dry (Coulomb) joint friction, an effort
``armature``                      (n,)         reflected rotor inertia of joint k, added to
                                               H_kk by a simulator (inertia, or mass for "P")
============  ==================  ===========  ==============================================

The last three are the passive terms a URDF or MJCF joint carries (``<dynamics damping
friction>``, MJCF ``armature``, ``damping``, ``frictionloss``): not part of the paper's
rigid-body model, so no zrp dynamics function uses them, but kept with the arm so that a
conversion or a ``zrp diff`` loses none of the file. Each is >= 0, zero by default, in the
arm's units like the effort of its joint (force*length for "R", force for "P") divided by the
joint's rate (damping) or acceleration (armature).

Names, kept through the converters so that a chain's ends mean the same in every file:
``joint_names`` (one per joint), ``link_names`` (link k+1, the one joint k moves),
``base_link`` (link 1) and ``tip_link`` (the frame carrying the tool frame).

Glossary (paper -> URDF / MJCF / Pinocchio / MuJoCo): u_0k -> ``<axis xyz>`` /
``joint axis`` / ``model.joints[i]`` axis / ``jnt_axis``; c, d -> ``<joint origin>`` and
``<inertial origin>`` / ``body pos`` and ``inertial pos`` / ``model.jointPlacements`` and
``model.inertias[i].lever`` / ``body_pos``, ``body_ipos``; m -> ``<mass>`` / ``body_mass``;
I^G -> ``<inertia>`` / ``fullinertia`` / ``model.inertias[i].inertia`` / ``body_inertia``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .errors import ModelError, printable
from .units import SI, Units

# A principal moment may exceed the sum of the other two by this much relative to the trace
# before the triangle inequality counts as violated (round-off of rotated tensors).
_TRIANGLE_RTOL = 1e-9
# Unit vectors must have |u| = 1 to this tolerance (files print about 15 digits).
_UNIT_TOL = 1e-9
# b = c + d to this tolerance relative to the arm's size.
_B_RTOL = 1e-9
# Largest magnitude of a length, mass, inertia or gravity component: a product of six such
# numbers (m g c, I qd qd, the m c c of the mass matrix times rates ...) stays below 1e300,
# so what loads never overflows double precision in the dynamics.
MAX_MAGNITUDE = 1e50
#: the passive terms of each joint (see the module docstring), kept beside the rigid body model
PASSIVE = ("damping", "friction", "armature")


def _name_problem(name: object) -> str | None:
    """Why ``name`` cannot name an arm or a joint, or None."""
    if not isinstance(name, str):
        return f"expected a string, got {type(name).__name__} {printable(repr(name))}"
    if not name.strip():
        return "empty"
    if printable(name) != name:
        return f"control characters in '{printable(name)}'"
    return None


def _checked_names(src: str, names, n: int, what: str) -> tuple[str, ...]:
    """``names`` as a tuple of ``n`` names of joints or links (``what``: joints 1..n, links
    2..n+1 in the paper's numbering), each a printable non-empty string, none used twice; or a
    ModelError naming the first problem."""
    names = tuple(names)
    if len(names) != n:
        raise ModelError(f"{src}: {what} names: expected {n}, got {len(names)}")
    for j, name in enumerate(names):
        if _name_problem(name):
            k = j + (2 if what == "link" else 1)
            raise ModelError(f"{src}: {what} {k}: name: {_name_problem(name)}")
    dup = next((x for x in names if names.count(x) > 1), None)
    if dup is not None:
        raise ModelError(f"{src}: {what} name {dup!r} is used twice")
    return names


def _where(source: str, j: int | None, name: str | None, fld: str) -> str:
    """'file: joint 3 (elbow): field' prefix for error messages."""
    parts = [source]
    if j is not None:
        parts.append(f"joint {j + 1}" + (f" ({printable(name)})" if name else ""))
    parts.append(fld)
    return ": ".join(parts)


def check_axis(where: str, axis: np.ndarray) -> None:
    """A joint axis must be a unit vector (``where``: the message prefix naming the field)."""
    norm = np.linalg.norm(axis)
    if norm == 0.0:
        raise ModelError(f"{where}: zero vector {axis.tolist()}")
    if abs(norm - 1.0) > _UNIT_TOL:
        raise ModelError(f"{where}: must be a unit vector, got {axis.tolist()} (norm {norm:.12g})")


def check_mass(where, mass: float, inertia: np.ndarray, floor: float) -> None:
    """A body's mass >= 0 and its inertia symmetric positive semi-definite, to round-off
    judged against ``floor`` (the model's :meth:`Arm.moment_scale`); ``where(field)`` gives the
    message prefix."""
    if mass < 0:
        raise ModelError(f"{where('mass')}: must be >= 0, got {float(mass)!r}")
    scale = max(np.abs(inertia).max(), 1e-300)
    if np.abs(inertia - inertia.T).max() > 1e-12 * scale:
        raise ModelError(f"{where('inertia')}: not symmetric: {inertia.tolist()}")
    moments = np.linalg.eigvalsh(inertia)
    if moments[0] < -1e-12 * max(scale, floor):
        raise ModelError(
            f"{where('inertia')}: not positive semi-definite, principal moments "
            f"{moments.tolist()}"
        )


def triangle_violation(inertia: np.ndarray, floor: float) -> tuple[float, float, float] | None:
    """The principal moments of ``inertia`` if they violate A + B >= C beyond round-off."""
    a, b, c = np.linalg.eigvalsh(inertia)
    if a + b < c - _TRIANGLE_RTOL * max(a + b + c, 1e-3 * floor):
        return a, b, c
    return None


@dataclass(frozen=True, eq=False)
class Arm:
    """A serial manipulator in the (extended) zero reference position description.

    Construct it with :func:`zrp.load`, :func:`zrp.loads`, directly from arrays or with a
    converter; the constructor validates every field and raises :class:`zrp.ModelError`
    naming the joint and field. See the module docstring for the fields.
    """

    axes: np.ndarray
    c: np.ndarray
    d: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    prismatic: np.ndarray
    distal: np.ndarray | None = None
    limits: np.ndarray | None = None
    joint_names: tuple[str, ...] | None = None
    link_names: tuple[str, ...] | None = None
    base_link: str = "base"
    tip_link: str = "hand"
    name: str = "arm"
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gravity: np.ndarray | None = None
    hand_axial: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    hand_transverse: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    units: Units = SI
    source: str = "<arm>"
    damping: np.ndarray | None = None
    friction: np.ndarray | None = None
    armature: np.ndarray | None = None

    def __post_init__(self):
        src = self.source
        set_ = object.__setattr__

        def arr(value, shape, fld, dtype=float):
            if dtype is bool:
                a = np.asarray(value)
                if a.dtype != bool and not (a.dtype.kind in "iu" and np.isin(a, (0, 1)).all()):
                    raise ModelError(f"{src}: {fld}: expected booleans, got {printable(value)}")
            try:
                a = np.array(value, dtype=dtype)
            except (TypeError, ValueError, OverflowError) as exc:
                raise ModelError(f"{src}: {fld}: not numeric ({exc})") from None
            if a.shape != shape:
                raise ModelError(f"{src}: {fld}: expected shape {shape}, got {a.shape}")
            if dtype is float:
                bad = ~np.isfinite(a) | (np.abs(np.nan_to_num(a)) > MAX_MAGNITUDE)
                if bad.any():
                    idx = tuple(int(i) for i in np.argwhere(bad)[0])
                    j = idx[0] if a.ndim > 1 or shape == (n,) else None
                    what = ("NaN or inf" if not np.isfinite(a[idx]) else
                            f"{float(a[idx]):g} is beyond {MAX_MAGNITUDE:g} in magnitude (the "
                            f"dynamics would overflow)")
                    name = names[j] if j is not None and j < len(names) else None
                    row = np.atleast_1d(a[j]) if j is not None else a
                    shown = f" in {row.tolist()}" if 1 < row.size <= 9 else ""
                    raise ModelError(f"{_where(src, j, name, fld)}: {what}{shown}")
            a.setflags(write=False)
            return a

        axes = np.array(self.axes, dtype=float)
        if axes.ndim != 2 or axes.shape[1] != 3:
            raise ModelError(f"{src}: axes: expected shape (n, 3), got {axes.shape}")
        n = axes.shape[0]
        if n == 0:
            raise ModelError(f"{src}: an arm has at least one joint, got 0")
        if _name_problem(self.name):
            raise ModelError(f"{src}: name: {_name_problem(self.name)}")
        names = self.joint_names
        names = tuple(f"joint{j + 1}" for j in range(n)) if names is None else names
        set_(self, "joint_names", _checked_names(src, names, n, "joint"))
        set_(self, "axes", arr(axes, (n, 3), "axis"))
        set_(self, "c", arr(self.c, (n, 3), "c"))
        set_(self, "d", arr(self.d, (n, 3), "d"))
        set_(self, "mass", arr(self.mass, (n,), "mass"))
        set_(self, "inertia", arr(self.inertia, (n, 3, 3), "inertia"))
        set_(self, "prismatic", arr(self.prismatic, (n,), "type", dtype=bool))
        distal = np.zeros(n, bool) if self.distal is None else self.distal
        set_(self, "distal", arr(distal, (n,), "collar", dtype=bool))
        lim = np.tile([-np.inf, np.inf], (n, 1)) if self.limits is None else self.limits
        try:
            lim = np.array(lim, dtype=float)
        except (TypeError, ValueError, OverflowError) as exc:
            raise ModelError(f"{src}: limits: not numeric ({exc})") from None
        if lim.shape != (n, 2) or np.any(np.isnan(lim)):
            raise ModelError(f"{src}: limits: expected (n, 2) non-NaN, got {lim.tolist()}")
        arr(np.where(np.isinf(lim), 0.0, lim), (n, 2), "limits")  # finite ones: in range
        lim.setflags(write=False)
        set_(self, "limits", lim)
        links = self.link_names
        default = tuple(f"link{j + 2}" for j in range(n))
        if links is None or tuple(links) == tuple(f"link{j + 2}" for j in range(len(links))):
            links = default  # the default names of any length: e.g. replace() of the axes
        set_(self, "link_names", _checked_names(src, links, n, "link"))
        for fld in ("base_link", "tip_link"):
            if _name_problem(getattr(self, fld)):
                raise ModelError(f"{src}: {fld}: {_name_problem(getattr(self, fld))}")
        if not isinstance(self.units, Units):
            raise ModelError(f"{src}: units: expected zrp.Units, got {self.units!r}")
        set_(self, "origin", arr(self.origin, (3,), "origin"))
        g = (0.0, 0.0, -self.units.standard_gravity) if self.gravity is None else self.gravity
        set_(self, "gravity", arr(g, (3,), "gravity"))
        set_(self, "hand_axial", arr(self.hand_axial, (3,), "hand.axial"))
        set_(self, "hand_transverse", arr(self.hand_transverse, (3,), "hand.transverse"))
        for fld in PASSIVE:
            value = getattr(self, fld)
            if value is not None and np.ndim(value) == 1 and not np.any(value):
                value = None  # the default (none) of any length: e.g. replace() of the axes
            set_(self, fld, arr(np.zeros(n) if value is None else value, (n,), fld))
        self._check()

    # -- validation ---------------------------------------------------------------------------

    def _check(self) -> None:
        src = self.source
        floor = self.moment_scale()  # of the whole arm: once, not per joint
        for j in range(self.n):
            where = lambda fld, j=j: _where(src, j, self.joint_names[j], fld)  # noqa: E731
            check_axis(where("axis"), self.axes[j])
            check_mass(where, self.mass[j], self.inertia[j], floor)
            for fld in PASSIVE:
                value = float(getattr(self, fld)[j])
                if value < 0:
                    raise ModelError(f"{where(fld)}: must be >= 0, got {value!r}")
            if self.distal[j] and not self.prismatic[j]:
                raise ModelError(f"{where('collar')}: only prismatic joints have a collar")
            lower, upper = self.limits[j]
            if lower > upper:
                raise ModelError(
                    f"{where('limits')}: lower > upper in {self.limits[j].tolist()}"
                )
        for fld, u in (("hand.axial", self.hand_axial), ("hand.transverse", self.hand_transverse)):
            if abs(np.linalg.norm(u) - 1.0) > _UNIT_TOL:
                raise ModelError(f"{src}: {fld}: must be a unit vector, got {u.tolist()}")
        if abs(self.hand_axial @ self.hand_transverse) > _UNIT_TOL:
            raise ModelError(
                f"{src}: hand: axial {self.hand_axial.tolist()} and transverse "
                f"{self.hand_transverse.tolist()} are not orthogonal"
            )

    def moment_scale(self) -> float:
        """The arm's largest moment of inertia, or its heaviest link's mass times its reach
        squared if larger: what round-off in an inertia is judged against (a point mass
        written as entries of 1e-20, icub's hips and head, has no moments of its own to
        compare with)."""
        if self.n == 0:
            return 1e-300
        reach = float(np.linalg.norm(self.b, axis=-1).max())
        return max(float(np.abs(self.inertia).max()), float(self.mass.max()) * reach**2,
                   1e-300)

    def triangle_violations(self) -> list[str]:
        """Links whose principal moments violate A + B >= C (no rigid body has them)."""
        out = []
        floor = self.moment_scale()
        for j in range(self.n):
            bad = triangle_violation(self.inertia[j], floor)
            if bad is not None:
                a, b, c = bad
                out.append(
                    f"{self.source}: joint {j + 1} ({self.joint_names[j]}): inertia of link "
                    f"{j + 2} violates the triangle inequality: principal moments "
                    f"{a:.6g} + {b:.6g} < {c:.6g}; no rigid body has this inertia"
                )
        return out

    # -- derived quantities ---------------------------------------------------------------------

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.axes.shape[0]

    @property
    def b(self) -> np.ndarray:
        """Body vectors b_0,k+1 = c_0,k+1 + d_0,k+1, shape (n, 3)."""
        return self.c + self.d

    @property
    def joint_types(self) -> tuple[str, ...]:
        """'R' or 'P' per joint."""
        return tuple("P" if p else "R" for p in self.prismatic)

    @property
    def collars(self) -> tuple[str, ...]:
        """'proximal' (collar on link k) or 'distal' (on link k+1) per joint."""
        return tuple("distal" if x else "proximal" for x in self.distal)

    @property
    def joint_centres(self) -> np.ndarray:
        """Centres of joints 1..n at the zero position, shape (n, 3): origin + b_02 + ... ."""
        return self.origin + np.concatenate([np.zeros((1, 3)), np.cumsum(self.b, axis=0)[:-1]])

    @property
    def mass_centres(self) -> np.ndarray:
        """Mass centres G_2..G_n+1 at the zero position, shape (n, 3)."""
        return self.joint_centres + self.c

    @property
    def hand_point(self) -> np.ndarray:
        """Hand point h at the zero position, shape (3,)."""
        return self.origin + self.b.sum(axis=0)

    @property
    def hand_rotation(self) -> np.ndarray:
        """Tool frame at the zero position: columns (u_0t, u_0a x u_0t, u_0a)."""
        from .rotation import rotation_from_hand_vectors

        return rotation_from_hand_vectors(self.hand_axial, self.hand_transverse)

    # -- conversions ----------------------------------------------------------------------------

    def replace(self, **changes) -> Arm:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def to_units(self, units: Units) -> Arm:
        """The same arm in other units (all conversion factors live in :mod:`zrp.units`)."""
        if units == self.units:
            return self
        L = self.units.length_to_si / units.length_to_si
        M = self.units.mass_to_si / units.mass_to_si
        J = self.units.inertia_to_si / units.inertia_to_si
        lin = np.where(self.prismatic, L, 1.0)[:, None]
        # an effort: force for a prismatic joint, force*length for a revolute one
        effort = np.where(self.prismatic, 1.0, L) * (self.units.force_to_si / units.force_to_si)
        return replace(
            self,
            armature=self.armature * effort / lin[:, 0],
            damping=self.damping * effort / lin[:, 0],
            friction=self.friction * effort,
            c=self.c * L,
            d=self.d * L,
            mass=self.mass * M,
            inertia=self.inertia * J,
            limits=self.limits * lin,
            origin=self.origin * L,
            gravity=self.gravity * L,
            units=units,
        )

    def to_si(self) -> Arm:
        """The same arm in SI units (m, N, kg, kg m^2)."""
        return self.to_units(SI)

    def joint_scale_to_si(self) -> np.ndarray:
        """Per-joint factor taking q (rad or length) to SI (rad or m), shape (n,)."""
        return np.where(self.prismatic, self.units.length_to_si, 1.0)

    def effort_scale_to_si(self) -> np.ndarray:
        """Per-joint factor taking tau (force*length or force) to SI (N m or N), shape (n,)."""
        return np.where(self.prismatic, self.units.force_to_si, self.units.torque_to_si)

    def isclose(self, other: Arm, rtol: float = 1e-12, atol: float = 0.0) -> bool:
        """Same arm to a relative tolerance on every numeric field (scale: largest entry)."""
        if self.n != other.n or self.units != other.units:
            return False
        if not (np.array_equal(self.prismatic, other.prismatic)):
            return False
        pairs = [
            (self.axes, other.axes),
            (self.c, other.c),
            (self.d, other.d),
            (self.mass, other.mass),
            (self.inertia, other.inertia),
            (self.origin, other.origin),
            (self.gravity, other.gravity),
            (self.hand_axial, other.hand_axial),
            (self.hand_transverse, other.hand_transverse),
            *((getattr(self, f), getattr(other, f)) for f in PASSIVE),
        ]
        for a, b in pairs:
            scale = max(np.abs(a).max(initial=0.0), np.abs(b).max(initial=0.0), 1e-300)
            if np.abs(a - b).max(initial=0.0) > atol + rtol * scale:
                return False
        return True

    def __repr__(self) -> str:
        return (
            f"Arm(name={self.name!r}, n={self.n}, types={''.join(self.joint_types)!r}, "
            f"units={self.units.length}/{self.units.force})"
        )
