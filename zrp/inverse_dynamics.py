"""Inverse dynamics and joint reactions in the zero reference position description (section 3).

The recursive Newton-Euler formulation of the paper in its "star" form (eqs 17-29): every
vector of link k+1 is expressed in that link's own zero-position axes (premultiplied by
R_k^T), so that the only data needed are the zero-position vectors u_0k, c_0,k+1, d_0,k+1 and
inertias I_0,k+1, and the only rotation is one R(q_k, u_0k) per revolute joint (eq 1b), built
once from sin and cos and applied to several vectors. No product R_k of eq 3 and no rotated
inertia (eq 2e) is ever formed.

Numbering (see :mod:`zrp.arm`): joint k = 1..n moves link k+1; row ``j = k - 1`` of the arm's
arrays describes joint k and link k+1. Link 1 is the fixed base.

* :func:`inverse_dynamics` computes, for given (q, qd, qdd), the link motions from the base
  outward (eqs 40-44, the rearranged recursion of section 4) and then the joint reactions and
  actuator forces from the hand inward (eqs 25-29). It is a compiled kernel (:mod:`zrp._jit`)
  written as scalar arithmetic, one equation per line, so that :mod:`zrp.opcount` counts its
  operations on the very same source.
* :func:`hand_driven_inverse_dynamics` is the paper's own recursion of section 3: the motion of
  the hand (omega_h, alpha_h, a_h) as a trajectory specifies it is carried inward, link by link,
  from the hand to the base (eqs 5-11 in their star form 18-24), and the forces with it
  (eqs 25-29). It is a plain, vectorised numpy transcription, for reading.
* :func:`joint_reactions` returns the force N_k and moment T_k that link k exerts on link k+1 at
  the centre of joint k (eqs 14, 15), in base axes.

Prismatic collars (eqs 7, 8, 20, 21): the centre of a prismatic joint k is fixed in link k
when its collar is on link k ("proximal") and in link k+1 when it is on link k+1 ("distal").
The actuator forces do not depend on this; the reaction moments T_k do, because they are taken
about different points once q_k != 0: T_proximal = T_distal + (q_k u_k) x N_k.

>>> import numpy as np, zrp
>>> from zrp.inverse_dynamics import inverse_dynamics
>>> arm = zrp.examples.puma_type()
>>> tau = inverse_dynamics(arm, np.zeros(6), np.zeros(6), np.zeros(6))
>>> np.round(tau, 9).tolist()  # holding the arm at the zero position against gravity, lbf-in
[0.0, -468.0, 0.0, 0.0, 0.0, 0.0]
"""

from __future__ import annotations

import math

import numpy as np

from . import trees
from ._jit import (
    all_finite,
    are_states,
    gravity_row,
    inputs_in_range,
    kernel,
    model_arrays,
    packed_model,
    row,
    run_batch,
    unpack,
)
from .arguments import dynamics_arguments, joint_array, vector_array
from .arm import Arm
from .kinematics import forward_kinematics
from .robot import Robot
from .rotation import rotation_matrix
from .spatial import compose, cross, dot, rotate, rotate_t, rotation

# ------------------------------------------------------------------------------------------
# Kernels: one state, scalar arithmetic, one equation per line
# ------------------------------------------------------------------------------------------


@kernel
def _hand_star(prismatic, R, w):
    """The hand wrench (force, moment) in the hand link's zero-position axes: R_n^T w.

    Carried outward with one R^T(q_k, u_0k) per revolute joint (eq 17), no product R_n.
    """
    fx = w[0]
    fy = w[1]
    fz = w[2]
    mx = w[3]
    my = w[4]
    mz = w[5]
    for j in range(prismatic.shape[0]):
        if not prismatic[j]:
            fx, fy, fz = rotate_t(R[j], fx, fy, fz)
            mx, my, mz = rotate_t(R[j], mx, my, mz)
    return fx, fy, fz, mx, my, mz


@kernel
def _newton_euler_batch(u, c, b, mass, inertia, prismatic, proximal, a_base, q, qd, qdd, hand,
                        tau, N, T, want, start, stop):
    """The star-form Newton-Euler recursion for the states start..stop-1 (section 3).

    Per state: link motions from the base outward (eqs 40-44) and each link's inertia loads
    (eqs 25, 26); then the joint reactions and actuator forces from the hand inward
    (eqs 27-29); then, when ``want``, the reactions in base axes (see below).

    Star vectors of link k+1 are in its zero-position axes. The outward pass carries omega*,
    alpha*, the acceleration a*_p of the centre of the next joint as a point of the current
    link, and the current link's acceleration tensor [W] = [alpha*] + [omega*]^2 (for two
    points A, B of one link a_B = a_A + [W] (B - A): the two lever-arm terms of eqs 42 and 44
    in one product). Gravity enters as the acceleration ``a_base = -g`` of the base (link 1):
    m a*_G is then m (a_G - g)*, and the weights W_k of eqs 14, 15 are included exactly.

    The inward pass gives N*_k and T*_k, the force and moment that link k exerts on link k+1,
    in link k+1's zero-position axes, about the centre of joint k taken as a point of link k+1
    (for a prismatic joint the "distal" centre); the actuator force is the same about either
    point. For the reactions in base axes (``want``) they are rotated by R_k, built as the
    running product of eq 3 (only the reactions need it), and T_k is moved to the proximal
    centre for a prismatic joint whose collar is on link k.

    Args:
        u, c, b, mass, inertia, prismatic, proximal: :class:`zrp._jit.ModelArrays` fields.
        a_base: -g, base axes, one row per state or one row for all, ``(N or 1, 3)``.
        q, qd, qdd: the states, ``(N, n)``.
        hand: hand wrenches (force, moment) on the hand at h, base axes, ``(N or 1, 6)``, or
            ``(0, 6)`` for none.
        tau: out, ``(N, n)``.
        N, T: out when ``want``: N_k, T_k in base axes, ``(N, n, 3)`` each.

    Work arrays, allocated once per call: R (``(n, 9)``, R(q_k, u_0k) row major; rows of
    prismatic joints unused); L (row j < n-1: the lever from joint k's centre to joint k+1's
    as points of link k+1); F (-(F*_k+1 + W*_k+1) = m (a*_G - g*), eqs 12, 25); M (-M*_k+1 =
    [I_0] alpha* + omega* x [I_0] omega*, eqs 13, 26); Ns, Ts (N*_k, T*_k).
    """
    n = u.shape[0]
    R = np.empty((n, 9))
    L = np.empty((n, 3))
    F = np.empty((n, 3))
    M = np.empty((n, 3))
    Ns = np.empty((n, 3))
    Ts = np.empty((n, 3))
    has_hand = hand.shape[0] > 0
    w = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for i in range(start, stop):
        ab = row(a_base, i)

        # ---- base to hand: link motions, inertia loads (eqs 40-44, 25, 26) ----
        # Link 1 (the base) does not move: omega* = alpha* = 0, [W] = 0.
        wx = 0.0
        wy = 0.0
        wz = 0.0
        ax = 0.0
        ay = 0.0
        az = 0.0
        # [W] off the diagonal, and S_ii = -W_ii = |omega|^2 - omega_i^2 on it
        W01 = 0.0
        W02 = 0.0
        W10 = 0.0
        W12 = 0.0
        W20 = 0.0
        W21 = 0.0
        S00 = 0.0
        S11 = 0.0
        S22 = 0.0
        # every point of the base accelerates at -g (gravity as a base acceleration)
        px = ab[0]
        py = ab[1]
        pz = ab[2]
        for j in range(n):
            ux = u[j, 0]
            uy = u[j, 1]
            uz = u[j, 2]
            if j > 0:
                lx = b[j - 1, 0]
                ly = b[j - 1, 1]
                lz = b[j - 1, 2]
                if prismatic[j]:
                    # joint k's centre as a point of link k+1 lies q_k u_0k further along link k:
                    # lever b_0k + q_k u_0k, whichever link carries the collar (eqs 20, 21 put
                    # q_k u_0k into d_0k or into c_0,k+1; their sum is the same)
                    lx = lx + q[i, j] * ux
                    ly = ly + q[i, j] * uy
                    lz = lz + q[i, j] * uz
                L[j - 1, 0] = lx
                L[j - 1, 1] = ly
                L[j - 1, 2] = lz
                # a*_p at joint k's centre on link k = a*_p,k-1 + [W_k] lever   (eqs 42, 44)
                px = px - S00 * lx + W01 * ly + W02 * lz
                py = py + W10 * lx - S11 * ly + W12 * lz
                pz = pz + W20 * lx + W21 * ly - S22 * lz
            zx = qd[i, j] * ux
            zy = qd[i, j] * uy
            zz = qd[i, j] * uz
            if prismatic[j]:
                # R(0, u_0k) = I: omega*, alpha* and [W] carry over   (eqs 40, 41)
                cx, cy, cz = cross(wx, wy, wz, zx, zy, zz)
                # a*_p,k+1 = a*_p,k + qdd_k u_0k + 2 qd_k omega*_k x u_0k   (eq 43)
                px = px + qdd[i, j] * ux + 2.0 * cx
                py = py + qdd[i, j] * uy + 2.0 * cy
                pz = pz + qdd[i, j] * uz + 2.0 * cz
            else:
                Rj = rotation(math.sin(q[i, j]), math.cos(q[i, j]), ux, uy, uz)
                for m in range(9):
                    R[j, m] = Rj[m]
                if j == 0:
                    # omega*_2 = qd_1 u_01, alpha*_2 = qdd_1 u_01   (eqs 40, 41 on the fixed base)
                    wx = zx
                    wy = zy
                    wz = zz
                    ax = qdd[i, j] * ux
                    ay = qdd[i, j] * uy
                    az = qdd[i, j] * uz
                else:
                    # omega*_k+1 = R^T(q_k, u_0k) omega*_k + qd_k u_0k   (eq 40; R^T u_0k = u_0k)
                    wx, wy, wz = rotate_t(Rj, wx, wy, wz)
                    wx = wx + zx
                    wy = wy + zy
                    wz = wz + zz
                    # alpha*_k+1 = R^T alpha*_k + qdd_k u_0k + omega*_k+1 x qd_k u_0k   (eq 41;
                    # R^T (omega*_k x u_0k) = (omega*_k+1 - qd_k u_0k) x u_0k)
                    ax, ay, az = rotate_t(Rj, ax, ay, az)
                    cx, cy, cz = cross(wx, wy, wz, zx, zy, zz)
                    ax = ax + qdd[i, j] * ux + cx
                    ay = ay + qdd[i, j] * uy + cy
                    az = az + qdd[i, j] * uz + cz
                # a*_p,k+1 = R^T(q_k, u_0k) a*_p,k   (eq 43)
                px, py, pz = rotate_t(Rj, px, py, pz)
                # [W] = [alpha*] + omega* omega*^T - |omega*|^2 I
                wxx = wx * wx
                wyy = wy * wy
                wzz = wz * wz
                wxy = wx * wy
                wxz = wx * wz
                wyz = wy * wz
                S00 = wyy + wzz
                S11 = wxx + wzz
                S22 = wxx + wyy
                W01 = wxy - az
                W10 = wxy + az
                W02 = wxz + ay
                W20 = wxz - ay
                W12 = wyz - ax
                W21 = wyz + ax
            # a*_G,k+1 = a*_p,k+1 + [W] c_0,k+1   (eq 44)
            cx = c[j, 0]
            cy = c[j, 1]
            cz = c[j, 2]
            gx = px - S00 * cx + W01 * cy + W02 * cz
            gy = py + W10 * cx - S11 * cy + W12 * cz
            gz = pz + W20 * cx + W21 * cy - S22 * cz
            # -(F*_k+1 + W*_k+1) = m_k+1 (a*_G,k+1 - g*)   (eqs 12, 25)
            m_ = mass[j]
            F[j, 0] = m_ * gx
            F[j, 1] = m_ * gy
            F[j, 2] = m_ * gz
            # [I_0] omega*
            Ixx = inertia[j, 0]
            Iyy = inertia[j, 1]
            Izz = inertia[j, 2]
            Ixy = inertia[j, 3]
            Ixz = inertia[j, 4]
            Iyz = inertia[j, 5]
            hx = Ixx * wx + Ixy * wy + Ixz * wz
            hy = Ixy * wx + Iyy * wy + Iyz * wz
            hz = Ixz * wx + Iyz * wy + Izz * wz
            ex, ey, ez = cross(wx, wy, wz, hx, hy, hz)
            # -M*_k+1 = [I_0] alpha* + omega* x [I_0] omega*   (eqs 13, 26)
            M[j, 0] = Ixx * ax + Ixy * ay + Ixz * az + ex
            M[j, 1] = Ixy * ax + Iyy * ay + Iyz * az + ey
            M[j, 2] = Ixz * ax + Iyz * ay + Izz * az + ez
        if has_hand:
            w = _hand_star(prismatic, R, row(hand, i))

        # ---- hand to base: reactions and actuator forces (eqs 25-29) ----
        nx = 0.0
        ny = 0.0
        nz = 0.0
        tx = 0.0
        ty = 0.0
        tz = 0.0
        for j in range(n - 1, -1, -1):
            fx = F[j, 0]
            fy = F[j, 1]
            fz = F[j, 2]
            # c_0,k+1 x -(F* + W*): moment of the link's own loads about joint k's centre
            kx, ky, kz = cross(c[j, 0], c[j, 1], c[j, 2], fx, fy, fz)
            if j == n - 1:
                # N*_n = -(F* + W*)_n+1,  T*_n = -M* - c x (F* + W*)   (eqs 27, 28, hand link)
                nx = fx
                ny = fy
                nz = fz
                tx = M[j, 0] + kx
                ty = M[j, 1] + ky
                tz = M[j, 2] + kz
                if has_hand:
                    # the environment's wrench (F_h, M_h) on the hand at h, b_0,n+1 from the centre
                    ox, oy, oz = cross(b[j, 0], b[j, 1], b[j, 2], w[0], w[1], w[2])
                    nx = nx - w[0]
                    ny = ny - w[1]
                    nz = nz - w[2]
                    tx = tx - w[3] - ox
                    ty = ty - w[4] - oy
                    tz = tz - w[5] - oz
            else:
                if prismatic[j + 1]:
                    # R(0, u) = I: the child's reaction is already in these axes
                    ox = nx
                    oy = ny
                    oz = nz
                    rx = tx
                    ry = ty
                    rz = tz
                else:
                    # R(q_k+1, u_0,k+1) N*_k+1 and R T*_k+1: the child's reaction in these axes
                    ox, oy, oz = rotate(R[j + 1], nx, ny, nz)
                    rx, ry, rz = rotate(R[j + 1], tx, ty, tz)
                sx, sy, sz = cross(L[j, 0], L[j, 1], L[j, 2], ox, oy, oz)
                # N*_k = R N*_k+1 - W*_k+1 - F*_k+1   (eq 27)
                nx = ox + fx
                ny = oy + fy
                nz = oz + fz
                # T*_k = R T*_k+1 - M*_k+1 + p_k p_k+1 x R N*_k+1 - c x (W* + F*)   (eq 28)
                tx = rx + M[j, 0] + kx + sx
                ty = ry + M[j, 1] + ky + sy
                tz = rz + M[j, 2] + kz + sz
            if want:
                # kept for the reactions in base axes below
                Ns[j, 0] = nx
                Ns[j, 1] = ny
                Ns[j, 2] = nz
                Ts[j, 0] = tx
                Ts[j, 1] = ty
                Ts[j, 2] = tz
            if prismatic[j]:
                # f_k = N*_k . u_0k   (eq 29, prismatic)
                tau[i, j] = dot(nx, ny, nz, u[j, 0], u[j, 1], u[j, 2])
            else:
                # f_k = T*_k . u_0k   (eq 29, revolute)
                tau[i, j] = dot(tx, ty, tz, u[j, 0], u[j, 1], u[j, 2])
        if not want:
            continue
        # ---- the reactions in base axes, about the collar's centre ----
        C = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        for j in range(n):
            if not prismatic[j]:
                # R_k = R_k-1 R(q_k, u_0k)   (eq 3), row major
                C = compose(C, R[j])
            nx = Ns[j, 0]
            ny = Ns[j, 1]
            nz = Ns[j, 2]
            tx = Ts[j, 0]
            ty = Ts[j, 1]
            tz = Ts[j, 2]
            if proximal[j]:
                # centre fixed in link k: T_prox = T_dist + (q_k u_0k) x N   (eqs 7, 8)
                sx, sy, sz = cross(u[j, 0], u[j, 1], u[j, 2], nx, ny, nz)
                tx = tx + q[i, j] * sx
                ty = ty + q[i, j] * sy
                tz = tz + q[i, j] * sz
            # N_k = R_k N*_k, T_k = R_k T*_k (the star definition of eq 17, undone)
            nx, ny, nz = rotate(C, nx, ny, nz)
            tx, ty, tz = rotate(C, tx, ty, tz)
            N[i, j, 0] = nx
            N[i, j, 1] = ny
            N[i, j, 2] = nz
            T[i, j, 0] = tx
            T[i, j, 1] = ty
            T[i, j, 2] = tz


# ------------------------------------------------------------------------------------------
# Public functions
# ------------------------------------------------------------------------------------------

#: placeholder for the reaction outputs when only tau is wanted (empty: nothing to write)
_NO_REACTIONS = np.empty((0, 0, 3))


def _joint_arrays(arm: Arm, q, qd, qdd) -> list[np.ndarray]:
    return [joint_array(arm, q, "q"), joint_array(arm, qd, "qd"), joint_array(arm, qdd, "qdd")]


@kernel
def _inverse_dynamics_one(floats, flags, q, qd, qdd, tau):
    """:func:`inverse_dynamics` of one state ``(n,)`` with the arm's gravity and no hand load.

    Returns False, with nothing promised about ``tau``, when an input or the result is not
    finite: the caller then takes the checked path, which says what is wrong.
    """
    n = q.shape[0]
    if not inputs_in_range(q, qd, qdd, floats):
        return False
    u, c, d, b, mass, inertia, prismatic, distal, proximal, gravity = unpack(floats, flags, n)
    none = np.empty((0, 0, 3))
    _newton_euler_batch(u, c, b, mass, inertia, prismatic, proximal, gravity_row(gravity, -1.0),
                        q.reshape((1, n)), qd.reshape((1, n)), qdd.reshape((1, n)),
                        np.empty((0, 6)), tau.reshape((1, n)), none, none, False, 0, 1)
    return all_finite(tau)


def inverse_dynamics(arm: Arm, q, qd, qdd, *, gravity=None, hand_wrench=None) -> np.ndarray:
    """Actuator forces and torques f_k for joint motions (q, qd, qdd) (section 3, eqs 18-29).

    Star form of the recursive Newton-Euler equations: link motions from the base outward
    (eqs 40-44, with eqs 20, 21 for prismatic collars), then the reactions and actuator forces
    from the hand inward (eqs 25-29). Only zero-position data and one rotation R(q_k, u_0k)
    per revolute joint are used. Gravity is applied as an acceleration -g of the base, which
    adds each link's weight W_k of eqs 14, 15 exactly.

    Args:
        arm: the arm.
        q, qd, qdd: joint values, rates and accelerations, shape ``(..., n)`` each (broadcast
            against each other): rad, rad/s, rad/s^2 for revolute joints, the arm's length unit
            (per s, per s^2) for prismatic ones.
        gravity: acceleration of gravity, base axes, length/s^2, ``(3,)`` (or ``(..., 3)``,
            broadcast against the states); default ``arm.gravity``. Pass zeros for none.
        hand_wrench: force and moment ``(..., 6)`` = (F_h, M_h) applied TO the hand by the
            environment, at the hand point h, base axes (end-effector loading, the g term of
            eq 39); then ``tau = tau_free - J^T w``.

    Returns:
        tau, shape ``(..., n)``: torques (force*length) at revolute joints, forces at prismatic
        ones, in the arm's units.

    Raises:
        StateError: an argument of the wrong shape, or with NaN or inf (names the argument).

    Single states: when q, qd and qdd are each a C-contiguous float64 array of shape ``(n,)``
    and gravity and hand_wrench are left out, one compiled call checks and computes them
    (about 3 us for 6 joints, against ~15 us through the general argument handling); any
    other input takes the general path, and bad values give the same errors either way.
    """
    if type(arm) is Robot:
        return trees.inverse_dynamics(arm, q, qd, qdd, gravity=gravity, hand_wrench=hand_wrench)
    floats, flags, n = packed_model(arm)
    if gravity is None and hand_wrench is None and are_states(q, qd, qdd):
        tau = np.empty(n)
        if _inverse_dynamics_one(floats, flags, q, qd, qdd, tau):
            return tau
    batch, (q_, qd_, qdd_), g, hand = dynamics_arguments(arm, _joint_arrays(arm, q, qd, qdd),
                                                         gravity, hand_wrench)
    m = model_arrays(arm)
    tau = np.empty_like(q_)
    run_batch(_newton_euler_batch,
              (m.u, m.c, m.b, m.mass, m.inertia, m.prismatic, m.proximal, -g,
               q_, qd_, qdd_, hand, tau, _NO_REACTIONS, _NO_REACTIONS, False), q_.shape[0])
    return tau.reshape(batch + (arm.n,))


def joint_reactions(arm: Arm, q, qd, qdd, *, gravity=None,
                    hand_wrench=None) -> tuple[np.ndarray, np.ndarray]:
    """Joint reaction forces N_k and moments T_k (eqs 14, 15, 27, 28), base axes.

    N_k and T_k are the force and moment that link k exerts on link k+1 at the centre of joint
    k (they include the actuator's force or torque along u_k). The centre is the collar point
    of eqs 7, 8: for revolute joints any point of the axis is fixed in both links; for a
    prismatic joint it is the point fixed in link k ("proximal" collar) or in link k+1
    ("distal"), which differ by q_k u_k once q_k != 0. N_k does not depend on the collar,
    T_k does: T_proximal = T_distal + (q_k u_k) x N_k.

    Args:
        arm, q, qd, qdd, gravity, hand_wrench: as for :func:`inverse_dynamics`.

    Returns:
        ``(N, T)``, each ``(..., n, 3)``: row j is joint k = j + 1; force and moment units of
        the arm.

    Raises:
        StateError: an argument of the wrong shape, or with NaN or inf.
    """
    batch, (q_, qd_, qdd_), g, hand = dynamics_arguments(arm, _joint_arrays(arm, q, qd, qdd),
                                                         gravity, hand_wrench)
    m = model_arrays(arm)
    count, n = q_.shape
    tau = np.empty_like(q_)
    N = np.empty((count, n, 3))
    T = np.empty((count, n, 3))
    run_batch(_newton_euler_batch,
              (m.u, m.c, m.b, m.mass, m.inertia, m.prismatic, m.proximal, -g,
               q_, qd_, qdd_, hand, tau, N, T, True), count)
    return N.reshape(batch + (n, 3)), T.reshape(batch + (n, 3))


# ------------------------------------------------------------------------------------------
# The paper's hand-driven recursion (section 3), numpy, for reading
# ------------------------------------------------------------------------------------------


def _mv(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R v over a batch: ``(N, 3, 3), (N, 3) -> (N, 3)``."""
    return np.einsum("nij,nj->ni", R, v)


def _mtv(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R^T v over a batch."""
    return np.einsum("nji,nj->ni", R, v)


def hand_driven_inverse_dynamics(arm: Arm, q, qd, qdd, omega_h, alpha_h, a_h, *, gravity=None,
                                 hand_wrench=None) -> np.ndarray:
    """Actuator forces from the hand's motion, recursing from the hand to the base (section 3).

    This is the recursion exactly as the paper states it: the hand's angular velocity omega_h,
    angular acceleration alpha_h and the acceleration a_h of its point h (as a trajectory
    specifies them, eqs 35-38), together with (q, qd, qdd) from the inverse kinematics
    (eqs 4a, 4b), give each link's motion inward from the hand, link k+1 to link k:

        omega*_k = R(q_k, u_0k) omega*_k+1 - qd_k u_0k                        (eq 18)
        alpha*_k = R alpha*_k+1 - qdd_k u_0k - qd_k omega*_k x u_0k           (eq 19)
        a*_p(k+1) = a*_G,k+1 - omega*_k+1 x (omega*_k+1 x r) - alpha*_k+1 x r  (eq 22)
        a*_p(k) = R a*_p(k+1)  [- qdd_k u_0k - 2 qd_k omega*_k x u_0k]        (eq 23)
        a*_G,k = a*_p(k) - omega*_k x (omega*_k x s) - alpha*_k x s           (eq 24)

    (revolute joints; for a prismatic joint R = I and the bracketed terms of eq 23 replace the
    qd/qdd terms of eqs 18, 19), with r = p_k G_k+1 (eq 21) and s = G_k p_k (eq 20) honouring
    the collar, followed by the inertia loads and reactions (eqs 25-28, with the weights W_k
    explicit, g* carried inward like the other vectors) and the actuator forces (eq 29).

    The star vectors of the hand link start from R_n^T times the hand's base-axes vectors; R_n
    is the hand's rotation from its zero position (the trajectory's hand orientation), computed
    here from q by eq 3. The result equals :func:`inverse_dynamics` when the hand motion is
    the one (q, qd, qdd) produce; otherwise it is the torque of a motion that violates the
    joint constraints (the recursion does not check consistency: the base link's residual
    omega*_1, alpha*_1 would be non-zero).

    Args:
        arm: the arm.
        q, qd, qdd: joint values, rates and accelerations ``(..., n)``.
        omega_h, alpha_h: the hand's angular velocity and acceleration ``(..., 3)``, base axes.
        a_h: the acceleration of the hand point h ``(..., 3)``, base axes (not including g).
        gravity, hand_wrench: as for :func:`inverse_dynamics`.

    Returns:
        tau ``(..., n)``.

    Raises:
        StateError: an argument of the wrong shape, or with NaN or inf.
    """
    arrays = _joint_arrays(arm, q, qd, qdd) + [
        vector_array(omega_h, "omega_h"), vector_array(alpha_h, "alpha_h"),
        vector_array(a_h, "a_h")]
    batch, flat, g, hand = dynamics_arguments(arm, arrays, gravity, hand_wrench)
    q, qd, qdd, omega_h, alpha_h, a_h = flat
    count, n = q.shape
    g = np.broadcast_to(g, (count, 3))
    u0 = arm.axes
    rev = ~arm.prismatic
    # R(q_k, u_0k), identity for prismatic joints (theta_k = 0)
    Rk = rotation_matrix(np.where(rev, q, 0.0), u0)  # (count, n, 3, 3)
    Rn, _ = forward_kinematics(arm, q)  # R_n, the hand's rotation (eq 3)

    # Hand link (link n+1, row n-1): star vectors = R_n^T (base-axes vectors)   (eq 17)
    w = _mtv(Rn, omega_h)
    al = _mtv(Rn, alpha_h)
    gs = _mtv(Rn, g)
    d = arm.d[n - 1]
    # a*_G,n+1 = a*_h - omega* x (omega* x d) - alpha* x d   (eq 11 with h for p_n+1)
    aG = _mtv(Rn, a_h) - np.cross(w, np.cross(w, d)) - np.cross(al, d)

    # Link motions, hand to base (eqs 18-24); row j holds link k+1 = j + 2
    omegas = np.empty((count, n, 3))
    alphas = np.empty((count, n, 3))
    a_Gs = np.empty((count, n, 3))
    g_stars = np.empty((count, n, 3))
    for j in range(n - 1, -1, -1):
        omegas[:, j], alphas[:, j], a_Gs[:, j], g_stars[:, j] = w, al, aG, gs
        uj = u0[j]
        Rj = Rk[:, j]
        qdj, qddj = qd[:, j, None], qdd[:, j, None]
        # r = p_k G_k+1: c_0,k+1, or c_0,k+1 + q_k u_0k for a proximal prismatic collar (eq 21)
        r = arm.c[j] + (q[:, j, None] * uj if arm.prismatic[j] and not arm.distal[j] else 0.0)
        # a*_p on link k+1 at joint k's centre   (eq 22)
        a_p = aG - np.cross(w, np.cross(w, r)) - np.cross(al, r)
        if rev[j]:
            # omega*_k = R omega*_k+1 - qd_k u_0k   (eq 18)
            w = _mv(Rj, w) - qdj * uj
            # alpha*_k = R alpha*_k+1 - qdd_k u_0k - qd_k omega*_k x u_0k   (eq 19)
            al = _mv(Rj, al) - qddj * uj - qdj * np.cross(w, uj)
            # a*_p on link k: the coincident point has the same acceleration   (eq 23)
            a_p = _mv(Rj, a_p)
            gs = _mv(Rj, gs)
        else:
            # omega*_k = omega*_k+1, alpha*_k = alpha*_k+1   (eqs 18, 19)
            # a*_p(k) = a*_p(k+1) - qdd_k u_0k - 2 qd_k omega*_k x u_0k   (eq 23)
            a_p = a_p - qddj * uj - 2.0 * qdj * np.cross(w, uj)
        if j > 0:
            # s = G_k p_k: d_0k, or d_0k + q_k u_0k for a distal prismatic collar (eq 20)
            s = arm.d[j - 1] + (q[:, j, None] * uj if arm.prismatic[j] and arm.distal[j]
                                else 0.0)
            # a*_G,k = a*_p(k) - omega*_k x (omega*_k x s) - alpha*_k x s   (eq 24)
            aG = a_p - np.cross(w, np.cross(w, s)) - np.cross(al, s)

    # Forces, hand to base (eqs 25-29), each in the axes of the link that exerts it
    tau = np.empty((count, n))
    if hand.shape[0] > 0:
        # the hand link exerts -F_h, -M_h on the environment at h
        hand = np.broadcast_to(hand, (count, 6))
        N = -_mtv(Rn, hand[:, :3])
        T = -_mtv(Rn, hand[:, 3:])
    else:
        N = np.zeros((count, 3))
        T = np.zeros((count, 3))
    for j in range(n - 1, -1, -1):
        I0 = arm.inertia[j]
        m_ = arm.mass[j]
        w, al, aG, gs = omegas[:, j], alphas[:, j], a_Gs[:, j], g_stars[:, j]
        # F*_k = -m_k a*_G,k   (eq 25);  W*_k = m_k g*
        F = -m_ * aG
        W = m_ * gs
        # M*_k = -[Omega*_k][I_0k] omega*_k - [I_0k] alpha*_k   (eq 26)
        Mk = -np.cross(w, w @ I0) - al @ I0
        uj = u0[j]
        r = arm.c[j] + (q[:, j, None] * uj if arm.prismatic[j] and not arm.distal[j] else 0.0)
        if j < n - 1:
            s = arm.d[j] + (q[:, j + 1, None] * u0[j + 1]
                            if arm.prismatic[j + 1] and arm.distal[j + 1] else 0.0)
        else:
            s = arm.d[j]  # G_n+1 -> h
        # N_k = N_k+1 - W_k - F_k   (eq 14, in link k+1's axes)
        N_k = N - W - F
        # T_k = T_k+1 - M_k + p_k p_k+1 x N_k+1 - p_k G_k+1 x (W_k + F_k)   (eq 15)
        T_k = T - Mk + np.cross(r + s, N) - np.cross(r, W + F)
        # into link k's axes: N*_k = R(q_k, u_0k) (...)   (eqs 27, 28)
        N = _mv(Rk[:, j], N_k)
        T = _mv(Rk[:, j], T_k)
        # f_k = T*_k . u_0k (revolute) or N*_k . u_0k (prismatic)   (eq 29)
        tau[:, j] = (N if arm.prismatic[j] else T) @ uj
    return tau.reshape(batch + (n,))
