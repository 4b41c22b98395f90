"""Hypothesis strategies for random, physically valid arms, for zrp's tests and for yours.

>>> from hypothesis import given
>>> from zrp.validation.strategies import arms
>>> @given(arms(max_joints=3))
... def test_something(arm): ...

Every number is drawn from a strategy (not from a numpy seed), so hypothesis can shrink a
failing arm to a small one. Arms are SI: lengths up to about a metre, masses from 0.01 to
10 kg (three orders of magnitude), inertias from random principal moments that satisfy the
triangle inequality, in random orientations.
"""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from zrp.arm import Arm
from zrp.robot import Frame, Robot

_FINITE = {"allow_nan": False, "allow_infinity": False}


@st.composite
def unit_vectors(draw) -> np.ndarray:
    """A random unit vector (normalised Gaussian-ish draw, away from zero)."""
    v = np.array(draw(st.lists(st.floats(-1, 1, **_FINITE), min_size=3, max_size=3)))
    norm = np.linalg.norm(v)
    return v / norm if norm > 0.1 else np.array([1.0, 0.0, 0.0])


@st.composite
def rotations(draw) -> np.ndarray:
    """A random rotation matrix (from a unit quaternion)."""
    qv = np.array(draw(st.lists(st.floats(-1, 1, **_FINITE), min_size=4, max_size=4)))
    norm = np.linalg.norm(qv)
    w, x, y, z = qv / norm if norm > 0.1 else (1.0, 0.0, 0.0, 0.0)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


@st.composite
def inertias(draw, mass: float = 1.0, size: float = 0.3) -> np.ndarray:
    """Inertia about the mass centre of a body of ``mass`` and about ``size`` across.

    Principal moments A, B, C satisfy the triangle inequality (built from a random positive
    distribution of mass along three principal axes: A = m(y2 + z2) and so on), rotated
    into a random orientation.
    """
    spread = np.array(draw(st.lists(st.floats(0.05, 1.0, **_FINITE), min_size=3, max_size=3)))
    x2, y2, z2 = (size * spread) ** 2
    moments = mass * np.array([y2 + z2, x2 + z2, x2 + y2])
    R = draw(rotations())
    inertia = R @ np.diag(moments) @ R.T
    return 0.5 * (inertia + inertia.T)


@st.composite
def axes_sequences(draw, n: int) -> np.ndarray:
    """n joint axes: random, or parallel, or nearly parallel (1e-6..1e-3 rad) to the previous."""
    out = [draw(unit_vectors())]
    for _ in range(n - 1):
        kind = draw(st.sampled_from(["random", "random", "parallel", "nearly", "antiparallel"]))
        prev = out[-1]
        if kind == "random":
            u = draw(unit_vectors())
        elif kind in ("parallel", "antiparallel"):
            u = prev.copy() if kind == "parallel" else -prev
        else:
            tilt = draw(st.floats(1e-6, 1e-3, **_FINITE))
            perp = np.cross(prev, draw(unit_vectors()))
            if np.linalg.norm(perp) < 1e-3:
                perp = np.cross(prev, [1.0, 0.0, 0.0] if abs(prev[0]) < 0.9 else [0, 1.0, 0])
            perp /= np.linalg.norm(perp)
            u = np.cos(tilt) * prev + np.sin(tilt) * perp
        out.append(u / np.linalg.norm(u))
    return np.array(out)


@st.composite
def arms(
    draw,
    min_joints: int = 1,
    max_joints: int = 8,
    joint_types: str = "RP",
    gravity: bool | None = None,
) -> Arm:
    """A random physically valid SI arm.

    Args:
        min_joints, max_joints: number of joints (1 to 8 by default).
        joint_types: "R", "P" or "RP" (mixed).
        gravity: True for standard gravity in a random direction, False for none, None for
            either.
    """
    n = draw(st.integers(min_joints, max_joints))
    axes = draw(axes_sequences(n))
    vec = st.lists(st.floats(-0.5, 0.5, **_FINITE), min_size=3, max_size=3)
    c = np.array([draw(vec) for _ in range(n)])
    d = np.array([draw(vec) for _ in range(n)])
    # masses spanning three orders of magnitude: 10^U(-2, 1) kg
    mass = np.array([10.0 ** draw(st.floats(-2.0, 1.0, **_FINITE)) for _ in range(n)])
    size = np.maximum(np.linalg.norm(c + d, axis=1), 0.05)
    inertia = np.array([draw(inertias(mass[j], size[j])) for j in range(n)])
    prismatic = np.array([draw(st.sampled_from(sorted(joint_types))) == "P" for _ in range(n)])
    distal = np.array([bool(p) and draw(st.booleans()) for p in prismatic])
    with_gravity = draw(st.booleans()) if gravity is None else gravity
    g = 9.80665 * draw(unit_vectors()) if with_gravity else np.zeros(3)
    origin = np.array(draw(vec))
    axial = draw(unit_vectors())
    transverse = np.cross(axial, draw(unit_vectors()))
    if np.linalg.norm(transverse) < 1e-3:
        transverse = np.cross(axial, [1.0, 0.0, 0.0] if abs(axial[0]) < 0.9 else [0, 1.0, 0])
    transverse /= np.linalg.norm(transverse)
    return Arm(
        axes=axes,
        c=c,
        d=d,
        mass=mass,
        inertia=inertia,
        prismatic=prismatic,
        distal=distal,
        joint_names=tuple(f"j{k + 1}" for k in range(n)),
        name=f"random-{n}{''.join('P' if p else 'R' for p in prismatic)}",
        origin=origin,
        gravity=g,
        hand_axial=axial,
        hand_transverse=transverse,
    )


# -- kinematic trees -------------------------------------------------------------------------


@st.composite
def parent_arrays(draw, n: int) -> list[int]:
    """Parents of n joints in depth-first order: each joint hangs from the joint before it or
    from one of that joint's ancestors (-1: the base), so MuJoCo's and Pinocchio's joint
    orders are the robot's."""
    parents: list[int] = []
    for j in range(n):
        path = [j - 1]
        while path[-1] >= 0:
            path.append(parents[path[-1]])
        parents.append(draw(st.sampled_from(path)))
    return parents


@st.composite
def trees(
    draw,
    min_joints: int = 1,
    max_joints: int = 8,
    joint_types: str = "RP",
    floating: bool | None = None,
    massless: bool = False,
    gravity: bool | None = None,
) -> Robot:
    """A random physically valid SI :class:`zrp.Robot`: a tree in depth-first order
    (:func:`parent_arrays`), branching anywhere, fixed or floating base, a tool frame on the
    last link.

    Args:
        min_joints, max_joints: number of joints (the floating base not counted).
        joint_types: "R", "P" or "RP" (mixed).
        floating: a free base (True), a fixed one (False), or either (None).
        massless: whether some links may have no mass and no inertia, as virtual links
            between joints have in real files (never a leaf's, so that H stays positive
            definite; MuJoCo refuses a massless body with a joint: leave it False for
            comparisons with MuJoCo).
        gravity: True for standard gravity in a random direction, False for none, None for
            either.
    """
    n = draw(st.integers(min_joints, max_joints))
    parents = draw(parent_arrays(n))
    vec = st.lists(st.floats(-0.5, 0.5, **_FINITE), min_size=3, max_size=3)
    centres = np.zeros((n, 3))
    for j, p in enumerate(parents):
        centres[j] = (centres[p] if p >= 0 else 0.0) + np.array(draw(vec))
    com = centres + np.array([draw(vec) for _ in range(n)])
    # masses spanning three orders of magnitude: 10^U(-2, 1) kg
    mass = np.array([10.0 ** draw(st.floats(-2.0, 1.0, **_FINITE)) for _ in range(n)])
    if massless:
        mass *= np.array([draw(st.sampled_from([0.0, 1.0, 1.0])) for _ in range(n)])
        for leaf in set(range(n)) - set(parents):  # every joint moves some mass: H > 0
            mass[leaf] = mass[leaf] or 1.0
    size = np.maximum(np.linalg.norm(com - centres, axis=1), 0.05)
    inertia = np.array([draw(inertias(mass[j], size[j])) if mass[j] else np.zeros((3, 3))
                        for j in range(n)]).reshape(n, 3, 3)
    prismatic = np.array([draw(st.sampled_from(sorted(joint_types))) == "P" for _ in range(n)])
    with_gravity = draw(st.booleans()) if gravity is None else gravity
    g = 9.80665 * draw(unit_vectors()) if with_gravity else np.zeros(3)
    base_mass = 10.0 ** draw(st.floats(-1.0, 1.0, **_FINITE))
    tool = Frame("tool", f"link{n}", centres[-1] + np.array(draw(vec)), draw(rotations()))
    return Robot(
        parents=parents,
        axes=np.array([draw(unit_vectors()) for _ in range(n)]),
        centres=centres,
        prismatic=prismatic,
        mass=mass,
        com=com,
        inertia=inertia,
        joint_names=tuple(f"j{k + 1}" for k in range(n)),
        base_mass=base_mass,
        base_com=np.array(draw(vec)) * 0.2,
        base_inertia=draw(inertias(base_mass, 0.3)),
        floating=draw(st.booleans()) if floating is None else floating,
        frames=(tool,),
        name=f"random-tree-{n}{''.join('P' if p else 'R' for p in prismatic)}",
        gravity=g,
    )
