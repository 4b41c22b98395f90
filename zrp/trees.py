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

import warnings
import weakref

import numpy as np

from ._jit import are_states, run_batch
from .arguments import _check_range as check_range
from .arguments import broadcast, kernel_array, vector_array
from .arm import Arm
from .errors import StateError
from .kernels.tree_dynamics import (
    aba_batch,
    aba_one,
    crba_batch,
    paper_batch,
    rnea_batch,
    rnea_one,
)
from .kernels.tree_kinematics import centroidal_batch, frames_batch, jacobians_batch
from .kernels.tree_model import packed
from .robot import Robot

#: forward-dynamics methods: the O(n) articulated-body recursion, or the paper's H and C + g
#: solved by a factorisation that keeps the tree's sparsity ("auto": the recursion)
METHODS = ("auto", "articulated", "paper")

_ROBOTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def as_robot(model: Robot | Arm) -> Robot:
    """``model`` itself, or an arm as a tree (:meth:`Robot.from_arm`, made once per arm)."""
    if type(model) is Robot:
        return model
    if not isinstance(model, Arm):
        raise TypeError(f"expected a zrp.Robot or a zrp.Arm, got {type(model).__name__}")
    robot = _ROBOTS.get(model)
    if robot is None:
        robot = _ROBOTS[model] = Robot.from_arm(model)
    return robot


def _no_hand(hand_wrench) -> None:
    if hand_wrench is not None:
        raise StateError("hand_wrench: a robot has no single hand; external forces on a "
                         "robot's frames are not supported yet (an arm takes hand_wrench)")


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


def inverse_dynamics(robot: Robot, q, v, a, *, gravity=None, hand_wrench=None) -> np.ndarray:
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
    robot = as_robot(robot)
    floats, ints = packed(robot)
    if gravity is None and hand_wrench is None and are_states(q, v, a):
        tau = np.empty(robot.nv)
        if rnea_one(floats, ints, q, v, a, tau):  # one state: one compiled call
            return tau
    _no_hand(hand_wrench)
    batch, (q, v, a), g = _states(robot, (q, "q", robot.nq), (v, "v", robot.nv),
                                  (a, "a", robot.nv), gravity=gravity)
    tau = np.empty_like(v)
    run_batch(rnea_batch, (floats, ints, q, v, a, g, tau), len(q))
    return tau.reshape(batch + (robot.nv,))


def bias_forces(robot: Robot, q, v, *, gravity=None, hand_wrench=None) -> np.ndarray:
    """C(q, v) v + g(q): :func:`inverse_dynamics` at zero acceleration (MuJoCo's
    ``qfrc_bias``, Pinocchio's ``nonLinearEffects``)."""
    robot = as_robot(robot)
    return inverse_dynamics(robot, q, v, np.zeros(robot.nv), gravity=gravity,
                            hand_wrench=hand_wrench)


def mass_matrix(robot: Robot, q) -> np.ndarray:
    """The joint-space inertia H(q), ``(..., nv, nv)``, by composite rigid bodies (MuJoCo's
    ``mj_fullM``)."""
    robot = as_robot(robot)
    batch, (q,), _ = _states(robot, (q, "q", robot.nq))
    floats, ints = packed(robot)
    H = np.empty((len(q), robot.nv, robot.nv))
    run_batch(crba_batch, (floats, ints, q, H), len(q))
    return H.reshape(batch + (robot.nv, robot.nv))


def forward_dynamics(robot: Robot, q, v, tau, *, gravity=None, hand_wrench=None,
                     method: str = "auto") -> np.ndarray:
    """Accelerations under generalized forces ``tau`` at (q, v), ``(..., nv)``.

    Args:
        method: ``"articulated"`` (or ``"auto"``), Featherstone's articulated-body
            recursion, O(n); or ``"paper"``, section 4's method: H and C + g (eqs 39-44),
            then H = L^T D L with the tree's sparsity.
    """
    if method == "crb":
        warnings.warn('method="crb" is now method="paper" (the paper\'s H and C + g solved '
                      'by L^T D L)', DeprecationWarning, stacklevel=3)
        method = "paper"
    if method not in METHODS:
        raise StateError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    robot = as_robot(robot)
    floats, ints = packed(robot)
    if method != "paper" and gravity is None and hand_wrench is None and are_states(q, v, tau):
        qdd = np.empty(robot.nv)
        if aba_one(floats, ints, q, v, tau, qdd):
            return qdd
    _no_hand(hand_wrench)
    batch, (q, v, tau), g = _states(robot, (q, "q", robot.nq), (v, "v", robot.nv),
                                    (tau, "tau", robot.nv), gravity=gravity)
    qdd = np.empty_like(v)
    if method != "paper":
        failed = run_batch(aba_batch, (floats, ints, q, v, tau, g, qdd), len(q))
    else:
        H = np.empty((robot.nv, robot.nv))
        failed = paper_batch(floats, ints, q, v, tau, g, qdd, H, 0, len(q))
    if failed >= 0:
        where = f" (state {np.unravel_index(failed, batch)})" if batch else ""
        raise StateError(
            f"{robot.source}: the mass matrix H is not positive definite at q = "
            f"{np.round(q[failed], 12).tolist()}{where}; every joint needs mass beyond it "
            f"that its motion moves (a massless leaf, or a floating base that turns freely "
            f"about an axis, cannot be accelerated)")
    return qdd.reshape(batch + (robot.nv,))


# ------------------------------------------------------------------------------------------
# kinematics
# ------------------------------------------------------------------------------------------


def frame_rows(robot: Robot, names) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The kernels' rows (link, offset from the link's O in its axes, rotation row major) of
    the frames or links called ``names``; a link without a frame of its name has its frame at
    its joint's centre in base axes (the base link's is the base frame)."""
    links, offsets, rotations = [], [], []
    frames = {f.name: f for f in robot.frames}
    for name in names:
        f = frames.get(name)
        if f is None:
            j = robot.link_index(name)  # a ModelError listing the links if it is none
            links.append(j)
            offsets.append(np.zeros(3))
            rotations.append(np.eye(3).ravel())
            continue
        j = robot.link_index(f.link)
        centre = robot.centres[j] if j >= 0 else np.zeros(3)
        links.append(j)
        offsets.append(f.position - centre)
        rotations.append(np.asarray(f.rotation, float).ravel())
    return (np.array(links, dtype=np.int64), np.array(offsets, float).reshape(-1, 3),
            np.array(rotations, float).reshape(-1, 9))


def _names(robot: Robot, frames) -> tuple[list[str], bool]:
    if frames is None:
        return [f.name for f in robot.frames], False
    if isinstance(frames, str):
        return [frames], True
    return list(frames), False


def frame_poses(robot: Robot, q, frames=None) -> tuple[np.ndarray, np.ndarray]:
    """Rotations ``(..., k, 3, 3)`` and origins ``(..., k, 3)`` of frames in world axes (eq 3
    on the tree).

    Args:
        frames: a frame or link name (then no ``k`` axis), a list of them, or None for every
            frame in ``robot.frames``.
    """
    names, single = _names(robot, frames)
    robot = as_robot(robot)
    batch, (q,), _ = _states(robot, (q, "q", robot.nq))
    floats, ints = packed(robot)
    links, offsets, rotations = frame_rows(robot, names)
    R = np.empty((len(q), len(names), 9))
    p = np.empty((len(q), len(names), 3))
    run_batch(frames_batch, (floats, ints, links, offsets, rotations, q, R, p), len(q))
    R = R.reshape(batch + (len(names), 3, 3))
    p = p.reshape(batch + (len(names), 3))
    return (R[..., 0, :, :], p[..., 0, :]) if single else (R, p)


def frame_jacobian(robot: Robot, q, frames=None) -> np.ndarray:
    """Jacobians of frame origins, ``(..., k, 6, nv)`` (see :func:`frame_poses` for
    ``frames``): rows the origin's velocity then the angular velocity, world axes (eq 4a)."""
    names, single = _names(robot, frames)
    robot = as_robot(robot)
    batch, (q,), _ = _states(robot, (q, "q", robot.nq))
    floats, ints = packed(robot)
    links, offsets, _ = frame_rows(robot, names)
    J = np.empty((len(q), len(names), 6, robot.nv))
    run_batch(jacobians_batch, (floats, ints, links, offsets, q, J), len(q))
    J = J.reshape(batch + (len(names), 6, robot.nv))
    return J[..., 0, :, :] if single else J


def _centroidal(robot: Robot, q):
    robot = as_robot(robot)
    batch, (q,), _ = _states(robot, (q, "q", robot.nq))
    floats, ints = packed(robot)
    com = np.empty((len(q), 3))
    Jc = np.empty((len(q), 3, robot.nv))
    Ag = np.empty((len(q), 6, robot.nv))
    run_batch(centroidal_batch, (floats, ints, q, com, Jc, Ag), len(q))
    return (com.reshape(batch + (3,)), Jc.reshape(batch + (3, robot.nv)),
            Ag.reshape(batch + (6, robot.nv)))


def center_of_mass(robot: Robot, q) -> np.ndarray:
    """The whole robot's mass centre (the base link included) in world coordinates,
    ``(..., 3)`` (MuJoCo's ``subtree_com`` of the base body, Pinocchio's ``com``)."""
    return _centroidal(robot, q)[0]


def center_of_mass_jacobian(robot: Robot, q) -> np.ndarray:
    """d com / d v, ``(..., 3, nv)`` (Pinocchio's ``jacobianCenterOfMass``)."""
    return _centroidal(robot, q)[1]


def centroidal_momentum_matrix(robot: Robot, q) -> np.ndarray:
    """A_g(q), ``(..., 6, nv)``: A_g v is the linear momentum, then the angular momentum
    about the mass centre, in world axes (Pinocchio's ``ccrba``, Orin and Goswami's
    centroidal momentum matrix)."""
    return _centroidal(robot, q)[2]
