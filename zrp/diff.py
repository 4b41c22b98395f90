"""Which parameters two descriptions of one arm differ in, and how much each matters.

Two arms (from any files zrp reads) are compared joint by joint, in the description every
format maps to: the zero-position data of the paper (joint types, axes u_0k, joint centres,
link masses, mass centres G_k, inertias about G_k in base axes, the hand point and tool frame,
gravity, limits), plus the passive terms an arm carries beside the rigid-body model
(``zrp.Arm``'s damping, friction, armature; :func:`passive_terms` of a whole file).
Positions are compared as points at the zero position (not as the vectors c, d between them),
so that one moved joint centre is one difference, not three; a revolute joint's centre is any
point of its axis, so only its distance from the other description's axis counts.

Each difference is judged by what it does on its own: it is applied alone to the first arm and
the change in the actuator forces on random states is measured (relative to the largest force),
and for the inertial quantities it is called observable or not by the identifiable (base)
parameters of :func:`zrp.regressor.base_parameters` (a change the torques can never see, like
link 2's inertia about an axis across joint 1's, is listed but called unobservable). The lines
come largest effect first.

Numbers printed with about six significant digits (MuJoCo's ``mj_saveLastXML`` writes
``%g``) change every field by ~1e-6: when three or more differences are all that small they
are reported as one ``rounding`` line instead of one line each.

>>> import zrp
>>> from zrp.diff import diff_arms
>>> arm = zrp.examples.puma_type()
>>> heavier = arm.replace(mass=arm.mass * [1, 1, 1.01, 1, 1, 1])
>>> print(diff_arms(arm, heavier).lines()[0])  # doctest: +ELLIPSIS
joint 3 'elbow': mass: 5.44310844 vs 5.497539524 kg (1% relative); observable; alone it moves...
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .arm import PASSIVE, Arm

#: the words each difference is named by, in this order within one joint
QUANTITIES = ("placement", "joint type", "axis", "joint centre", "mass", "mass centre",
              "inertia", "tool frame", "gravity", "limits", "damping", "friction", "armature")
#: differences all at most this relative are the signature of numbers rounded to ~6 digits
ROUNDING_RTOL = 1e-5
#: ... when there are at least this many of them
ROUNDING_COUNT = 3
#: random states on which each difference's effect on the torques is measured
EFFECT_STATES = 64
#: a change of tau below this relative to the largest torque is no change (round-off)
EFFECT_FLOOR = 1e-13


@dataclass(frozen=True)
class Difference:
    """One quantity of one joint (or of the arm) that differs between two descriptions.

    Attributes:
        quantity: one of :data:`QUANTITIES`.
        joint: joint index j (joint k = j + 1), or None for the arm (gravity, tool frame).
        name: the joint's name in the first description.
        a, b: the two values as text, SI units.
        relative: the relative change (see :func:`diff_arms` for each quantity's measure).
        effect: max over random states and joints of |tau_b - tau_a| over the largest |tau|,
            with this difference alone applied to the first arm.
        pose_effect: the same for the hand pose (largest move of the hand point relative to
            the reach, or turn of the tool frame in rad).
        observable: whether the torques can see it (None where torques are not concerned).
        detail: more about the values (principal moments and axes of an inertia).
        other_name: the joint's name in the second description, where it differs.
    """

    quantity: str
    joint: int | None
    name: str | None
    a: str
    b: str
    relative: float
    effect: float = 0.0
    pose_effect: float = 0.0
    observable: bool | None = None
    detail: str = ""
    other_name: str | None = None

    @property
    def where(self) -> str:
        """``joint 3 'elbow'`` (``joint 3 'elbow' ('joint3' in B)`` where the second
        description names it otherwise) or ``arm``."""
        if self.joint is None:
            return "arm"
        other = f" ({self.other_name!r} in B)" if self.other_name else ""
        return f"joint {self.joint + 1} {self.name!r}{other}"

    @property
    def size(self) -> float:
        """The ranking key: the larger of the effects on tau and on the hand pose."""
        return max(self.effect, self.pose_effect)

    def line(self) -> str:
        """``joint 3 'elbow': mass: 2.275 vs 2.29775 kg (1% relative); observable; ...``."""
        parts = [f"{self.where}: {self.quantity}: {self.a} vs {self.b} "
                 f"({_percent(self.relative)} relative)"]
        if self.detail:
            parts[0] += f", {self.detail}"
        if self.observable is not None:
            parts.append("observable" if self.observable
                         else "not observable in the torques (outside the base parameters)")
        if self.quantity == "tool frame":
            parts.append(f"moves no torque; moves the hand pose by {self.pose_effect:.2g}")
        elif self.quantity == "placement":
            parts.append(f"alone it moves tau by {self.effect:.2g} of the largest torque and "
                         f"the hand pose by {self.pose_effect:.2g}")
        elif self.quantity == "limits":
            parts.append("moves no torque (the range of motion only)")
        else:
            parts.append(f"alone it moves tau by {self.effect:.2g} of the largest torque")
        return "; ".join(parts)


@dataclass
class ArmDiff:
    """What :func:`diff_arms` found.

    Attributes:
        differences: every difference above the tolerance, largest effect first (the ones
            folded into the rounding line included).
        rounding: the one line saying the descriptions differ by rounding, or None.
        rounded: the differences folded into it.
        tolerance: the relative tolerance used.
        notes: what could not be compared (different joint counts, names).
    """

    differences: list[Difference]
    rounding: str | None
    rounded: list[Difference]
    tolerance: float
    notes: list[str] = field(default_factory=list)

    @property
    def same(self) -> bool:
        return not self.differences

    def lines(self) -> list[str]:
        """One line per difference (largest effect first), rounding as one line."""
        out = [d.line() for d in self.differences if d not in self.rounded]
        if self.rounding:
            # the rounding line goes where its largest member would rank
            top = max(d.size for d in self.rounded)
            k = sum(1 for d in self.differences if d not in self.rounded and d.size >= top)
            out.insert(k, self.rounding)
        return out


# -- the arms as points at the zero position ----------------------------------------------------


@dataclass(frozen=True)
class _Points:
    """An arm in absolute zero-position terms, each field changeable on its own."""

    prismatic: np.ndarray
    distal: np.ndarray
    axes: np.ndarray
    centres: np.ndarray  # joint centres Q_0k, (n, 3)
    mass: np.ndarray
    mass_centres: np.ndarray  # G_k+1, (n, 3)
    inertia: np.ndarray
    hand: np.ndarray  # h
    hand_axial: np.ndarray
    hand_transverse: np.ndarray
    gravity: np.ndarray
    limits: np.ndarray

    @classmethod
    def of(cls, arm: Arm) -> _Points:
        return cls(np.array(arm.prismatic), np.array(arm.distal), np.array(arm.axes),
                   np.array(arm.joint_centres), np.array(arm.mass), np.array(arm.mass_centres),
                   np.array(arm.inertia), np.array(arm.hand_point), np.array(arm.hand_axial),
                   np.array(arm.hand_transverse), np.array(arm.gravity), np.array(arm.limits))

    def arm(self, like: Arm) -> Arm:
        nxt = np.vstack([self.centres[1:], self.hand])
        return like.replace(
            # a collar belongs to a prismatic joint: a joint type taken from the other arm
            # takes its collar rule with it
            prismatic=self.prismatic, distal=self.distal & self.prismatic, axes=self.axes,
            mass=self.mass,
            inertia=self.inertia, c=self.mass_centres - self.centres, d=nxt - self.mass_centres,
            origin=self.centres[0], hand_axial=self.hand_axial,
            hand_transverse=self.hand_transverse, gravity=self.gravity, limits=self.limits)

    @property
    def tool_rotation(self) -> np.ndarray:
        from .rotation import rotation_from_hand_vectors

        return rotation_from_hand_vectors(self.hand_axial, self.hand_transverse)

    def with_row(self, fld: str, j: int | None, value) -> _Points:
        new = {k: np.array(v) for k, v in vars(self).items()}
        if j is None:
            new[fld] = np.array(value)
        else:
            new[fld][j] = value
        return _Points(**new)


def number_text(x: float) -> str:
    return "0" if x == 0 else f"{x:.10g}"


def vector_text(v) -> str:
    """A vector as text; entries below 1e-9 of its largest are round-off and print as 0."""
    v = np.asarray(v, float)
    v = np.where(np.abs(v) < 1e-9 * np.abs(v).max(initial=0.0), 0.0, v)
    return "[" + ", ".join(number_text(float(x)) for x in v) + "]"


def _percent(r: float) -> str:
    if not math.isfinite(r):
        return "inf"
    if r >= 1e-3:
        return f"{100 * r:.3g}%"
    return f"{r:.2g}"


def _rel(change: float, a: float, b: float) -> float:
    """A change relative to the first value (to the second where the first is 0)."""
    base = a if a > 0 else b
    return change / base if base > 0 else 0.0


def _angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """Largest angle of the rotations Ra^T Rb, rad (``(..., 3, 3)`` each), from
    ||Ra - Rb||_F = 2 sqrt(2) sin(angle / 2) (accurate near 0, where the arccos of the trace
    loses half the digits)."""
    s = np.linalg.norm(np.asarray(Ra) - np.asarray(Rb), axis=(-2, -1)) / (2.0 * np.sqrt(2.0))
    return float(2.0 * np.arcsin(np.minimum(1.0, s)).max())


def _principal(I: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    moments, axes = np.linalg.eigh(I)
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    return moments, axes


def _principal_turn(Ia: np.ndarray, Ib: np.ndarray) -> float:
    """Smallest angle turning the principal axes of Ia onto those of Ib, rad (axes matched by
    moment, each up to sign). With two equal moments only the third axis is defined: the angle
    between those; with three, 0."""
    ma, Aa = _principal(Ia)
    mb, Ab = _principal(Ib)
    tol = 1e-9 * max(ma.max(initial=0.0), mb.max(initial=0.0), 1e-300)
    same = np.diff(ma) < tol
    if same.all():
        return 0.0
    if same.any():
        k = 2 if same[0] else 0  # the moment that is not repeated
        return float(np.arccos(min(1.0, abs(Aa[:, k] @ Ab[:, k]))))
    best = np.pi
    for sx in (1, -1):
        for sy in (1, -1):
            best = min(best, _angle(Aa, Ab * np.array([sx, sy, sx * sy])))
    return best


# -- the comparison ----------------------------------------------------------------------------


def diff_arms(a: Arm, b: Arm, *, tolerance: float = 1e-9, passive_a: dict | None = None,
              passive_b: dict | None = None, seed: int = 0) -> ArmDiff:
    """Every quantity in which ``b`` differs from ``a`` by more than ``tolerance`` relative.

    The relative change of each quantity (SI):

    - ``joint type``: 1 when R against P; ``axis``: |u_a - u_b| (the angle, 2 when flipped);
    - ``joint centre``: the move of the centre (off the axis, for a revolute joint) over the
      arm's reach (sum of |b_0k|); ``mass centre``: the move of G over the reach;
    - ``mass``: |dm| / m; ``inertia``: ||dI||_F / ||I||_F about G, base axes (with
      the principal moments and the turn of the principal axes);
    - ``tool frame``: the larger of the hand point's move over the reach and the tool frame's
      turn (rad); ``gravity``: |dg| / |g|; ``limits``: |d limit| / max |limit| (1 when one
      side is known in one description only);
    - ``damping``, ``friction``, ``armature``: |dx| / |x| of the arms' passive terms (or
      ``passive_a``, ``passive_b``);

    each relative to the first description's value (the second's where that is 0).

    Args:
        a, b: the two descriptions (any units; compared in SI). Joints are paired in chain order.
        tolerance: relative change below which a quantity counts as the same.
        passive_a, passive_b: :func:`passive_terms` of each, by joint name (None: the arm's
            own ``damping``, ``friction``, ``armature``).
        seed: of the random states the effects are measured on.
    """
    from .inverse_dynamics import inverse_dynamics
    from .kinematics import tool_pose
    from .regressor import _random_states, base_parameters, inertial_parameters

    a, b = a.to_si(), b.to_si()
    if a.n != b.n:
        return ArmDiff([Difference("joint type", None, None, f"{a.n} joints", f"{b.n} joints",
                                   np.inf, np.inf, np.inf)], None, [], tolerance,
                       [f"the descriptions have {a.n} and {b.n} joints: not paired"])
    n = a.n
    pa, pb = _Points.of(a), _Points.of(b)
    reach = max(float(np.linalg.norm(a.b, axis=1).sum()), 1e-300)
    q, qd, qdd = _random_states(a, EFFECT_STATES, seed)
    # the reference is the first arm rebuilt from its points, as every changed arm is: the
    # same round-off on both sides of each comparison
    ref = pa.arm(a)
    tau_a = inverse_dynamics(ref, q, qd, qdd)
    tau_scale = max(float(np.abs(tau_a).max()), 1e-300)
    Ra, ha = tool_pose(ref, q)
    bp = base_parameters(a, seed=seed)
    pi_a = inertial_parameters(ref)

    def effect_of(points: _Points) -> tuple[float, float]:
        arm = points.arm(a)
        tau = inverse_dynamics(arm, q, qd, qdd)
        R, h = tool_pose(arm, q)
        turn = _angle(Ra, R)
        pose = max(float(np.linalg.norm(h - ha, axis=-1).max()) / reach, turn)
        eff = float(np.abs(tau - tau_a).max()) / tau_scale
        return (eff if eff > EFFECT_FLOOR else 0.0), (pose if pose > EFFECT_FLOOR else 0.0)

    out: list[Difference] = []
    placed = _placement(pa, pb, reach, tolerance)
    if placed is not None:
        # one difference for a body placed elsewhere, not one per joint it carries: b moved
        # back, so that what else differs is measured on its own
        j0, R, p = placed
        eff, pose = effect_of(_moved(pa, j0, R, p))
        angle, about = _turn(R)
        out.append(Difference(
            "placement", j0, a.joint_names[j0], "[0, 0, 0] m, 0 rad",
            f"{vector_text(p)} m, {angle:.6g} rad" + (f" about {vector_text(about)}"
                                                       if angle > 0 else ""),
            float(max(angle, np.linalg.norm(p) / reach)), eff, pose, None,
            f"everything from joint {j0 + 1} on moved rigidly (base axes)",
            None if a.joint_names[j0] == b.joint_names[j0] else b.joint_names[j0]))
        pb = _moved(pb, j0, R.T, -R.T @ p)

    def other(j: int) -> str | None:
        return None if a.joint_names[j] == b.joint_names[j] else b.joint_names[j]

    def add(quantity, j, fld, value, rel, va, vb, *, inertial=False, detail=""):
        if not rel > tolerance:
            return
        changed = pa.with_row(fld, j, value)
        eff, pose = effect_of(changed)
        if inertial:
            observable = bp.observable(inertial_parameters(changed.arm(a)) - pi_a)
        elif quantity in ("tool frame", "limits"):
            observable = None
        else:
            observable = eff > 0
        out.append(Difference(quantity, j, None if j is None else a.joint_names[j], va, vb,
                              float(rel), eff, pose, observable, detail,
                              None if j is None else other(j)))

    for j in range(n):
        if pa.prismatic[j] != pb.prismatic[j]:
            add("joint type", j, "prismatic", pb.prismatic[j], 1.0, a.joint_types[j],
                b.joint_types[j])
        add("axis", j, "axes", pb.axes[j], np.linalg.norm(pa.axes[j] - pb.axes[j]),
            vector_text(pa.axes[j]), vector_text(pb.axes[j]))
        move = pb.centres[j] - pa.centres[j]
        if not pa.prismatic[j]:
            move = move - (move @ pa.axes[j]) * pa.axes[j]  # along the axis: the same joint
        add("joint centre", j, "centres", pb.centres[j], np.linalg.norm(move) / reach,
            vector_text(pa.centres[j]), vector_text(pb.centres[j]))
        ma, mb = pa.mass[j], pb.mass[j]
        add("mass", j, "mass", mb, _rel(abs(ma - mb), ma, mb), number_text(ma),
            number_text(mb) + " kg", inertial=True)
        if max(ma, mb) > 0:
            add("mass centre", j, "mass_centres", pb.mass_centres[j],
                np.linalg.norm(pb.mass_centres[j] - pa.mass_centres[j]) / reach,
                vector_text(pa.mass_centres[j]), vector_text(pb.mass_centres[j]) + " m",
                inertial=True)
        Ia, Ib = pa.inertia[j], pb.inertia[j]
        rel = _rel(np.linalg.norm(Ia - Ib), np.linalg.norm(Ia), np.linalg.norm(Ib))
        if rel > tolerance:
            mom_a, mom_b = np.linalg.eigvalsh(Ia), np.linalg.eigvalsh(Ib)
            detail = (f"principal moments {vector_text(mom_a)} vs {vector_text(mom_b)} kg m^2, "
                      f"principal axes turned {_principal_turn(Ia, Ib):.3g} rad")
            add("inertia", j, "inertia", Ib, rel, vector_text(Ia[np.triu_indices(3)]),
                vector_text(Ib[np.triu_indices(3)]) + " (xx, xy, xz, yy, yz, zz)", inertial=True,
                detail=detail)
        la, lb = pa.limits[j], pb.limits[j]
        known = np.isfinite(la) | np.isfinite(lb)
        if known.any():
            if not np.array_equal(np.isfinite(la), np.isfinite(lb)):
                rel = 1.0
            else:
                rel = np.abs(la - lb)[known].max() / max(np.abs(la[known]).max(),
                                                          np.abs(lb[known]).max(), 1e-300)
            add("limits", j, "limits", lb, rel, vector_text(la), vector_text(lb))

    hand_rel = max(np.linalg.norm(pb.hand - pa.hand) / reach,
                   _angle(pa.tool_rotation, pb.tool_rotation))
    if hand_rel > tolerance:
        changed = pa.with_row("hand", None, pb.hand).with_row(
            "hand_axial", None, pb.hand_axial).with_row("hand_transverse", None, pb.hand_transverse)
        eff, pose = effect_of(changed)
        out.append(Difference(
            "tool frame", None, None,
            f"h {vector_text(pa.hand)}, axial {vector_text(pa.hand_axial)}",
            f"h {vector_text(pb.hand)}, axial {vector_text(pb.hand_axial)}", float(hand_rel), eff,
            pose, None,
            f"tool frame turned {_angle(pa.tool_rotation, pb.tool_rotation):.3g} rad"))
    ga, gb = pa.gravity, pb.gravity
    add("gravity", None, "gravity", gb,
        _rel(np.linalg.norm(ga - gb), np.linalg.norm(ga), np.linalg.norm(gb)),
        vector_text(ga), vector_text(gb) + " m/s^2")
    out += _passive_differences(a, b, _arm_passive(a) if passive_a is None else passive_a,
                                _arm_passive(b) if passive_b is None else passive_b, tolerance,
                                qd, qdd, tau_scale)

    out.sort(key=lambda d: (-d.size, -d.relative))
    small = [d for d in out if d.relative <= ROUNDING_RTOL]
    rounding = None
    if len(small) >= ROUNDING_COUNT:
        rounding = _rounding_line(small, pa, effect_of, b)
    else:
        small = []
    return ArmDiff(out, rounding, small, tolerance)


def _placement(pa: _Points, pb: _Points, reach: float, tolerance: float
               ) -> tuple[int, np.ndarray, np.ndarray] | None:
    """Where ``pb`` is ``pa`` with the body of some joint j0, and everything it carries, placed
    elsewhere: ``(j0, R, p)`` with b's geometry from joint j0 on ``R x + p`` of a's (joint
    centres and axes, the hand point and tool frame; the mass centres and inertias follow),
    or None. j0 is the first joint whose axis or centre differs; the rigid motion is the
    least-squares one of those points and directions (Kabsch), and it must reproduce them to
    round-off: a body moved by a root pose a parser dropped, not a changed axis."""
    n = len(pa.axes)
    tol = max(tolerance, 1e-12)
    off = [j for j in range(n) if np.linalg.norm(pa.axes[j] - pb.axes[j]) > tol
           or np.linalg.norm(pa.centres[j] - pb.centres[j]) > tol * reach]
    if not off or np.any(pa.prismatic != pb.prismatic):
        return None
    j0 = off[0]
    A = np.vstack([pa.centres[j0:], pa.hand[None]])
    B = np.vstack([pb.centres[j0:], pb.hand[None]])
    Ua = np.vstack([pa.axes[j0:], pa.hand_axial, pa.hand_transverse])
    Ub = np.vstack([pb.axes[j0:], pb.hand_axial, pb.hand_transverse])
    ca, cb = A.mean(axis=0), B.mean(axis=0)
    H = (A - ca).T @ (B - cb) / reach**2 + Ua.T @ Ub
    if not np.isfinite(H).all():
        return None
    U, _, Vt = np.linalg.svd(H)
    R = Vt.T @ U.T
    if np.linalg.det(R) < 0:
        Vt[-1] *= -1
        R = Vt.T @ U.T
    p = cb - R @ ca
    residual = max(float(np.abs(A @ R.T + p - B).max()) / reach,
                   float(np.abs(Ua @ R.T - Ub).max()))
    return (j0, R, p) if residual <= 10 * tol else None


def _moved(points: _Points, j0: int, R: np.ndarray, p: np.ndarray) -> _Points:
    """``points`` with everything from joint j0 on moved rigidly: ``x -> R x + p``."""
    new = {k: np.array(v) for k, v in vars(points).items()}
    for fld in ("centres", "mass_centres"):
        new[fld][j0:] = new[fld][j0:] @ R.T + p
    new["axes"][j0:] = new["axes"][j0:] @ R.T
    new["inertia"][j0:] = R @ new["inertia"][j0:] @ R.T
    new["hand"] = R @ new["hand"] + p
    new["hand_axial"] = R @ new["hand_axial"]
    new["hand_transverse"] = R @ new["hand_transverse"]
    return _Points(**new)


def _turn(R: np.ndarray) -> tuple[float, np.ndarray]:
    """Angle (rad) and unit axis of a rotation (the axis of no turn: [0, 0, 0])."""
    angle = _angle(np.eye(3), R)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if np.linalg.norm(w) < 1e-12:  # 0 or pi: the axis is R's eigenvector of eigenvalue 1
        vals, vecs = np.linalg.eig(R)
        w = np.real(vecs[:, np.argmin(np.abs(vals - 1))]) if angle > 0 else np.zeros(3)
    norm = np.linalg.norm(w)
    return angle, w / norm if norm > 0 else w


def _rounding_line(small: list[Difference], pa: _Points, effect_of, b: Arm) -> str:
    """One line for many tiny differences: rounded numbers, with their joint effect."""
    pb = _Points.of(b)
    together = pa
    for d in small:
        fld = {"axis": "axes", "joint centre": "centres", "mass": "mass",
               "mass centre": "mass_centres", "inertia": "inertia", "gravity": "gravity",
               "limits": "limits"}.get(d.quantity)
        if fld is not None:
            value = getattr(pb, fld) if d.joint is None else getattr(pb, fld)[d.joint]
            together = together.with_row(fld, d.joint, value)
    eff, _ = effect_of(together)
    largest = max(small, key=lambda d: d.relative)
    # d significant digits round by up to half a unit of the d-th: 0.5 * 10^(1 - d) relative
    digits = math.floor(1 - math.log10(2 * largest.relative)) if largest.relative > 0 else 16
    kinds = sorted({d.quantity for d in small}, key=QUANTITIES.index)
    joints = sorted({d.joint + 1 for d in small if d.joint is not None})
    return (f"rounding: {len(small)} differences, all between "
            f"{min(d.relative for d in small):.2g} and {largest.relative:.2g} relative "
            f"({', '.join(kinds)}; joints {', '.join(map(str, joints))}): every number agrees "
            f"to ~{digits} significant digits, the signature of a file printed with rounded "
            f"numbers; together they move tau by {eff:.2g} of the largest torque "
            f"(largest: {largest.where} {largest.quantity})")


def _passive_differences(a: Arm, b: Arm, pa: dict, pb: dict, tolerance: float, qd, qdd,
                         tau_scale: float) -> list[Difference]:
    """Damping, friction loss and armature, joint by joint, by name in each file."""
    out = []
    for j in range(a.n):
        ta = pa.get(a.joint_names[j], {})
        tb = pb.get(b.joint_names[j], {})
        for term in PASSIVE:
            xa, xb = float(ta.get(term, 0.0)), float(tb.get(term, 0.0))
            rel = _rel(abs(xa - xb), abs(xa), abs(xb))
            if not rel > tolerance:
                continue
            # the term's own effort: damping * qd, friction loss * sign(qd), armature * qdd
            motion = {"damping": qd[:, j], "friction": np.sign(qd[:, j]),
                      "armature": qdd[:, j]}[term]
            eff = abs(xb - xa) * float(np.abs(motion).max()) / tau_scale
            other = None if a.joint_names[j] == b.joint_names[j] else b.joint_names[j]
            out.append(Difference(term, j, a.joint_names[j], number_text(xa), number_text(xb),
                                  rel, eff, 0.0, eff > 0, other_name=other))
    return out


# -- passive terms from the files ----------------------------------------------------------------


def _arm_passive(arm: Arm) -> dict[str, dict[str, float]]:
    """An arm's passive terms by joint name, as :func:`passive_terms` gives a file's."""
    return {name: {term: float(getattr(arm, term)[j]) for term in PASSIVE}
            for j, name in enumerate(arm.joint_names)}


def passive_terms(path: str | Path) -> dict[str, dict[str, float]]:
    """Damping, friction loss and armature per joint name, SI, of every moving joint a file
    has (the chain's and the others), as zrp's readers read them.

    URDF: ``<dynamics damping friction>`` and zrp's ``<zrp armature>``. MJCF: the compiled
    model's ``dof_damping``, ``dof_frictionloss``, ``dof_armature`` (default classes applied
    by MuJoCo's compiler). ZRP: the joints' ``damping``, ``friction``, ``armature``. An arm
    read from the file carries its chain's (``zrp.Arm.damping``, ...).
    """
    import warnings

    from .formats import BY_SUFFIX

    path = Path(path)
    fmt = BY_SUFFIX.get(path.suffix.lower())
    kind = fmt.name if fmt is not None else None
    with warnings.catch_warnings():  # said when the file was read as a model
        warnings.simplefilter("ignore")
        if kind == "zrp":
            from .io import load

            return _arm_passive(load(path).to_si())
        if kind == "urdf":
            from zrp.converters.urdf import urdf_tree as tree
        elif kind == "mjcf":
            from zrp.converters.mjcf import mjcf_tree as tree
        else:
            return {}
        bodies = tree(path)[0]
    return {jt.name: {term: float(getattr(jt, term)) for term in PASSIVE}
            for body in bodies for jt in body.joints}


def diff_files(path_a, path_b, *, base_link: str | None = None, tip_link: str | None = None,
               tolerance: float = 1e-9) -> ArmDiff:
    """:func:`diff_arms` of two files (any formats zrp reads), passive terms included (the
    arms carry them).

    The files are read as ``zrp validate`` reads them (:func:`zrp.validation.run.load_model`: the
    same chain rule, and example-robot-data's URDFs with their known base and tip).
    """
    from zrp.validation.run import load_model

    models = [load_model(Path(p), base_link=None if Path(p).suffix.lower() == ".toml"
                         else base_link, tip_link=None if Path(p).suffix.lower() == ".toml"
                         else tip_link) for p in (path_a, path_b)]
    return diff_arms(models[0].arm, models[1].arm, tolerance=tolerance)


def diff_command(args) -> int:
    """``zrp diff A B``: one line per difference, largest effect first; exit 0 same, 1 differ."""
    from .cli import BadInput

    if not (args.tolerance >= 0 and math.isfinite(args.tolerance)):
        raise BadInput(f"--tolerance must be a finite number >= 0, got {args.tolerance}")
    result = diff_files(args.a, args.b, base_link=args.base_link, tip_link=args.tip_link,
                        tolerance=args.tolerance)
    for note in result.notes:
        print(f"note: {note}")
    if result.same:
        print(f"same: {args.a} and {args.b} describe the same arm within {args.tolerance:g} "
              "relative")
        return 0
    for line in result.lines():
        print(line)
    print(f"{len(result.differences)} differences between {args.a} and {args.b} (tolerance "
          f"{args.tolerance:g} relative)")
    return 1
