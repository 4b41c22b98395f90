"""Dynamics of whole robots: kinematic trees with a fixed or a floating base.

The public functions of :mod:`zrp` (``zrp.inverse_dynamics``, ``zrp.mass_matrix``, ...) take a
:class:`zrp.Robot` as well as a :class:`zrp.Arm`; for a robot they come here. Coordinates are
MuJoCo's (see :class:`zrp.Robot`): ``q`` of size ``robot.nq``, ``v``, accelerations and
generalized forces of size ``robot.nv``, any leading batch shape.

>>> import numpy as np, zrp
>>> robot = zrp.Robot.from_arm(zrp.examples.puma_type())
>>> tau = zrp.inverse_dynamics(robot, np.zeros(6), np.zeros(6), np.zeros(6))
>>> np.round(tau, 9).tolist()  # the paper's arm held at the zero position, lbf-in
[0.0, -468.0, 0.0, 0.0, 0.0, 0.0]
"""

from __future__ import annotations

import numpy as np

from ._jit import run_batch
from .arguments import _check_range as check_range
from .arguments import broadcast, kernel_array, vector_array
from .errors import StateError
from .kernels.tree_dynamics import aba_batch, crba_batch, paper_batch, rnea_batch
from .kernels.tree_model import packed
from .robot import Robot

#: forward-dynamics methods: the O(n) articulated-body recursion, or the paper's H and C + g
#: solved by a factorisation that keeps the tree's sparsity
METHODS = ("articulated", "paper")


def coordinates(robot: Robot, value, name: str, size: int) -> np.ndarray:
    """``value`` as a float array ``(..., size)``, finite, or a StateError naming it."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise StateError(f"{name}: not numeric: {value!r}") from None
    if a.ndim == 0 or a.shape[-1] != size:
        what = "nq" if name == "q" else "nv"
        raise StateError(f"{name} has shape {a.shape}; robot {robot.name!r} has {what} = {size}"
                         + (" (a floating base: 7 coordinates for position and quaternion)"
                            if robot.floating and name == "q" else ""))
    check_range(a, name)
    if name == "q" and robot.floating:
        norm = np.linalg.norm(a[..., 3:7], axis=-1)
        if not (norm > 1e-12).all():
            idx = tuple(int(i) for i in np.argwhere(~(norm > 1e-12))[0])
            raise StateError(f"q: the base quaternion q[..., 3:7] is zero at index {idx}")
    return a


def _states(robot: Robot, *arrays_and_names, gravity=None):
    """Checked, broadcast and flattened states, and the gravity rows."""
    checked = [coordinates(robot, a, name, size) for a, name, size in arrays_and_names]
    g = np.asarray(robot.gravity, float) if gravity is None else vector_array(gravity,
                                                                             "gravity")
    batch, flat = broadcast(*checked, *([g] if g.ndim > 1 else []))
    flat = [kernel_array(a) for a in flat]
    g_rows = flat.pop() if g.ndim > 1 else kernel_array(g.reshape(1, 3))
    return batch, flat, g_rows


def inverse_dynamics(robot: Robot, q, v, a, *, gravity=None) -> np.ndarray:
    """Generalized forces giving accelerations ``a`` at (q, v): the star-form recursion of
    section 3 on the tree (eqs 17-29, 40-44), MuJoCo's ``mj_inverse`` without passive forces.

    Args:
        robot: the tree.
        q: ``(..., nq)``; v, a: ``(..., nv)``.
        gravity: ``(3,)`` or ``(..., 3)`` in world (base) axes, default ``robot.gravity``.

    Returns:
        ``(..., nv)``: a floating base's force (world axes) and moment (base axes) on the base
        origin, then the joints' torques and forces.
    """
    batch, (q, v, a), g = _states(robot, (q, "q", robot.nq), (v, "v", robot.nv),
                                  (a, "a", robot.nv), gravity=gravity)
    floats, ints = packed(robot)
    tau = np.empty_like(v)
    run_batch(rnea_batch, (floats, ints, q, v, a, g, tau), len(q))
    return tau.reshape(batch + (robot.nv,))


def bias_forces(robot: Robot, q, v, *, gravity=None) -> np.ndarray:
    """C(q, v) v + g(q): :func:`inverse_dynamics` at zero acceleration (MuJoCo's
    ``qfrc_bias``, Pinocchio's ``nonLinearEffects``)."""
    return inverse_dynamics(robot, q, v, np.zeros(robot.nv), gravity=gravity)


def mass_matrix(robot: Robot, q) -> np.ndarray:
    """The joint-space inertia H(q), ``(..., nv, nv)``, by composite rigid bodies (MuJoCo's
    ``mj_fullM``)."""
    batch, (q,), _ = _states(robot, (q, "q", robot.nq))
    floats, ints = packed(robot)
    H = np.empty((len(q), robot.nv, robot.nv))
    run_batch(crba_batch, (floats, ints, q, H), len(q))
    return H.reshape(batch + (robot.nv, robot.nv))


def forward_dynamics(robot: Robot, q, v, tau, *, gravity=None,
                     method: str = "articulated") -> np.ndarray:
    """Accelerations under generalized forces ``tau`` at (q, v), ``(..., nv)``.

    Args:
        method: ``"articulated"``, Featherstone's articulated-body recursion, O(n); or
            ``"paper"``, section 4's method: H and C + g (eqs 39-44), then H = L^T D L with
            the tree's sparsity.
    """
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    batch, (q, v, tau), g = _states(robot, (q, "q", robot.nq), (v, "v", robot.nv),
                                    (tau, "tau", robot.nv), gravity=gravity)
    floats, ints = packed(robot)
    qdd = np.empty_like(v)
    if method == "articulated":
        run_batch(aba_batch, (floats, ints, q, v, tau, g, qdd), len(q))
    else:
        H = np.empty((robot.nv, robot.nv))
        failed = paper_batch(floats, ints, q, v, tau, g, qdd, H, 0, len(q))
        if failed >= 0:
            raise StateError(f"the mass matrix is not positive definite at state {failed}")
    return qdd.reshape(batch + (robot.nv,))
