"""Direct dynamics (paper section 4): H(q) qdd + C(q, qd) + g(q) = f  (eq 39).

The equations of motion are built the paper's way. The outward recursion of eqs 40-44 runs
from the base to the hand; because the joint accelerations are unknown, every quantity that
depends on them (alpha*, a*_p, a*_G, and in the inward pass F*, M*, N*, T* and f) is carried
as a 3 x (n+1) array: column i holds the coefficient of qdd_i, the last column the terms that
do not depend on qdd. Eqs 25-29 then run inward and give, row by row, the n x (n+1) matrix
[H | C + g]. The paper's two observations keep the work down:

1. link k+1 moves with qdd_1..qdd_k only, so the columns k+1..n of its arrays are null and
   are never computed;
2. H is symmetric, so only its lower triangle is formed: at joint k the inward arrays keep
   the columns 1..k only.

Gravity enters as an upward acceleration -g of the base (so W_k + F_k = -m_k a*_Gk, a standard
saving, exact), and a wrench applied to the hand enters as the load N*, T* the hand passes
on at the hand point, so that eq 39's g(q) includes "gravity and end-effector loading".
``forward_dynamics(..., method="paper")`` solves eq 39 by an LDL^T decomposition of H (the
paper's observation 3), in compiled code, without forming an inverse; ``method="articulated"``
(and ``"auto"``, the default) computes the same accelerations in O(n) by the articulated-body
recursion of :mod:`zrp.articulated`, which never forms H.

All kernels are scalar, component-wise numba code (see :mod:`zrp._jit`) with the loop over
states inside compiled code; large batches are split over the machine's cores
(:func:`zrp._jit.run_batch`; the kernels release the GIL).
"""

from __future__ import annotations

import math
import warnings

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
from .arguments import dynamics_arguments, joint_array
from .arm import Arm
from .articulated import _articulated_batch, _composite_rigid_body_batch
from .errors import StateError
from .robot import Robot
from .spatial import cross, dot, rotate, rotate_t, rotation

# An LDL^T pivot D_k below this fraction of H_kk means H is not (numerically) positive
# definite: a massless chain, or a conditioning so poor (> 1e13) that qdd carries no digits.
_PIVOT_RTOL = 1e-13

#: The methods of :func:`forward_dynamics`: "paper" is the paper's (H and C + g by eqs 40-44
#: and 25-29, then LDL^T, O(n^3)); "articulated" the O(n) articulated-body recursion of
#: :mod:`zrp.articulated`; "auto" picks by the number of joints.
FORWARD_METHODS = ("auto", "paper", "articulated")
#: The former name of "paper", still accepted with a DeprecationWarning: it said "composite
#: rigid body", which is :func:`mass_matrix`'s recursion, not the paper's eqs 39-44.
_DEPRECATED_METHODS = {"crb": "paper"}
#: "auto" uses the articulated-body recursion from this many joints on, the paper's method
#: below. Measured on one core (2-core Xeon, random chains, 4,000 states, best of 15), us per
#: state, paper vs articulated: n = 1: 0.20 vs 0.05; 2: 0.28 vs 0.18; 3: 0.38 vs 0.27;
#: 4: 0.50 vs 0.38; 6: 0.76 vs 0.61; 8: 2.6 vs 2.5; 16: 6.3 vs 2.9; 48: 66 vs 15 (load
#: average 7: other work on the cores, ratios within one run). The articulated recursion is
#: the faster from one joint on (H alone, which it never forms, costs about as much as the
#: whole recursion).
ARTICULATED_FROM = 1


# -- kernels ------------------------------------------------------------------------------------


@kernel
def _work_arrays(n):
    """The work arrays of :func:`_equations_of_motion` for an n-joint arm, made once per
    batch: omega (n, 3); alpha, a_G (n, 3, n+1); a_p (3, n+1); R_joint (n, 9); c_eff, d_eff
    (n, 3); N, T (3, n+1)."""
    return (np.zeros((n, 3)), np.zeros((n, 3, n + 1)), np.zeros((n, 3, n + 1)),
            np.zeros((3, n + 1)), np.zeros((n, 9)), np.zeros((n, 3)), np.zeros((n, 3)),
            np.zeros((3, n + 1)), np.zeros((3, n + 1)))


@kernel
def _equations_of_motion(axes, c0, d0, mass, inertia, prismatic, distal,
                         q, qd, g, wrench, has_wrench, want_H, want_h, H, h, work):
    """Lower triangle of H and the vector C + g of eq 39 for one state (eqs 40-44, 25-29).

    Column i < n of every 3 x (n+1) work array holds the coefficient of qdd_i, column n the
    rest. Row j of the per-link arrays belongs to link j+2 in the paper's numbering (the link
    joint j+1 moves); all star vectors of a link are in that link's own zero-position axes.

    Args:
        axes, c0, d0, mass, inertia, prismatic, distal: the arm
            (:class:`zrp._jit.ModelArrays` fields u, c, d, mass, inertia, prismatic, distal).
        q, qd: joint values and rates, shape (n,).
        g: acceleration of gravity, base axes, shape (3,).
        wrench: (force, moment) applied to the hand at h, base axes, shape (6,).
        has_wrench: whether ``wrench`` is to be used.
        want_H, want_h: compute the qdd columns (H) and/or the constant column (C + g).
        H: out, (n, n): the lower triangle (j >= i) is written.
        h: out, (n,).
        work: the work arrays of :func:`_work_arrays`.
    """
    omega, alpha, a_G, a_p, R_joint, c_eff, d_eff, N, T = work
    n = axes.shape[0]
    K = n  # index of the constant column
    # The collar of a prismatic joint decides which link's body vector grows by q_k u_0k.
    for j in range(n):
        for r in range(3):
            c_eff[j, r] = c0[j, r]
            d_eff[j, r] = d0[j, r]
    for j in range(n):
        if prismatic[j]:
            if distal[j]:
                if j > 0:
                    for r in range(3):
                        # (G_k p_k)* = d_0k + q_k u_0k, collar on link k+1   (eq 20)
                        d_eff[j - 1, r] = d0[j - 1, r] + q[j] * axes[j, r]
            else:
                for r in range(3):
                    # (p_k G_k+1)* = c_0,k+1 + q_k u_0k, collar on link k   (eq 21)
                    c_eff[j, r] = c0[j, r] + q[j] * axes[j, r]

    # The hand wrench is carried outward into the hand's own axes, one joint rotation at a
    # time, as every other star vector is.
    fx = wrench[0]
    fy = wrench[1]
    fz = wrench[2]
    mx = wrench[3]
    my = wrench[4]
    mz = wrench[5]

    # ---- outward recursion, base to hand (eqs 40-44) ------------------------------------------
    for j in range(n):
        ux = axes[j, 0]
        uy = axes[j, 1]
        uz = axes[j, 2]
        # a*_p: acceleration of the centre of joint j+1 as a point of the previous link
        if j == 0:
            # the base is fixed; it accelerates by -g so that gravity acts on every link
            if want_h:
                a_p[0, K] = -g[0]
                a_p[1, K] = -g[1]
                a_p[2, K] = -g[2]
            wpx = 0.0
            wpy = 0.0
            wpz = 0.0
        else:
            dx = d_eff[j - 1, 0]
            dy = d_eff[j - 1, 1]
            dz = d_eff[j - 1, 2]
            if want_H:
                for i in range(j):
                    # a*_pk = a*_Gk + alpha*_k x (G_k p_k)*   (eq 42, qdd_i column)
                    ex, ey, ez = cross(alpha[j - 1, 0, i], alpha[j - 1, 1, i],
                                       alpha[j - 1, 2, i], dx, dy, dz)
                    a_p[0, i] = a_G[j - 1, 0, i] + ex
                    a_p[1, i] = a_G[j - 1, 1, i] + ey
                    a_p[2, i] = a_G[j - 1, 2, i] + ez
            wpx = omega[j - 1, 0]
            wpy = omega[j - 1, 1]
            wpz = omega[j - 1, 2]
            if want_h:
                # a*_pk = a*_Gk + omega*_k x (omega*_k x (G_k p_k)*) + alpha*_k x (G_k p_k)*
                #   (eq 42, constant column)
                ex, ey, ez = cross(wpx, wpy, wpz, dx, dy, dz)
                ex, ey, ez = cross(wpx, wpy, wpz, ex, ey, ez)
                sx, sy, sz = cross(alpha[j - 1, 0, K], alpha[j - 1, 1, K],
                                   alpha[j - 1, 2, K], dx, dy, dz)
                a_p[0, K] = a_G[j - 1, 0, K] + ex + sx
                a_p[1, K] = a_G[j - 1, 1, K] + ey + sy
                a_p[2, K] = a_G[j - 1, 2, K] + ez + sz

        cx = c_eff[j, 0]
        cy = c_eff[j, 1]
        cz = c_eff[j, 2]
        if prismatic[j]:
            # theta_k = 0: R(theta_k, u_0k) = I, no rotation, no trigonometry
            if want_H:
                for i in range(j):
                    # alpha*_{k+1} = alpha*_k   (eq 41, qdd_i column)
                    alpha[j, 0, i] = alpha[j - 1, 0, i]
                    alpha[j, 1, i] = alpha[j - 1, 1, i]
                    alpha[j, 2, i] = alpha[j - 1, 2, i]
                    # a*_G,k+1 = a*_p,k+1 + alpha*_{k+1} x (p_k G_k+1)*, a*_p,k+1 = a*_pk
                    #   (eqs 43, 44, qdd_i column)
                    ex, ey, ez = cross(alpha[j, 0, i], alpha[j, 1, i], alpha[j, 2, i],
                                       cx, cy, cz)
                    a_G[j, 0, i] = a_p[0, i] + ex
                    a_G[j, 1, i] = a_p[1, i] + ey
                    a_G[j, 2, i] = a_p[2, i] + ez
                # alpha*_{k+1} does not depend on qdd_k; a*_G,k+1 gains qdd_k u_0k  (eqs 41, 43)
                alpha[j, 0, j] = 0.0
                alpha[j, 1, j] = 0.0
                alpha[j, 2, j] = 0.0
                a_G[j, 0, j] = ux
                a_G[j, 1, j] = uy
                a_G[j, 2, j] = uz
            if want_h:
                # omega*_{k+1} = omega*_k   (eq 40)
                omega[j, 0] = wpx
                omega[j, 1] = wpy
                omega[j, 2] = wpz
                # alpha*_{k+1} = alpha*_k   (eq 41, constant column)
                if j == 0:
                    alpha[j, 0, K] = 0.0
                    alpha[j, 1, K] = 0.0
                    alpha[j, 2, K] = 0.0
                else:
                    alpha[j, 0, K] = alpha[j - 1, 0, K]
                    alpha[j, 1, K] = alpha[j - 1, 1, K]
                    alpha[j, 2, K] = alpha[j - 1, 2, K]
                # a*_p,k+1 = a*_pk + 2 qd_k omega*_k x u_0k   (eq 43, constant column)
                ex, ey, ez = cross(wpx, wpy, wpz, ux, uy, uz)
                two_qd = 2.0 * qd[j]
                px = a_p[0, K] + two_qd * ex
                py = a_p[1, K] + two_qd * ey
                pz = a_p[2, K] + two_qd * ez
                # a*_G,k+1 = a*_p,k+1 + omega*_{k+1} x (omega*_{k+1} x (p_k G_k+1)*)
                #            + alpha*_{k+1} x (p_k G_k+1)*   (eq 44, constant column)
                ex, ey, ez = cross(wpx, wpy, wpz, cx, cy, cz)
                ex, ey, ez = cross(wpx, wpy, wpz, ex, ey, ez)
                sx, sy, sz = cross(alpha[j, 0, K], alpha[j, 1, K], alpha[j, 2, K],
                                   cx, cy, cz)
                a_G[j, 0, K] = px + ex + sx
                a_G[j, 1, K] = py + ey + sy
                a_G[j, 2, K] = pz + ez + sz
        else:
            st = math.sin(q[j])
            ct = math.cos(q[j])
            # R(theta_k, u_0k)   (eq 1b)
            R = rotation(st, ct, ux, uy, uz)
            for r in range(9):
                R_joint[j, r] = R[r]
            if want_H:
                for i in range(j):
                    # alpha*_{k+1} = R^T(theta_k, u_0k) alpha*_k   (eq 41, qdd_i column)
                    ax, ay, az = rotate_t(R, alpha[j - 1, 0, i], alpha[j - 1, 1, i],
                                          alpha[j - 1, 2, i])
                    alpha[j, 0, i] = ax
                    alpha[j, 1, i] = ay
                    alpha[j, 2, i] = az
                    # a*_p,k+1 = R^T(theta_k, u_0k) a*_pk   (eq 43, qdd_i column)
                    px, py, pz = rotate_t(R, a_p[0, i], a_p[1, i], a_p[2, i])
                    # a*_G,k+1 = a*_p,k+1 + alpha*_{k+1} x (p_k G_k+1)*   (eq 44, qdd_i column)
                    ex, ey, ez = cross(ax, ay, az, cx, cy, cz)
                    a_G[j, 0, i] = px + ex
                    a_G[j, 1, i] = py + ey
                    a_G[j, 2, i] = pz + ez
                # alpha*_{k+1} gains qdd_k R^T u_0k = qdd_k u_0k  (eq 41, qdd_k column)
                alpha[j, 0, j] = ux
                alpha[j, 1, j] = uy
                alpha[j, 2, j] = uz
                # a*_G,k+1 gains qdd_k u_0k x (p_k G_k+1)*   (eq 44, qdd_k column)
                ex, ey, ez = cross(ux, uy, uz, cx, cy, cz)
                a_G[j, 0, j] = ex
                a_G[j, 1, j] = ey
                a_G[j, 2, j] = ez
            if want_h:
                qdj = qd[j]
                if j == 0:
                    # omega*_2 = R^T(theta_1, u_01) qd_1 u_01 = qd_1 u_01   (eq 40, base at rest)
                    wx = qdj * ux
                    wy = qdj * uy
                    wz = qdj * uz
                    # alpha*_2 = qdd_1 u_01: no constant term   (eq 41, base at rest)
                    ax = 0.0
                    ay = 0.0
                    az = 0.0
                else:
                    # omega*_{k+1} = R^T(theta_k, u_0k) (omega*_k + qd_k u_0k)   (eq 40)
                    wx, wy, wz = rotate_t(R, wpx + qdj * ux, wpy + qdj * uy, wpz + qdj * uz)
                    # alpha*_{k+1} = R^T(theta_k, u_0k) (alpha*_k + qd_k omega*_k x u_0k)
                    #   (eq 41, constant column)
                    ex, ey, ez = cross(wpx, wpy, wpz, ux, uy, uz)
                    ax, ay, az = rotate_t(R, alpha[j - 1, 0, K] + qdj * ex,
                                          alpha[j - 1, 1, K] + qdj * ey,
                                          alpha[j - 1, 2, K] + qdj * ez)
                omega[j, 0] = wx
                omega[j, 1] = wy
                omega[j, 2] = wz
                alpha[j, 0, K] = ax
                alpha[j, 1, K] = ay
                alpha[j, 2, K] = az
                # a*_p,k+1 = R^T(theta_k, u_0k) a*_pk   (eq 43, constant column)
                px, py, pz = rotate_t(R, a_p[0, K], a_p[1, K], a_p[2, K])
                # a*_G,k+1 = a*_p,k+1 + omega*_{k+1} x (omega*_{k+1} x (p_k G_k+1)*)
                #            + alpha*_{k+1} x (p_k G_k+1)*   (eq 44, constant column)
                ex, ey, ez = cross(wx, wy, wz, cx, cy, cz)
                ex, ey, ez = cross(wx, wy, wz, ex, ey, ez)
                sx, sy, sz = cross(ax, ay, az, cx, cy, cz)
                a_G[j, 0, K] = px + ex + sx
                a_G[j, 1, K] = py + ey + sy
                a_G[j, 2, K] = pz + ez + sz
                if has_wrench:
                    # the hand wrench in link k+1's axes: R^T(theta_k, u_0k) (.)
                    fx, fy, fz = rotate_t(R, fx, fy, fz)
                    mx, my, mz = rotate_t(R, mx, my, mz)

    # ---- inward recursion, hand to base (eqs 25-29) ------------------------------------------
    for j in range(n - 1, -1, -1):
        m = mass[j]
        I00 = inertia[j, 0]
        I11 = inertia[j, 1]
        I22 = inertia[j, 2]
        I01 = inertia[j, 3]
        I02 = inertia[j, 4]
        I12 = inertia[j, 5]
        ux = axes[j, 0]
        uy = axes[j, 1]
        uz = axes[j, 2]
        cx = c_eff[j, 0]
        cy = c_eff[j, 1]
        cz = c_eff[j, 2]
        # (p_k p_k+1)* = (p_k G_k+1)* + (G_k+1 p_k+1)*
        bx = cx + d_eff[j, 0]
        by = cy + d_eff[j, 1]
        bz = cz + d_eff[j, 2]
        last = j == n - 1
        revolute = not prismatic[j]
        if want_H:
            # columns qdd_0..qdd_j only: the lower triangle of H   (observation 2)
            for i in range(j + 1):
                ax = alpha[j, 0, i]
                ay = alpha[j, 1, i]
                az = alpha[j, 2, i]
                # W*_k + F*_k = -m_k a*_Gk   (eq 25, qdd_i column: F*_k alone, the weight
                #   comes with the base's -g in the constant column)
                Fx = -m * a_G[j, 0, i]
                Fy = -m * a_G[j, 1, i]
                Fz = -m * a_G[j, 2, i]
                # M*_k = -[I_0k] alpha*_k   (eq 26, qdd_i column)
                Mx = -(I00 * ax + I01 * ay + I02 * az)
                My = -(I01 * ax + I11 * ay + I12 * az)
                Mz = -(I02 * ax + I12 * ay + I22 * az)
                if last:
                    # N*_{k-1} = -(W*_k + F*_k)   (eq 27; the hand load has no qdd terms)
                    nx = -Fx
                    ny = -Fy
                    nz = -Fz
                    # T*_{k-1} = -M*_k - (p_{k-1} G_k)* x (W*_k + F*_k)   (eq 28)
                    ex, ey, ez = cross(cx, cy, cz, Fx, Fy, Fz)
                    tx = -Mx - ex
                    ty = -My - ey
                    tz = -Mz - ez
                else:
                    # N*_{k-1} = N*_k - (W*_k + F*_k)   (eq 27, before the rotation)
                    nx = N[0, i] - Fx
                    ny = N[1, i] - Fy
                    nz = N[2, i] - Fz
                    # T*_{k-1} = T*_k - M*_k + (p_{k-1} p_k)* x N*_k
                    #            - (p_{k-1} G_k)* x (W*_k + F*_k)   (eq 28, before the rotation)
                    ex, ey, ez = cross(bx, by, bz, N[0, i], N[1, i], N[2, i])
                    sx, sy, sz = cross(cx, cy, cz, Fx, Fy, Fz)
                    tx = T[0, i] - Mx + ex - sx
                    ty = T[1, i] - My + ey - sy
                    tz = T[2, i] - Mz + ez - sz
                # H_ji = f_{k-1} = T*_{k-1} . u_0,k-1  or  N*_{k-1} . u_0,k-1   (eq 29)
                if revolute:
                    H[j, i] = dot(tx, ty, tz, ux, uy, uz)
                else:
                    H[j, i] = dot(nx, ny, nz, ux, uy, uz)
                if i < j:
                    if revolute:
                        # into the previous link's axes: R(theta_{k-1}, u_0,k-1) (.)  (eqs 27, 28)
                        Rj = R_joint[j]
                        nx, ny, nz = rotate(Rj, nx, ny, nz)
                        tx, ty, tz = rotate(Rj, tx, ty, tz)
                    N[0, i] = nx
                    N[1, i] = ny
                    N[2, i] = nz
                    T[0, i] = tx
                    T[1, i] = ty
                    T[2, i] = tz
        if want_h:
            wx = omega[j, 0]
            wy = omega[j, 1]
            wz = omega[j, 2]
            ax = alpha[j, 0, K]
            ay = alpha[j, 1, K]
            az = alpha[j, 2, K]
            # W*_k + F*_k = -m_k a*_Gk   (eq 25, constant column; a*_Gk includes the -g)
            Fx = -m * a_G[j, 0, K]
            Fy = -m * a_G[j, 1, K]
            Fz = -m * a_G[j, 2, K]
            # M*_k = -omega*_k x ([I_0k] omega*_k) - [I_0k] alpha*_k   (eq 26, constant column)
            Lx = I00 * wx + I01 * wy + I02 * wz
            Ly = I01 * wx + I11 * wy + I12 * wz
            Lz = I02 * wx + I12 * wy + I22 * wz
            ex, ey, ez = cross(wx, wy, wz, Lx, Ly, Lz)
            Mx = -ex - (I00 * ax + I01 * ay + I02 * az)
            My = -ey - (I01 * ax + I11 * ay + I12 * az)
            Mz = -ez - (I02 * ax + I12 * ay + I22 * az)
            if last:
                # what the hand passes on at h: N*_n+1 = -force, T*_n+1 = -moment of the
                # wrench applied to it
                if has_wrench:
                    Nx = -fx
                    Ny = -fy
                    Nz = -fz
                    Tx = -mx
                    Ty = -my
                    Tz = -mz
                else:
                    Nx = 0.0
                    Ny = 0.0
                    Nz = 0.0
                    Tx = 0.0
                    Ty = 0.0
                    Tz = 0.0
            else:
                Nx = N[0, K]
                Ny = N[1, K]
                Nz = N[2, K]
                Tx = T[0, K]
                Ty = T[1, K]
                Tz = T[2, K]
            # N*_{k-1} = N*_k - (W*_k + F*_k)   (eq 27, constant column, before the rotation)
            nx = Nx - Fx
            ny = Ny - Fy
            nz = Nz - Fz
            # T*_{k-1} = T*_k - M*_k + (p_{k-1} p_k)* x N*_k - (p_{k-1} G_k)* x (W*_k + F*_k)
            #   (eq 28, constant column, before the rotation)
            sx, sy, sz = cross(cx, cy, cz, Fx, Fy, Fz)
            if last and not has_wrench:
                tx = -Mx - sx
                ty = -My - sy
                tz = -Mz - sz
            else:
                ex, ey, ez = cross(bx, by, bz, Nx, Ny, Nz)
                tx = Tx - Mx + ex - sx
                ty = Ty - My + ey - sy
                tz = Tz - Mz + ez - sz
            # (C + g)_k = T*_{k-1} . u_0,k-1  or  N*_{k-1} . u_0,k-1   (eq 29)
            if revolute:
                h[j] = dot(tx, ty, tz, ux, uy, uz)
            else:
                h[j] = dot(nx, ny, nz, ux, uy, uz)
            if j > 0:
                if revolute:
                    # into the previous link's axes: R(theta_{k-1}, u_0,k-1) (.)  (eqs 27, 28)
                    Rj = R_joint[j]
                    nx, ny, nz = rotate(Rj, nx, ny, nz)
                    tx, ty, tz = rotate(Rj, tx, ty, tz)
                N[0, K] = nx
                N[1, K] = ny
                N[2, K] = nz
                T[0, K] = tx
                T[1, K] = ty
                T[2, K] = tz


@kernel
def _ldlt_factor(H, v):
    """H = L D L^T in place: L (unit diagonal) below the diagonal of ``H``, D on it.

    Only the lower triangle of ``H`` is read. ``v`` is a work vector of size n. Returns -1, or
    the first joint whose pivot D_k is not positive (relative to H_kk), i.e. H is not
    positive definite.
    """
    n = H.shape[0]
    for j in range(n):
        for k in range(j):
            # v_k = L_jk D_k
            v[k] = H[j, k] * H[k, k]
        # D_j = H_jj - sum_k L_jk D_k L_jk
        dj = H[j, j]
        for k in range(j):
            dj = dj - H[j, k] * v[k]
        if not dj > _PIVOT_RTOL * H[j, j]:
            return j
        H[j, j] = dj
        inv = 1.0 / dj
        for i in range(j + 1, n):
            # L_ij = (H_ij - sum_k L_ik D_k L_jk) / D_j
            s = H[i, j]
            for k in range(j):
                s = s - H[i, k] * v[k]
            H[i, j] = s * inv
    return -1


@kernel
def _ldlt_substitute(H, rhs, x):
    """Solve L D L^T x = rhs with the factors :func:`_ldlt_factor` left in ``H``."""
    n = H.shape[0]
    for i in range(n):
        # L y = rhs (forward substitution)
        s = rhs[i]
        for k in range(i):
            s = s - H[i, k] * x[k]
        x[i] = s
    for i in range(n):
        # D z = y
        x[i] = x[i] / H[i, i]
    for i in range(n - 1, -1, -1):
        # L^T x = z (back substitution)
        s = x[i]
        for k in range(i + 1, n):
            s = s - H[k, i] * x[k]
        x[i] = s


@kernel
def _ldlt_solve(H, rhs, x, v):
    """Solve H x = rhs by H = L D L^T (the lower triangle of ``H`` is overwritten).

    ``v`` is a work vector of size n. Returns -1, or the first joint whose pivot is not
    positive (see :func:`_ldlt_factor`).
    """
    failed = _ldlt_factor(H, v)
    if failed < 0:
        _ldlt_substitute(H, rhs, x)
    return failed


@kernel
def _mass_matrix_and_bias_batch(axes, c0, d0, mass, inertia, prismatic, distal,
                                q, qd, g, wrench, want_H, want_h, H, h, start, stop):
    """H (full, mirrored) and/or C + g for the states start..stop-1 of a flattened batch.

    ``g`` and ``wrench`` have one row per state or a single row for all; ``wrench`` may have
    none (no hand load). Unused outputs may have a zero-length first axis.
    """
    n = axes.shape[0]
    work = _work_arrays(n)
    H_state = np.zeros((n, n))
    h_state = np.zeros(n)
    no_wrench = np.zeros((1, 6))
    has_wrench = wrench.shape[0] > 0
    loads = wrench if has_wrench else no_wrench
    for s in range(start, stop):
        qds = qd[s] if want_h else q[s]
        Hs = H[s] if want_H else H_state
        hs = h[s] if want_h else h_state
        _equations_of_motion(axes, c0, d0, mass, inertia, prismatic, distal,
                             q[s], qds, row(g, s), row(loads, s), has_wrench, want_H, want_h,
                             Hs, hs, work)
        if want_H:
            for i in range(n):
                for k in range(i):
                    Hs[k, i] = Hs[i, k]


@kernel
def _forward_dynamics_batch(axes, c0, d0, mass, inertia, prismatic, distal,
                            q, qd, tau, g, wrench, qdd, start, stop):
    """qdd = H^-1 (tau - C - g) for the states start..stop-1 (eq 39 by LDL^T).

    Returns -1, or the index of the first state whose H is not positive definite.
    """
    n = axes.shape[0]
    work = _work_arrays(n)
    H = np.zeros((n, n))
    h = np.zeros(n)
    rhs = np.zeros(n)
    v = np.zeros(n)
    no_wrench = np.zeros((1, 6))
    has_wrench = wrench.shape[0] > 0
    loads = wrench if has_wrench else no_wrench
    for s in range(start, stop):
        _equations_of_motion(axes, c0, d0, mass, inertia, prismatic, distal,
                             q[s], qd[s], row(g, s), row(loads, s), has_wrench, True, True,
                             H, h, work)
        for i in range(n):
            # H qdd = f - (C + g)   (eq 39)
            rhs[i] = tau[s, i] - h[i]
        if _ldlt_solve(H, rhs, qdd[s], v) >= 0:
            return s
    return -1


@kernel
def _forward_dynamics_one(floats, flags, q, qd, tau, qdd, articulated):
    """:func:`forward_dynamics` of one state ``(n,)`` with the arm's gravity and no hand load,
    by the articulated-body recursion or the paper's method.

    Returns False, with nothing promised about ``qdd``, when an input or the result is not
    finite or H is not positive definite: the caller then takes the checked path, which says
    what is wrong.
    """
    n = q.shape[0]
    if not inputs_in_range(q, qd, tau, floats):
        return False
    u, c, d, b, mass, inertia, prismatic, distal, proximal, gravity = unpack(floats, flags, n)
    Q = q.reshape((1, n))
    QD = qd.reshape((1, n))
    TAU = tau.reshape((1, n))
    QDD = qdd.reshape((1, n))
    if articulated:
        failed = _articulated_batch(u, c, b, mass, inertia, prismatic, gravity_row(gravity, -1.0),
                                    Q, QD, TAU, np.empty((0, 6)), QDD, 0, 1)
    else:
        failed = _forward_dynamics_batch(u, c, d, mass, inertia, prismatic, distal, Q, QD, TAU,
                                         gravity_row(gravity, 1.0), np.empty((0, 6)), QDD, 0, 1)
    return failed < 0 and all_finite(qdd)


# -- calls ----------------------------------------------------------------------------------------


def _arm(arm: Arm) -> tuple:
    """The arm's arrays in the order the kernels take them."""
    m = model_arrays(arm)
    return m.u, m.c, m.d, m.mass, m.inertia, m.prismatic, m.distal


def _not_positive_definite(arm: Arm, q: np.ndarray, index: int, batch) -> StateError:
    where = f" (state {np.unravel_index(index, batch)})" if batch else ""
    return StateError(
        f"{arm.source}: the mass matrix H is not positive definite at q = "
        f"{np.round(q[index], 12).tolist()}{where}; every link needs mass and an inertia "
        "that make the chain's motion cost energy (a massless end of the chain cannot be "
        "accelerated by eq 39)"
    )


# -- public functions ------------------------------------------------------------------------------


def mass_matrix_and_bias(
    arm: Arm,
    q: np.ndarray,
    qd: np.ndarray,
    *,
    gravity: np.ndarray | None = None,
    hand_wrench: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The mass matrix H and the vector C + g of eq 39, computed together.

    One outward pass (eqs 40-44) carries alpha*, a*_p and a*_G as 3 x (n+1) arrays (the qdd
    coefficients and a constant column); one inward pass (eqs 25-29) gives the rows of
    [H | C + g]. Only the lower triangle of H is formed and the null columns are skipped
    (section 4, observations 1 and 2); the upper triangle is a mirror.

    Args:
        arm: the arm.
        q: joint values, shape ``(..., n)`` (rad or length).
        qd: joint rates, shape ``(..., n)``.
        gravity: acceleration of gravity, base axes, ``(..., 3)``; default ``arm.gravity``.
        hand_wrench: (force, moment) applied *to* the hand at the hand point h by the
            environment, base axes, ``(..., 6)``; default none.

    Returns:
        ``(H, h)``: H of shape ``(..., n, n)``, symmetric, and h = C + g of shape ``(..., n)``,
        such that ``H @ qdd + h`` is the inverse dynamics with that wrench.

    Raises:
        StateError: wrong shapes, NaN or inf, naming the argument.

    References:
        Kazerounian and Gupta, eqs 39-44 and 25-29.

    >>> import zrp
    >>> arm = zrp.examples.puma_type()
    >>> H, h = zrp.mass_matrix_and_bias(arm, [0.0] * 6, [0.0] * 6)
    >>> H.shape, bool(abs(H - H.T).max() == 0.0)
    ((6, 6), True)
    """
    if type(arm) is Robot:
        return (trees.mass_matrix(arm, q),
                trees.bias_forces(arm, q, qd, gravity=gravity, hand_wrench=hand_wrench))
    q = joint_array(arm, q, "q")
    qd = joint_array(arm, qd, "qd")
    batch, (qf, qdf), g, w = dynamics_arguments(arm, [q, qd], gravity, hand_wrench)
    count = qf.shape[0]
    n = arm.n
    H = np.empty((count, n, n))
    h = np.empty((count, n))
    run_batch(_mass_matrix_and_bias_batch, (*_arm(arm), qf, qdf, g, w, True, True, H, h), count)
    return H.reshape(batch + (n, n)), h.reshape(batch + (n,))


def mass_matrix(arm: Arm, q: np.ndarray) -> np.ndarray:
    """The joint-space mass (inertia) matrix H(q) of eq 39.

    The composite-rigid-body recursion (:mod:`zrp.articulated`): the composite inertias in the
    star quantities, carried from the hand to the base with one rotation R(q_k, u_0k) per
    revolute joint, and each entry H_jk one 6-D dot product in base axes (R_k of eq 3); O(n^2).
    It equals the qdd columns of the paper's recursion (:func:`mass_matrix_and_bias`) to
    round-off, at a fraction of their cost for long chains.

    Args:
        arm: the arm.
        q: joint values, shape ``(..., n)``.

    Returns:
        H, shape ``(..., n, n)``, symmetric (positive definite when every link has mass
        and inertia).

    Raises:
        StateError: wrong shape, NaN or inf in ``q``.

    References:
        Kazerounian and Gupta, eq 39 (H), eqs 1b, 3, 17, 20, 21 (the star quantities);
        Featherstone, Rigid Body Dynamics Algorithms, section 6.2 (the recursion).

    >>> import zrp
    >>> H = zrp.mass_matrix(zrp.examples.puma_type(), [0.0] * 6)
    >>> round(float(H[5, 5]), 6)  # the wrist's own inertia about its axis, lb-in-s^2
    0.01
    """
    if type(arm) is Robot:
        return trees.mass_matrix(arm, q)
    q = joint_array(arm, q, "q")
    batch, (qf,), _, _ = dynamics_arguments(arm, [q])
    count = qf.shape[0]
    n = arm.n
    H = np.empty((count, n, n))
    m = model_arrays(arm)
    run_batch(_composite_rigid_body_batch,
              (m.u, m.c, m.b, m.mass, m.inertia, m.prismatic, qf, H), count)
    return H.reshape(batch + (n, n))


def bias_forces(
    arm: Arm,
    q: np.ndarray,
    qd: np.ndarray,
    *,
    gravity: np.ndarray | None = None,
    hand_wrench: np.ndarray | None = None,
) -> np.ndarray:
    """C(q, qd) + g(q) of eq 39: the joint forces that give qdd = 0.

    The constant column of the recursion of :func:`mass_matrix_and_bias` alone: the
    centrifugal and Coriolis terms, gravity, and the end-effector loading.

    Args:
        arm: the arm.
        q, qd: joint values and rates, shape ``(..., n)``.
        gravity: acceleration of gravity, base axes, ``(..., 3)``; default ``arm.gravity``.
        hand_wrench: (force, moment) applied to the hand at h, base axes, ``(..., 6)``.

    Returns:
        C + g, shape ``(..., n)`` (force*length for revolute joints, force for prismatic).

    Raises:
        StateError: wrong shapes, NaN or inf, naming the argument.

    >>> import zrp
    >>> h = zrp.bias_forces(zrp.examples.puma_type(), [0.0] * 6, [0.0] * 6)
    >>> round(float(h[0]), 9)  # no gravity torque about the vertical waist axis
    0.0
    """
    if type(arm) is Robot:
        return trees.bias_forces(arm, q, qd, gravity=gravity, hand_wrench=hand_wrench)
    q = joint_array(arm, q, "q")
    qd = joint_array(arm, qd, "qd")
    batch, (qf, qdf), g, w = dynamics_arguments(arm, [q, qd], gravity, hand_wrench)
    count = qf.shape[0]
    n = arm.n
    h = np.empty((count, n))
    run_batch(_mass_matrix_and_bias_batch,
              (*_arm(arm), qf, qdf, g, w, False, True, np.empty((0, n, n)), h), count)
    return h.reshape(batch + (n,))


def forward_dynamics(
    arm: Arm,
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    *,
    gravity: np.ndarray | None = None,
    hand_wrench: np.ndarray | None = None,
    method: str = "auto",
) -> np.ndarray:
    """Joint accelerations qdd from H(q) qdd + C + g = tau  (eq 39).

    ``method="paper"`` is the paper's: H and C + g come from :func:`mass_matrix_and_bias`'s
    recursion and the system is solved by an LDL^T decomposition of H (a triangular
    decomposition, section 4 observation 3) in compiled code, state by state, without forming
    an inverse; O(n^3). ``method="articulated"`` is Featherstone's articulated-body recursion
    in the same star quantities (:mod:`zrp.articulated`), O(n). ``"auto"`` (the default)
    takes the faster of the two for the arm's number of joints (see ``ARTICULATED_FROM``).

    Args:
        arm: the arm.
        q, qd: joint values and rates, shape ``(..., n)``.
        tau: actuator forces or torques f, shape ``(..., n)``.
        gravity: acceleration of gravity, base axes, ``(..., 3)``; default ``arm.gravity``.
        hand_wrench: (force, moment) applied to the hand at h, base axes, ``(..., 6)``.
        method: ``"auto"``, ``"paper"`` or ``"articulated"`` (above); the methods agree to
            round-off. (``"crb"``, the former name of ``"paper"``, is accepted with a
            DeprecationWarning.)

    Returns:
        qdd, shape ``(..., n)``.

    Raises:
        StateError: wrong shapes, NaN or inf (naming the argument), an unknown method, or H
            not positive definite (e.g. a chain that ends in massless links).

    Single states: when q, qd and tau are each a C-contiguous float64 array of shape ``(n,)``
    and gravity and hand_wrench are left out, one compiled call checks and computes them
    (a few microseconds for 6 joints); any other input takes the general path, and bad values
    give the same errors either way.

    >>> import numpy as np, zrp
    >>> arm = zrp.examples.puma_type()
    >>> q = np.zeros(6)
    >>> h = zrp.bias_forces(arm, q, q)
    >>> bool(np.abs(zrp.forward_dynamics(arm, q, q, h)).max() < 1e-12)  # static equilibrium
    True
    """
    if type(arm) is Robot:
        return trees.forward_dynamics(arm, q, qd, tau, gravity=gravity, hand_wrench=hand_wrench,
                                      method=method)
    method = _forward_method(arm, method)
    floats, flags, n = packed_model(arm)
    if gravity is None and hand_wrench is None and are_states(q, qd, tau):
        qdd = np.empty(n)
        if _forward_dynamics_one(floats, flags, q, qd, tau, qdd, method == "articulated"):
            return qdd
    q = joint_array(arm, q, "q")
    qd = joint_array(arm, qd, "qd")
    tau = joint_array(arm, tau, "tau")
    batch, (qf, qdf, tauf), g, w = dynamics_arguments(arm, [q, qd, tau], gravity, hand_wrench)
    return forward_dynamics_rows(arm, qf, qdf, tauf, g, w, batch,
                                 method).reshape(batch + (arm.n,))


def _forward_method(arm: Arm, method: str) -> str:
    """"paper" or "articulated" for ``method`` on ``arm``, or a StateError; a former name
    (:data:`_DEPRECATED_METHODS`) with a DeprecationWarning."""
    if method in _DEPRECATED_METHODS:
        new = _DEPRECATED_METHODS[method]
        warnings.warn(f"forward_dynamics(..., method={method!r}) is deprecated; use "
                      f"method={new!r} (the paper's H and C + g, eqs 39-44, and LDL^T)",
                      DeprecationWarning, stacklevel=3)
        return new
    if method == "auto":
        return "articulated" if arm.n >= ARTICULATED_FROM else "paper"
    if method not in FORWARD_METHODS:
        raise StateError(f"method must be one of {', '.join(FORWARD_METHODS)}; got {method!r}")
    return method


def forward_dynamics_rows(arm: Arm, q: np.ndarray, qd: np.ndarray, tau: np.ndarray,
                          g: np.ndarray, wrench: np.ndarray, batch: tuple[int, ...] = (),
                          method: str = "auto") -> np.ndarray:
    """:func:`forward_dynamics` on arguments already checked and flattened (no checks).

    For loops that call the dynamics many times on arrays they made themselves, such as the
    integrators of :mod:`zrp.simulate`.

    Args:
        arm: the arm.
        q, qd, tau: ``(N, n)``, C-contiguous, writable, finite.
        g: gravity rows, ``(1, 3)`` or ``(N, 3)``.
        wrench: hand wrench rows, ``(1, 6)`` or ``(N, 6)``, or ``(0, 6)`` for none.
        batch: the batch shape the N rows come from (for the error message).
        method: as for :func:`forward_dynamics`.

    Returns:
        qdd, ``(N, n)``.

    Raises:
        StateError: H not positive definite, or an unknown method.
    """
    qdd = np.empty(q.shape)
    if _forward_method(arm, method) == "articulated":
        m = model_arrays(arm)
        failed = run_batch(_articulated_batch,
                           (m.u, m.c, m.b, m.mass, m.inertia, m.prismatic, -g, q, qd, tau,
                            wrench, qdd), q.shape[0])
    else:
        failed = run_batch(_forward_dynamics_batch, (*_arm(arm), q, qd, tau, g, wrench, qdd),
                           q.shape[0])
    if failed >= 0:
        raise _not_positive_definite(arm, q, failed, batch)
    return qdd
