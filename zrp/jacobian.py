"""The hand Jacobian J of eq 4a and its time derivative J-dot of eq 4b.

Rows 0-2 give the velocity of the hand point h, rows 3-5 the angular velocity of the hand,
both in base axes, so that (eqs 4a, 4b)

    J(q) qd = (v_h, omega_h),        J(q) qdd + Jdot(q, qd) qd = (a_h, alpha_h).

Column k is built from joint k's axis u_k = R_{k-1} u_0k and centre Q_k at q
(:mod:`zrp.kinematics`):

    revolute:   J_k = (u_k x (h - Q_k), u_k)        prismatic:   J_k = (u_k, 0).

J-dot is the exact time derivative, computed analytically with one outward recursion over the
joints: with omega_k the angular velocity of link k and v_Qk the velocity of the centre Q_k,

    d/dt u_k = omega_k x u_k,      d/dt (h - Q_k) = v_h - v_Qk.

>>> import numpy as np, zrp
>>> from zrp.jacobian import jacobian
>>> arm = zrp.examples.puma_type()
>>> J = jacobian(arm, np.zeros(6))
>>> J[:, 0].tolist()  # waist at q = 0: h = (17, 10, -22) turns about z through the origin
[-10.0, 17.0, 0.0, 0.0, 0.0, 1.0]
"""

from __future__ import annotations

import numpy as np

from .arguments import broadcast, joint_array
from .arm import Arm
from .kinematics import ChainFrames, chain_frames


def _columns(arm: Arm, axes: np.ndarray, lever: np.ndarray, d_axes=None, d_lever=None):
    """Assemble (..., 6, n) from per-joint axes and levers h - Q_k (or their derivatives)."""
    rev = ~arm.prismatic[:, None]
    if d_axes is None:
        # J_k = (u_k x (h - Q_k), u_k) revolute, (u_k, 0) prismatic  (eq 4a)
        top = np.where(rev, np.cross(axes, lever), axes)
        bottom = np.where(rev, axes, 0.0)
    else:
        # d/dt J_k = (u_k' x (h - Q_k) + u_k x (v_h - v_Qk), u_k') revolute,
        #            (u_k', 0) prismatic  (eq 4b)
        top = np.where(rev, np.cross(d_axes, lever) + np.cross(axes, d_lever), d_axes)
        bottom = np.where(rev, d_axes, 0.0)
    return np.concatenate([top, bottom], axis=-1).swapaxes(-1, -2)


def jacobian_from_frames(arm: Arm, frames: ChainFrames) -> np.ndarray:
    """J of eq 4a, ``(N, 6, n)``, from frames already computed by :func:`chain_frames`."""
    return _columns(arm, frames.axes, frames.hand[:, None, :] - frames.centres)


def jacobian(arm: Arm, q) -> np.ndarray:
    """The hand Jacobian of eq 4a at ``q``.

    Args:
        arm: the arm.
        q: joint values, shape ``(..., n)``.

    Returns:
        J, shape ``(..., 6, n)``: rows 0-2 the velocity of the hand point h, rows 3-5 the
        angular velocity of the hand, base axes (Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame
        Jacobian of the hand frame). Column units: length/rad and 1/rad (revolute), 1 and 0
        (prismatic).

    Raises:
        StateError: wrong trailing size, NaN or inf in ``q``.
    """
    q = joint_array(arm, q, "q")
    batch = q.shape[:-1]
    J = jacobian_from_frames(arm, chain_frames(arm, q.reshape(-1, arm.n)))
    return J.reshape(batch + (6, arm.n))


def jacobian_dot(arm: Arm, q, qd) -> np.ndarray:
    """The time derivative of the hand Jacobian along the motion (q, qd), eq 4b.

    Computed analytically by an outward recursion (k = 1..n), no finite differences:

        omega_1 = 0,  v_Q1 = 0                                   (the base is fixed)
        u_k' = omega_k x u_k
        omega_k+1 = omega_k + qd_k u_k  (revolute), omega_k (prismatic)
        v_Qk+1 = v_Qk + omega_k+1 x (Q_k+1 - Q_k) [+ qd_k u_k if prismatic]

    with Q_n+1 = h, so v_h = v_Qn+1, and then column k of J-dot is
    (u_k' x (h - Q_k) + u_k x (v_h - v_Qk), u_k') for a revolute joint and (u_k', 0) for a
    prismatic one. Here Q_k is joint k's centre as a point of link k.

    Args:
        arm: the arm.
        q: joint values, shape ``(..., n)``.
        qd: joint rates, shape ``(..., n)``; broadcast against ``q``.

    Returns:
        J-dot, shape ``(batch..., 6, n)``, so that ``J @ qdd + Jdot @ qd`` is the hand point's
        acceleration and the hand's angular acceleration (eq 4b).

    Raises:
        StateError: wrong shapes, NaN or inf.

    >>> import numpy as np, zrp
    >>> arm = zrp.examples.puma_type()
    >>> Jd = jacobian_dot(arm, np.zeros(6), [1.0, 0, 0, 0, 0, 0])
    >>> Jd[:, 0].tolist()  # h circles the z axis at 1 rad/s: centripetal column -(x, y, 0)
    [-17.0, -10.0, 0.0, 0.0, 0.0, 0.0]
    """
    q = joint_array(arm, q, "q")
    qd = joint_array(arm, qd, "qd")
    batch, (q, qd) = broadcast(q, qd)
    n = arm.n
    f = chain_frames(arm, q)
    points = np.concatenate([f.centres, f.hand[:, None, :]], axis=1)  # Q_1 .. Q_n, h
    N = q.shape[0]
    omega = np.zeros((N, 3))  # omega_1: the base does not turn
    v_Q = np.zeros((N, 3))  # v_Q1: joint 1's centre is fixed in the base
    d_axes = np.empty((N, n, 3))
    v_centres = np.empty((N, n, 3))
    for j in range(n):
        u = f.axes[:, j]
        v_centres[:, j] = v_Q
        # u_k' = omega_k x u_k
        d_axes[:, j] = np.cross(omega, u)
        if arm.prismatic[j]:
            # Q_k+1 - Q_k = q_k u_k + R_k b_0,k+1: the slide adds qd_k u_k
            v_Q = v_Q + qd[:, j, None] * u
        else:
            # omega_k+1 = omega_k + qd_k u_k
            omega = omega + qd[:, j, None] * u
        # v_Qk+1 = v_Qk + omega_k+1 x (Q_k+1 - Q_k)
        v_Q = v_Q + np.cross(omega, points[:, j + 1] - points[:, j])
    v_h = v_Q
    lever = f.hand[:, None, :] - f.centres
    d_lever = v_h[:, None, :] - v_centres
    Jd = _columns(arm, f.axes, lever, d_axes, d_lever)
    return Jd.reshape(batch + (6, n))
