"""Forward kinematics in the zero reference position description (paper eqs 1a, 1b, 2, 3).

Every joint k is an invariant line (u_0k, Q_0k) given at the zero position, and the hand's
displacement is the product of one screw displacement per joint (eq 1a):

    [D_H] = prod_k [D(theta_k, s_k, u_0k, Q_0k)],
    [D_k] = [[R(theta_k, u_0k), s_k u_0k - (R(theta_k, u_0k) - I) Q_0k], [0 0 0, 1]]  (eq 1b)

with theta_k = q_k, s_k = 0 for a revolute joint and theta_k = 0, s_k = q_k for a prismatic
one. The partial product D_1 ... D_k is the displacement of link k+1 from its zero position:
its rotation is R_k of eq 3, and a point of link k+1 at x_0 (zero position) is now at
R_k x_0 + t_k. Joint k's axis moves with link k: u_k = R_{k-1} u_0k (eq 2a).

All functions take ``q`` of shape ``(..., n)`` (any leading batch shape); the loop runs over
the joints, never over states.

>>> import numpy as np, zrp
>>> arm = zrp.examples.puma_type()
>>> R, p = zrp.forward_kinematics(arm, np.zeros(6))
>>> p.tolist(), bool(np.allclose(R, np.eye(3)))
([17.0, 10.0, -22.0], True)
>>> R, p = zrp.forward_kinematics(arm, [np.pi / 2, 0, 0, 0, 0, 0])
>>> np.round(p, 12).tolist()
[-10.0, 17.0, -22.0]
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .arguments import joint_array
from .arm import Arm
from .rotation import rotation_matrix


class ChainFrames(NamedTuple):
    """Every frame of the chain at one batch of states, flattened batch ``N``.

    Attributes:
        R: R_k, rotation of link k+1 from its zero position (eq 3), ``(N, n, 3, 3)``.
        t: translation t_k of D_1 ... D_k (eq 1a), ``(N, n, 3)``.
        axes: u_k = R_{k-1} u_0k (eq 2a), ``(N, n, 3)``.
        centres: joint k's centre as a point of link k, R_{k-1} Q_0k + t_{k-1}, ``(N, n, 3)``;
            any point of a revolute joint's axis is fixed in both links.
        hand: the hand point h = R_n h_0 + t_n, ``(N, 3)``.
    """

    R: np.ndarray
    t: np.ndarray
    axes: np.ndarray
    centres: np.ndarray
    hand: np.ndarray


def _apply(R: np.ndarray, x: np.ndarray) -> np.ndarray:
    """R x for R ``(N, 3, 3)`` and x ``(3,)`` or ``(N, 3)``."""
    return (R @ x[..., None])[..., 0]


def chain_frames(arm: Arm, q: np.ndarray) -> ChainFrames:
    """All link displacements D_1 ... D_k (eqs 1a, 1b, 3) for ``q`` of shape ``(N, n)``.

    ``q`` must already be checked (finite, 2-D); the public functions below do that.
    """
    N, n = q.shape
    Q0 = arm.joint_centres  # Q_0k: joint centres at the zero position
    R = np.broadcast_to(np.eye(3), (N, 3, 3)).copy()  # R_0 = I
    t = np.zeros((N, 3))  # t_0 = 0: the base does not move
    Rs = np.empty((N, n, 3, 3))
    ts = np.empty((N, n, 3))
    axes = np.empty((N, n, 3))
    centres = np.empty((N, n, 3))
    for j in range(n):
        u0 = arm.axes[j]
        # u_k = R_{k-1} u_0k  (eq 2a); centre of joint k, a point of link k
        axes[:, j] = _apply(R, u0)
        centres[:, j] = _apply(R, Q0[j]) + t
        if arm.prismatic[j]:
            # theta_k = 0, s_k = q_k: D_k = [I, s_k u_0k]  (eq 1b)
            t = t + _apply(R, q[:, j, None] * u0)
        else:
            # s_k = 0: D_k = [R(q_k, u_0k), -(R(q_k, u_0k) - I) Q_0k]  (eq 1b)
            Rk = rotation_matrix(q[:, j], u0)
            t = t + _apply(R, Q0[j] - _apply(Rk, Q0[j]))
            # R_k = R_{k-1} R(q_k, u_0k)  (eq 3)
            R = R @ Rk
        Rs[:, j] = R
        ts[:, j] = t
    # h = R_n h_0 + t_n  (eq 1a applied to the hand point)
    hand = _apply(R, arm.hand_point) + t
    return ChainFrames(Rs, ts, axes, centres, hand)


def _flat(arm: Arm, q) -> tuple[tuple[int, ...], np.ndarray]:
    q = joint_array(arm, q, "q")
    return q.shape[:-1], q.reshape(-1, arm.n)


def forward_kinematics(arm: Arm, q) -> tuple[np.ndarray, np.ndarray]:
    """Hand rotation R_n and hand point h at joint values ``q`` (eqs 1a, 1b, 3).

    Args:
        arm: the arm.
        q: joint values, shape ``(..., n)``: rad for revolute joints, the arm's length unit for
            prismatic ones.

    Returns:
        ``(R, p)``: R ``(..., 3, 3)`` the hand's rotation from its zero position (identity at
        q = 0; the tool frame is ``R @ arm.hand_rotation``, see :func:`tool_pose`), and
        p ``(..., 3)`` the hand point h in base coordinates.

    Raises:
        StateError: wrong trailing size, NaN or inf in ``q``.

    >>> import zrp
    >>> R, p = zrp.forward_kinematics(zrp.examples.puma_type(), [[0.0] * 6] * 4)
    >>> R.shape, p.shape
    ((4, 3, 3), (4, 3))
    """
    batch, q = _flat(arm, q)
    f = chain_frames(arm, q)
    return f.R[:, -1].reshape(batch + (3, 3)), f.hand.reshape(batch + (3,))


def tool_pose(arm: Arm, q) -> tuple[np.ndarray, np.ndarray]:
    """Tool frame (columns u_t, u_a x u_t, u_a) and hand point at ``q``.

    The tool frame is the hand rotation applied to the zero-position tool frame,
    ``R_n @ arm.hand_rotation``; its third column is the axial vector u_a, its first the
    transverse u_t. This is the pose of Pinocchio's "hand" frame in ``tests/pin_direct.py``.

    Returns:
        ``(R_tool (..., 3, 3), p (..., 3))``.
    """
    R, p = forward_kinematics(arm, q)
    return R @ arm.hand_rotation, p


def joint_frames(arm: Arm, q) -> tuple[np.ndarray, np.ndarray]:
    """Joint centres and axes at ``q`` (eqs 1a, 2a).

    Joint k's axis is moved by joints 1..k-1 only: u_k = R_{k-1} u_0k. Its centre is the
    collar point p_k: for a revolute joint and for a prismatic joint with its collar on link k
    ("proximal") it is fixed in link k, R_{k-1} Q_0k + t_{k-1}; for a prismatic joint with its
    collar on link k+1 ("distal") it moves with link k+1, i.e. q_k u_k further along the axis.

    Args:
        arm: the arm.
        q: joint values, shape ``(..., n)``.

    Returns:
        ``(centres, axes)``, each of shape ``(..., n, 3)``, base coordinates.

    >>> import zrp
    >>> centres, axes = zrp.joint_frames(zrp.examples.puma_type(), [0.0] * 6)
    >>> centres[2].tolist(), axes[4].tolist()
    ([17.0, 10.0, 0.0], [0.0, -1.0, 0.0])
    """
    batch, qf = _flat(arm, q)
    f = chain_frames(arm, qf)
    centres = f.centres
    distal = arm.prismatic & arm.distal
    if distal.any():
        centres = centres + np.where(distal[:, None], qf[:, :, None] * f.axes, 0.0)
    n = arm.n
    return centres.reshape(batch + (n, 3)), f.axes.reshape(batch + (n, 3))


def link_poses(arm: Arm, q) -> tuple[np.ndarray, np.ndarray]:
    """Rotations and mass centres of links 2..n+1 at ``q`` (eqs 1a, 2c, 3).

    Link k+1 is displaced by D_1 ... D_k, so its mass centre, at G_0,k+1 = Q_0k + c_0,k+1 at the
    zero position, is at R_k G_0,k+1 + t_k; this holds for either collar placement.

    Args:
        arm: the arm.
        q: joint values, shape ``(..., n)``.

    Returns:
        ``(R, G)``: R_k ``(..., n, 3, 3)`` (row j = k-1 is link k+1) and the mass centres
        G_k+1 ``(..., n, 3)``, base coordinates. Inertias at q are R_k I_0 R_k^T (eq 2e).
    """
    batch, qf = _flat(arm, q)
    f = chain_frames(arm, qf)
    G = np.einsum("nkij,kj->nki", f.R, arm.mass_centres) + f.t
    n = arm.n
    return f.R.reshape(batch + (n, 3, 3)), G.reshape(batch + (n, 3))
