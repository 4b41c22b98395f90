"""A robot as the tree kernels read it: a constant model in two flat arrays, and a workspace.

A compiled call costs about 80 ns per argument to dispatch, so the model is passed as two
arrays (:func:`packed`, made once per robot and cached) and taken apart inside compiled code
(:func:`unpack`), as Pinocchio passes one ``Model``. The workspace (:func:`workspace`) is the
mutable counterpart, Pinocchio's ``Data``: allocated once per call and reused for every state.

Layout for n joints (every vector a star vector of the link named, see :mod:`zrp.kernels`):

===========  ======  ====================================================================
floats       size    meaning
===========  ======  ====================================================================
u            3n      u_0j, joint j's axis (in its parent link's axes: the same numbers)
lever        3n      centre_j - centre_parent(j): from O_parent to O_j at q_j = 0
c            3n      com_j - centre_j: from O_j to link j's mass centre
mass         n       m_j
inertia      6n      I_j about its mass centre (Ixx Iyy Izz Ixy Ixz Iyz)
base         10      the base link: c (3), mass (1), inertia (6)
gravity      3       g in base axes (world axes for a floating base)
===========  ======  ====================================================================

ints: parent (n, -1 for the base link), prismatic (n, 0 or 1), floating (1).
"""

from __future__ import annotations

import weakref

import numpy as np

from .._jit import kernel
from ..robot import Robot

_PACKED: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def six(inertia: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` inertias as ``(..., 6)`` (Ixx, Iyy, Izz, Ixy, Ixz, Iyz)."""
    I = inertia  # noqa: E741
    return np.stack([I[..., 0, 0], I[..., 1, 1], I[..., 2, 2], I[..., 0, 1], I[..., 0, 2],
                     I[..., 1, 2]], axis=-1)


def packed(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """``(floats, ints)`` of ``robot`` (see the module docstring), read-only, cached per robot
    (robots are immutable; the entry goes when the robot is collected)."""
    cached = _PACKED.get(id(robot))
    if cached is None:
        parents = np.asarray(robot.parents)
        centres = np.asarray(robot.centres, float)
        parent_centre = np.where(parents[:, None] >= 0, centres[np.maximum(parents, 0)], 0.0)
        floats = np.concatenate([
            np.asarray(robot.axes, float).ravel(), (centres - parent_centre).ravel(),
            (np.asarray(robot.com, float) - centres).ravel(), np.asarray(robot.mass, float),
            six(np.asarray(robot.inertia, float)).ravel(),
            np.asarray(robot.base_com, float), [robot.base_mass],
            six(np.asarray(robot.base_inertia, float)), np.asarray(robot.gravity, float),
        ])
        ints = np.concatenate([parents, np.asarray(robot.prismatic, np.int64),
                               [int(robot.floating)]]).astype(np.int64)
        floats.setflags(write=False)
        ints.setflags(write=False)
        cached = _PACKED[id(robot)] = (floats, ints)
        weakref.finalize(robot, _PACKED.pop, id(robot), None)
    return cached


@kernel
def unpack(floats, ints):
    """The model's fields as views of :func:`packed`'s arrays: (parent, prismatic, floating,
    u, lever, c, mass, inertia, base, gravity)."""
    n = (ints.shape[0] - 1) // 2
    return (ints[0:n], ints[n:2 * n], ints[2 * n] != 0,
            floats[0:3 * n].reshape((n, 3)), floats[3 * n:6 * n].reshape((n, 3)),
            floats[6 * n:9 * n].reshape((n, 3)), floats[9 * n:10 * n],
            floats[10 * n:16 * n].reshape((n, 6)), floats[16 * n:16 * n + 10],
            floats[16 * n + 10:16 * n + 13])


@kernel
def workspace(n):
    """The per-call work arrays of the passes, one row per link and one more (row n) for the
    base link: R (joint rotations, row major), L (levers), W, AL, A (angular velocity, angular
    acceleration, acceleration of O), V (velocity of O), F, T (force, moment about O), WT
    (acceleration tensors [alpha] + [omega]^2, row major)."""
    return (np.empty((n + 1, 9)), np.empty((n + 1, 3)), np.empty((n + 1, 3)),
            np.empty((n + 1, 3)), np.empty((n + 1, 3)), np.empty((n + 1, 3)),
            np.empty((n + 1, 3)), np.empty((n + 1, 3)), np.empty((n + 1, 9)))
