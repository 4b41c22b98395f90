"""The ZRP robot: a kinematic tree, its base fixed or floating, in the zero reference position.

The paper describes a serial arm by its joint axes u_0k and body vectors c_0,k+1, d_0,k+1 in
base coordinates at the zero position (:class:`zrp.Arm`). A tree has no single "next joint",
so its description names points instead of vectors between them; everything is still in base
coordinates at the zero position, and every link's own axes are the base axes there:

================  ==========  ===========================================================
field             shape       meaning
================  ==========  ===========================================================
``parents``       (n,)        the joint each joint hangs from (the link it is fixed to is
                              the one that joint moves); -1 for the base link. A parent
                              comes before its children (depth-first in file order)
``axes``          (n, 3)      u_0k, unit vector along joint k
``centres``       (n, 3)      the centre of joint k: a point on a revolute axis; for a
                              prismatic joint, the point of the moved link that lies there
                              at q_k = 0
``prismatic``     (n,)        True for "P", False for "R"
``mass``          (n,)        mass of the link joint k moves (force*s^2/length)
``com``           (n, 3)      its mass centre G at the zero position
``inertia``       (n, 3, 3)   its inertia about G, base axes
``base_mass``,    ()/(3,)/    the base link's own mass properties (used when the base
``base_com``,     (3, 3)      floats; a fixed base carries them for the record)
``base_inertia``
``floating``                  whether the base is free: a 6-DoF joint at the base frame's
                              origin, MuJoCo's free joint (see below)
``frames``                    named frames fixed to links: :class:`Frame` (a link's own
                              frame where a file gives one, tool frames, sites, fixed links
                              folded into a parent). A link without a frame of its name has
                              its frame at its joint's centre in base axes; the base link's
                              frame is the base frame
``geometry``                  the links' shapes, :class:`Geom` (visual and collision boxes,
                              cylinders, spheres, capsules, meshes): carried from file to file
                              by the converters; the rigid-body algorithms never read them
``mimics``                    joints that follow others, :class:`Mimic` (URDF ``<mimic>``, MJCF
                              joint equalities): kept for conversion; the dynamics treats
                              every joint as independent
================  ==========  ===========================================================

Per joint also ``distal`` (prismatic collar on the moved link), ``limits``, the passive terms
``armature``, ``damping`` and ``friction`` (kept for comparison and conversion; the rigid-body
algorithms ignore them), ``joint_names`` and ``link_names`` (the link each joint moves).

Coordinates, MuJoCo's, so that ``qpos``, ``qvel``, ``qacc`` and ``qfrc`` arrays pass straight
in and out: with a floating base ``q = [p, quat, q_joints]`` (``nq = n + 7``): p the base
frame's origin in world coordinates, quat = (w, x, y, z) the base frame's orientation;
``v = [pdot, omega, qd_joints]`` (``nv = n + 6``): pdot in world axes, omega the base's angular
velocity in base axes; accelerations are the time derivatives of v, generalized forces are
dual to v (a world-axes force on the base origin, then a moment in base axes). The world
frame is the base frame at the zero position. With a fixed base, q = q_joints.

The serial arm of the paper is the tree whose parents are 0, 1, ..., n-2 (:meth:`from_arm`);
:meth:`chain` cuts the serial arm between two links out of a tree, exactly as the importers
of :mod:`zrp.converters` do from a file.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .arm import (
    MAX_MAGNITUDE,
    Arm,
    _checked_names,
    _name_problem,
    check_axis,
    check_mass,
    triangle_violation,
)
from .errors import ModelError, printable
from .units import SI, Units

#: a frame's rotation must be orthonormal to this tolerance
_ORTHO_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class Frame:
    """A named frame fixed to a link, at the zero position in base coordinates.

    Attributes:
        name: unique among the robot's frames.
        link: the link it is fixed to (a link name of the robot, or its base link).
        position: its origin, ``(3,)``.
        rotation: its axes as columns, ``(3, 3)`` (identity by default).
    """

    name: str
    link: str
    position: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self):
        object.__setattr__(self, "position", np.array(self.position, dtype=float))
        object.__setattr__(self, "rotation", np.array(self.rotation, dtype=float))
        self.position.setflags(write=False)
        self.rotation.setflags(write=False)


#: the shapes a :class:`Geom` can be -> the sizes it is given by (lengths, in the robot's units)
GEOM_KINDS: dict[str, tuple[str, ...]] = {
    "box": ("length x", "length y", "length z"),  # full side lengths, URDF's <box size>
    "cylinder": ("radius", "length"),  # along its z axis, centred
    "capsule": ("radius", "length"),  # the cylinder between the caps' centres, along z
    "sphere": ("radius",),
    "mesh": (),  # the file's vertices, times ``scale``
}
#: what a :class:`Geom` is for: seen, or touched (contacts)
GEOM_ROLES = ("visual", "collision")


@dataclass(frozen=True, eq=False)
class Geom:
    """A shape fixed to a link, at the zero position in base coordinates, for conversion and
    comparison of files (a usable simulation model needs its shapes; the dynamics does not).

    Attributes:
        link: the link it is fixed to (a link name of the robot, or its base link).
        kind: a key of :data:`GEOM_KINDS`.
        size: the sizes :data:`GEOM_KINDS` lists for the kind (none for a mesh).
        position, rotation: its frame (origin; axes as columns).
        role: ``"visual"`` or ``"collision"``.
        mesh: the mesh file (an absolute path, or a path as the file gave it); meshes only.
        scale: the mesh's scale per axis.
        rgba: its colour, red green blue alpha in [0, 1], or None (the format's default).
        name: its name in the file, if it had one.
    """

    link: str
    kind: str
    size: np.ndarray = field(default_factory=lambda: np.zeros(0))
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    role: str = "visual"
    mesh: str | None = None
    scale: np.ndarray = field(default_factory=lambda: np.ones(3))
    rgba: tuple[float, float, float, float] | None = None
    name: str | None = None

    def __post_init__(self):
        for fld in ("size", "position", "rotation", "scale"):
            a = np.array(getattr(self, fld), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, fld, a)
        if self.rgba is not None:
            object.__setattr__(self, "rgba", tuple(float(x) for x in self.rgba))


@dataclass(frozen=True)
class Mimic:
    """A joint that follows another: q_joint = multiplier * q_leader + offset (URDF's
    ``<mimic>``, MJCF's joint equality), kept for conversion; the rigid-body algorithms treat
    both joints as independent.

    Attributes:
        joint, leader: joint names of the robot.
        multiplier, offset: the coupling (offset in rad or length units).
    """

    joint: str
    leader: str
    multiplier: float = 1.0
    offset: float = 0.0


def _where(source: str, j: int | None, name: str | None, fld: str) -> str:
    parts = [source]
    if j is not None:
        parts.append(f"joint {printable(name)!r}" if name else f"joint {j + 1}")
    parts.append(fld)
    return ": ".join(parts)


@dataclass(frozen=True, eq=False)
class Robot:
    """A kinematic tree in the extended ZRP description (see the module docstring).

    Construct it with :func:`zrp.load`, from an arm (:meth:`from_arm`) or from arrays; the
    constructor validates every field and raises :class:`zrp.ModelError` naming the joint and
    field.
    """

    parents: np.ndarray
    axes: np.ndarray
    centres: np.ndarray
    prismatic: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    distal: np.ndarray | None = None
    limits: np.ndarray | None = None
    armature: np.ndarray | None = None
    damping: np.ndarray | None = None
    friction: np.ndarray | None = None
    joint_names: tuple[str, ...] | None = None
    link_names: tuple[str, ...] | None = None
    base_link: str = "base"
    base_mass: float = 0.0
    base_com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    base_inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    floating: bool = False
    frames: tuple[Frame, ...] = ()
    name: str = "robot"
    gravity: np.ndarray | None = None
    units: Units = SI
    source: str = "<robot>"
    geometry: tuple[Geom, ...] = ()
    mimics: tuple[Mimic, ...] = ()

    def __post_init__(self):
        src = self.source
        set_ = object.__setattr__
        axes = np.array(self.axes, dtype=float)
        if axes.ndim != 2 or axes.shape[1] != 3:
            raise ModelError(f"{src}: axes: expected shape (n, 3), got {axes.shape}")
        n = axes.shape[0]
        if _name_problem(self.name):
            raise ModelError(f"{src}: name: {_name_problem(self.name)}")
        names = self.joint_names
        names = tuple(f"joint{j + 1}" for j in range(n)) if names is None else names
        names = _checked_names(src, names, n, "joint")
        set_(self, "joint_names", names)

        def arr(value, shape, fld, dtype=float):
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
                    j = idx[0] if len(shape) and shape[0] == n and fld != "base" else None
                    what = ("NaN or inf" if not np.isfinite(a[idx]) else
                            f"{float(a[idx]):g} is beyond {MAX_MAGNITUDE:g} in magnitude")
                    raise ModelError(f"{_where(src, j, names[j] if j is not None else None, fld)}"
                                     f": {what}")
            a.setflags(write=False)
            return a

        try:
            parents = np.array(self.parents, dtype=np.int64)
        except (TypeError, ValueError, OverflowError) as exc:
            raise ModelError(f"{src}: parents: not integers ({exc})") from None
        if parents.shape != (n,):
            raise ModelError(f"{src}: parents: expected shape ({n},), got {parents.shape}")
        for j, p in enumerate(parents):
            if not -1 <= p < j:
                what = ("itself" if p == j else "a joint after it (a parent comes first; "
                        "a cycle if it hangs below this one)" if p > j else "no joint")
                raise ModelError(f"{_where(src, j, names[j], 'parent')}: {int(p)} is {what}")
        parents.setflags(write=False)
        set_(self, "parents", parents)
        set_(self, "axes", arr(axes, (n, 3), "axis"))
        set_(self, "centres", arr(self.centres, (n, 3), "centre"))
        prismatic = np.asarray(self.prismatic)
        if prismatic.shape != (n,) or not (prismatic.dtype == bool or np.isin(prismatic,
                                                                             (0, 1)).all()):
            raise ModelError(f"{src}: type: expected {n} booleans, got {printable(prismatic)}")
        set_(self, "prismatic", arr(prismatic, (n,), "type", dtype=bool))
        set_(self, "mass", arr(self.mass, (n,), "mass"))
        set_(self, "com", arr(self.com, (n, 3), "com"))
        set_(self, "inertia", arr(self.inertia, (n, 3, 3), "inertia"))
        set_(self, "distal", arr(np.zeros(n, bool) if self.distal is None else self.distal, (n,),
                                 "collar", dtype=bool))
        for fld in ("armature", "damping", "friction"):
            value = getattr(self, fld)
            a = arr(np.zeros(n) if value is None else value, (n,), fld)
            if (a < 0).any():
                j = int(np.argmax(a < 0))
                raise ModelError(f"{_where(src, j, names[j], fld)}: must be >= 0, got "
                                 f"{float(a[j])!r}")
            set_(self, fld, a)
        lim = np.tile([-np.inf, np.inf], (n, 1)) if self.limits is None else self.limits
        try:
            lim = np.array(lim, dtype=float)
        except (TypeError, ValueError, OverflowError) as exc:
            raise ModelError(f"{src}: limits: not numeric ({exc})") from None
        if lim.shape != (n, 2) or np.any(np.isnan(lim)):
            raise ModelError(f"{src}: limits: expected (n, 2) non-NaN, got {lim.tolist()}")
        lim.setflags(write=False)
        set_(self, "limits", lim)
        links = self.link_names
        links = tuple(f"link{j + 1}" for j in range(n)) if links is None else links
        set_(self, "link_names", _checked_names(src, links, n, "link"))
        if _name_problem(self.base_link):
            raise ModelError(f"{src}: base_link: {_name_problem(self.base_link)}")
        if self.base_link in self.link_names:
            raise ModelError(f"{src}: link name {self.base_link!r} is used twice (base link)")
        set_(self, "base_mass", float(arr(self.base_mass, (), "base mass")))
        set_(self, "base_com", arr(self.base_com, (3,), "base com"))
        set_(self, "base_inertia", arr(self.base_inertia, (3, 3), "base inertia"))
        set_(self, "floating", bool(self.floating))
        if not isinstance(self.units, Units):
            raise ModelError(f"{src}: units: expected zrp.Units, got {self.units!r}")
        g = (0.0, 0.0, -self.units.standard_gravity) if self.gravity is None else self.gravity
        set_(self, "gravity", arr(g, (3,), "gravity"))
        set_(self, "frames", tuple(self.frames))
        set_(self, "geometry", tuple(self.geometry))
        set_(self, "mimics", tuple(self.mimics))
        self._check()

    # -- validation ---------------------------------------------------------------------------

    def _check(self) -> None:
        src = self.source
        floor = self.moment_scale()
        for j in range(self.n):
            where = lambda fld, j=j: _where(src, j, self.joint_names[j], fld)  # noqa: E731
            check_axis(where("axis"), self.axes[j])
            check_mass(where, self.mass[j], self.inertia[j], floor)
            if self.distal[j] and not self.prismatic[j]:
                raise ModelError(f"{where('collar')}: only prismatic joints have a collar")
            if self.limits[j, 0] > self.limits[j, 1]:
                raise ModelError(f"{where('limits')}: lower > upper in "
                                 f"{self.limits[j].tolist()}")
        check_mass(lambda fld: f"{src}: base link {self.base_link!r}: {fld}", self.base_mass,
                   self.base_inertia, floor)
        links = {self.base_link, *self.link_names}
        seen: set[str] = set()
        for f in self.frames:
            if not isinstance(f, Frame):
                raise ModelError(f"{src}: frames: expected zrp.robot.Frame, got {f!r}")
            where = f"{src}: frame {printable(f.name)!r}"
            if _name_problem(f.name):
                raise ModelError(f"{src}: frame name: {_name_problem(f.name)}")
            if f.name in seen:
                raise ModelError(f"{where}: the name is used twice")
            seen.add(f.name)
            if f.link not in links:
                raise ModelError(f"{where}: link {printable(f.link)!r} is not a link of the "
                                 f"robot")
            if f.position.shape != (3,) or not np.isfinite(f.position).all():
                raise ModelError(f"{where}: position: expected 3 finite numbers, got "
                                 f"{f.position.tolist()}")
            R = f.rotation
            if R.shape != (3, 3) or not np.isfinite(R).all() or np.abs(
                    R.T @ R - np.eye(3)).max() > _ORTHO_TOL or np.linalg.det(R) < 0:
                raise ModelError(f"{where}: rotation: not a rotation matrix: {R.tolist()}")

        for k, g in enumerate(self.geometry):
            self._check_geom(k, g, links)
        followers: set[str] = set()
        for mm in self.mimics:
            where = f"{src}: mimic of joint {printable(getattr(mm, 'joint', mm))!r}"
            if not isinstance(mm, Mimic):
                raise ModelError(f"{src}: mimics: expected zrp.robot.Mimic, got {mm!r}")
            for name in (mm.joint, mm.leader):
                if name not in self.joint_names:
                    raise ModelError(f"{where}: {printable(name)!r} is not a joint of the robot")
            if mm.joint == mm.leader or mm.joint in followers:
                raise ModelError(f"{where}: a joint follows one other joint, not itself")
            if not (np.isfinite(mm.multiplier) and np.isfinite(mm.offset)):
                raise ModelError(f"{where}: multiplier and offset must be finite")
            followers.add(mm.joint)

    def _check_geom(self, k: int, g: Geom, links: set[str]) -> None:
        """A shape must be on a link of the robot and have a real size (a zero-radius sphere
        or a negative box is a typo, not a shape)."""
        if not isinstance(g, Geom):
            raise ModelError(f"{self.source}: geometry: expected zrp.robot.Geom, got {g!r}")
        where = f"{self.source}: geom {printable(g.name)!r}" if g.name else \
            f"{self.source}: geom {k + 1}"
        if g.link not in links:
            raise ModelError(f"{where}: link {printable(g.link)!r} is not a link of the robot")
        if g.kind not in GEOM_KINDS:
            raise ModelError(f"{where}: kind {printable(g.kind)!r}; known: "
                             f"{', '.join(GEOM_KINDS)}")
        if g.role not in GEOM_ROLES:
            raise ModelError(f"{where}: role {printable(g.role)!r}; known: "
                             f"{', '.join(GEOM_ROLES)}")
        sizes = GEOM_KINDS[g.kind]
        if g.size.shape != (len(sizes),) or not np.isfinite(g.size).all() or (g.size <= 0).any():
            raise ModelError(f"{where}: a {g.kind} needs {len(sizes)} positive sizes "
                             f"({', '.join(sizes) or 'none'}), got {g.size.tolist()}")
        if (g.kind == "mesh") != bool(g.mesh):
            raise ModelError(f"{where}: a mesh file is given for meshes, and only for them")
        if g.scale.shape != (3,) or not np.isfinite(g.scale).all() or (g.scale == 0).any():
            raise ModelError(f"{where}: scale: expected 3 non-zero numbers, got "
                             f"{g.scale.tolist()}")
        if g.rgba is not None and (len(g.rgba) != 4 or not all(0 <= x <= 1 for x in g.rgba)):
            raise ModelError(f"{where}: rgba: expected 4 numbers in [0, 1], got {g.rgba}")
        R = g.rotation
        if g.position.shape != (3,) or not np.isfinite(g.position).all() or R.shape != (3, 3) \
                or not np.isfinite(R).all() or np.abs(R.T @ R - np.eye(3)).max() > _ORTHO_TOL \
                or np.linalg.det(R) < 0:
            raise ModelError(f"{where}: pose: not a position and a rotation matrix")

    def moment_scale(self) -> float:
        """The largest moment of inertia, or the heaviest link's mass times the robot's reach
        squared if larger: the scale round-off in an inertia is judged against."""
        points = np.vstack([self.centres, self.com, self.base_com[None]])
        reach = float(np.abs(points).max(initial=0.0))
        inertia = max(np.abs(self.inertia).max(initial=0.0), np.abs(self.base_inertia).max())
        mass = max(self.mass.max(initial=0.0), self.base_mass)
        return max(float(inertia), float(mass) * reach**2, 1e-300)

    def triangle_violations(self) -> list[str]:
        """Links whose principal moments violate A + B >= C (no rigid body has them)."""
        floor = self.moment_scale()
        out = []
        bodies = [(self.base_link, self.base_inertia)] + list(zip(self.link_names,
                                                                   self.inertia, strict=True))
        for link, inertia in bodies:
            bad = triangle_violation(inertia, floor)
            if bad is not None:
                out.append(f"{self.source}: link {link!r}: inertia violates the triangle "
                           f"inequality: principal moments {bad[0]:.6g} + {bad[1]:.6g} < "
                           f"{bad[2]:.6g}; no rigid body has this inertia")
        return out

    # -- sizes and names ----------------------------------------------------------------------

    @property
    def n(self) -> int:
        """Number of joints (the floating base not counted)."""
        return self.axes.shape[0]

    @property
    def nq(self) -> int:
        """Size of q: the joints, and 7 (position, unit quaternion) for a floating base."""
        return self.n + 7 * self.floating

    @property
    def nv(self) -> int:
        """Size of v, of accelerations and of generalized forces: 6 more with a floating
        base."""
        return self.n + 6 * self.floating

    @property
    def joint_types(self) -> tuple[str, ...]:
        """'R' or 'P' per joint."""
        return tuple("P" if p else "R" for p in self.prismatic)

    @property
    def links(self) -> tuple[str, ...]:
        """Every link: the base link, then the link each joint moves."""
        return (self.base_link, *self.link_names)

    def link_index(self, name: str) -> int:
        """The joint that moves link ``name`` (-1 for the base link), or a ModelError."""
        if name == self.base_link:
            return -1
        try:
            return self.link_names.index(name)
        except ValueError:
            raise ModelError(f"{self.source}: no link {name!r}; the links are "
                             f"{', '.join(map(repr, self.links))}") from None

    def frame(self, name: str) -> Frame:
        """The frame called ``name``, or a ModelError listing the frames."""
        for f in self.frames:
            if f.name == name:
                return f
        raise ModelError(f"{self.source}: no frame {name!r}; the frames are "
                         f"{', '.join(repr(f.name) for f in self.frames) or 'none'}")

    @property
    def children(self) -> tuple[tuple[int, ...], ...]:
        """For each joint, the joints that hang from the link it moves."""
        out: list[list[int]] = [[] for _ in range(self.n)]
        for j, p in enumerate(self.parents):
            if p >= 0:
                out[p].append(j)
        return tuple(tuple(c) for c in out)

    @property
    def is_serial(self) -> bool:
        """Whether the joints form one chain from a fixed base (the paper's arm)."""
        return not self.floating and all(int(p) == j - 1 for j, p in enumerate(self.parents))

    def total_mass(self) -> float:
        """Mass of every link, the base included."""
        return float(self.mass.sum() + self.base_mass)

    def neutral(self) -> np.ndarray:
        """The zero position as a q: joints at 0 and, when floating, the base at the world
        origin with the identity quaternion."""
        q = np.zeros(self.nq)
        if self.floating:
            q[3] = 1.0
        return q

    # -- conversions --------------------------------------------------------------------------

    def replace(self, **changes) -> Robot:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def to_units(self, units: Units) -> Robot:
        """The same robot in other units (all conversion factors live in :mod:`zrp.units`)."""
        if units == self.units:
            return self
        L = self.units.length_to_si / units.length_to_si
        M = self.units.mass_to_si / units.mass_to_si
        J = self.units.inertia_to_si / units.inertia_to_si
        lin = np.where(self.prismatic, L, 1.0)
        F = self.units.force_to_si / units.force_to_si
        effort = np.where(self.prismatic, F, F * L)  # N or N m per unit of the old units
        return replace(
            self, centres=self.centres * L, com=self.com * L, mass=self.mass * M,
            inertia=self.inertia * J, limits=self.limits * lin[:, None],
            armature=self.armature * effort / lin, damping=self.damping * effort / lin,
            friction=self.friction * effort, base_mass=self.base_mass * M,
            base_com=self.base_com * L, base_inertia=self.base_inertia * J,
            frames=tuple(replace(f, position=f.position * L) for f in self.frames),
            geometry=tuple(replace(g, position=g.position * L, size=g.size * L)
                           for g in self.geometry),
            gravity=self.gravity * L, units=units,
        )

    def to_si(self) -> Robot:
        """The same robot in SI units (m, N, kg, kg m^2)."""
        return self.to_units(SI)

    @classmethod
    def from_arm(cls, arm: Arm) -> Robot:
        """The paper's serial arm as a tree: parents 0, 1, ..., n-2, a fixed base, and the
        tool frame (``arm.tip_link``) on the last link.

        ``Robot.from_arm(arm).chain(arm.base_link, arm.tip_link)`` is ``arm`` again.
        """
        n = arm.n
        centres = arm.joint_centres
        # the arm's links have no frames of their own: a link without a Frame has its frame at
        # its joint's centre in base axes (the base link's frame is the base frame)
        tool = Frame(arm.tip_link, arm.link_names[-1], arm.hand_point, arm.hand_rotation)
        # a tip named as the last link is that link's own frame (its tool frame all the same)
        frames = () if arm.tip_link in (arm.base_link, *arm.link_names[:-1]) else (tool,)
        return cls(
            parents=np.arange(n) - 1, axes=arm.axes, centres=centres, prismatic=arm.prismatic,
            mass=arm.mass, com=arm.mass_centres, inertia=arm.inertia, distal=arm.distal,
            limits=arm.limits,
            **{k: getattr(arm, k) for k in ("armature", "damping", "friction")
               if getattr(arm, k, None) is not None},
            joint_names=arm.joint_names, link_names=arm.link_names, base_link=arm.base_link,
            frames=frames, name=arm.name, gravity=arm.gravity, units=arm.units,
            source=arm.source,
        )

    def chain(self, base: str | None = None, tip: str | None = None) -> Arm:
        """The serial arm from link (or frame) ``base`` to link or frame ``tip``.

        The arm an importer of :mod:`zrp.converters` makes of the same chain of a file: its
        base frame is ``base``'s frame, branches off the chain are locked at their zero
        position and lumped into the link that carries them, what hangs off the base belongs to
        the fixed base. None: the base link, and the only leaf.
        """
        from .converters.tree import arm_from_robot

        return arm_from_robot(self, base=base, tip=tip)

    def isclose(self, other: Robot, rtol: float = 1e-12, atol: float = 0.0) -> bool:
        """Same tree (parents, joint types, base, frames' names and links) and every numeric
        field to a relative tolerance (scale: the largest entry), as :meth:`Arm.isclose`."""
        if (self.n != other.n or self.units != other.units or self.floating != other.floating
                or not np.array_equal(self.parents, other.parents)
                or not np.array_equal(self.prismatic, other.prismatic)
                or [(f.name, f.link) for f in self.frames] !=
                [(f.name, f.link) for f in other.frames]):
            return False
        pairs = [(getattr(self, k), getattr(other, k)) for k in (
            "axes", "centres", "mass", "com", "inertia", "base_com", "base_inertia", "gravity")]
        pairs += [(np.array([self.base_mass]), np.array([other.base_mass]))]
        pairs += [(np.array([f.position for f in self.frames]).reshape(-1, 3),
                   np.array([f.position for f in other.frames]).reshape(-1, 3)),
                  (np.array([f.rotation for f in self.frames]).reshape(-1, 3),
                   np.array([f.rotation for f in other.frames]).reshape(-1, 3))]
        for a, b in pairs:
            scale = max(np.abs(a).max(initial=0.0), np.abs(b).max(initial=0.0), 1e-300)
            if np.abs(a - b).max(initial=0.0) > atol + rtol * scale:
                return False
        return True

    def __repr__(self) -> str:
        kind = "floating" if self.floating else "fixed"
        return (f"Robot(name={self.name!r}, n={self.n}, nq={self.nq}, nv={self.nv}, "
                f"base={kind}, frames={len(self.frames)}, "
                f"units={self.units.length}/{self.units.force})")
