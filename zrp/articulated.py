"""Spatial-inertia recursions in the star form: O(n) forward dynamics, O(n^2) mass matrix.

The paper solves eq 39 by forming H and C + g and decomposing H (section 4), which costs
O(n^3) and is kept as the reference (:func:`zrp.forward_dynamics` with ``method="crb"``).
This module computes the same joint accelerations by Featherstone's articulated-body
algorithm (R. Featherstone, *Rigid Body Dynamics Algorithms*, Springer 2008, section 7.3,
Table 7.1; "ABA"), O(n), written in the paper's star quantities:

* every vector of link k+1 is in that link's own zero-position axes (the star vectors of
  eq 17), so the only data are u_0k, c_0,k+1, d_0,k+1 (b_0,k+1 = c + d) and I_0,k+1, and the
  only rotation is one R(q_k, u_0k) of eq 1b per revolute joint, built once from sin and cos
  and applied to every vector and inertia that crosses joint k. Prismatic joints (theta_k = 0)
  rotate nothing; the centre of joint k+1 lies q_k u_0k further along link k+1 (eqs 20, 21).
* a link's spatial inertia about its reference point is therefore a constant of the arm: no
  rotated inertia (eq 2e) and no product R_k (eq 3) is ever formed.
* gravity enters, as in the paper's recursions, as an acceleration -g of the base; the hand
  wrench (F_h, M_h) applied at h is carried outward into the hand's axes with one R^T per
  revolute joint, as in :mod:`zrp.inverse_dynamics`.

Spatial vectors (Featherstone's ordering, angular part first) of link k+1 are taken about the
centre of joint k as a point of link k+1, written O_k: motions (omega*, v*_O), forces
(moment about O_k, force). The joint's motion subspace is S = (u_0k, 0) for a revolute joint
(O_k is on its axis) and (0, u_0k) for a prismatic one; the collar of a prismatic joint does
not change the motion (only where its reaction moment is taken, :func:`zrp.joint_reactions`),
so both collars give the same qdd. Three passes per state:

1. base to hand: the link velocities, the velocity-product accelerations c_k = v_k x S_k qd_k,
   the bias forces p_k = v_k x* I_k v_k, and the articulated inertias start as I_k;
2. hand to base: U_k = I^A_k S_k, D_k = S_k^T U_k, u_k = f_k - S_k^T p^A_k; the articulated
   inertia I^a = I^A - U D^-1 U^T and bias force p^a = p^A + I^a c + U D^-1 u are carried to
   the parent (one rotation R(q_k, u_0k), one shift by the lever between the joint centres);
3. base to hand: a_k = X_k a_k-1 + c_k, qdd_k = D_k^-1 (u_k - U_k^T a_k), a_k += S_k qdd_k.

D_k > 0 for every k exactly when H is positive definite; a pivot that is not is reported as
for the reference method.

The mass matrix alone (:func:`zrp.mass_matrix`) comes from the composite-rigid-body recursion
(Featherstone, section 6.2) on the same constant link inertias, one pass from the hand to the
base: O(n) composite inertias in the star quantities and one 6-D dot product per entry of H
(:func:`_composite_rigid_body_batch`).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel, row
from .spatial import compose, cross, rotate, rotate_t, rotation

#: A pivot D_k below this fraction of the trace of the block of I^A_k it is taken from means
#: the articulated body cannot be accelerated along S_k (H is not positive definite).
PIVOT_RTOL = 1e-13
#: Tile size of the mirroring of H (rows x columns of 8-byte numbers)
_TILE = 16


@kernel
def _rotate_symmetric(R, a00, a11, a22, a01, a02, a12):
    """R A R^T for a symmetric A given by its six entries: 45m + 30a (T = A R^T, then the upper
    triangle of R T)."""
    t00 = a00 * R[0] + a01 * R[1] + a02 * R[2]
    t01 = a00 * R[3] + a01 * R[4] + a02 * R[5]
    t02 = a00 * R[6] + a01 * R[7] + a02 * R[8]
    t10 = a01 * R[0] + a11 * R[1] + a12 * R[2]
    t11 = a01 * R[3] + a11 * R[4] + a12 * R[5]
    t12 = a01 * R[6] + a11 * R[7] + a12 * R[8]
    t20 = a02 * R[0] + a12 * R[1] + a22 * R[2]
    t21 = a02 * R[3] + a12 * R[4] + a22 * R[5]
    t22 = a02 * R[6] + a12 * R[7] + a22 * R[8]
    return (R[0] * t00 + R[1] * t10 + R[2] * t20,
            R[3] * t01 + R[4] * t11 + R[5] * t21,
            R[6] * t02 + R[7] * t12 + R[8] * t22,
            R[0] * t01 + R[1] * t11 + R[2] * t21,
            R[0] * t02 + R[1] * t12 + R[2] * t22,
            R[3] * t02 + R[4] * t12 + R[5] * t22)


@kernel
def _rotate_general(R, b00, b01, b02, b10, b11, b12, b20, b21, b22):
    """R B R^T for a general B, row major: 54m + 36a."""
    t00 = b00 * R[0] + b01 * R[1] + b02 * R[2]
    t01 = b00 * R[3] + b01 * R[4] + b02 * R[5]
    t02 = b00 * R[6] + b01 * R[7] + b02 * R[8]
    t10 = b10 * R[0] + b11 * R[1] + b12 * R[2]
    t11 = b10 * R[3] + b11 * R[4] + b12 * R[5]
    t12 = b10 * R[6] + b11 * R[7] + b12 * R[8]
    t20 = b20 * R[0] + b21 * R[1] + b22 * R[2]
    t21 = b20 * R[3] + b21 * R[4] + b22 * R[5]
    t22 = b20 * R[6] + b21 * R[7] + b22 * R[8]
    return (R[0] * t00 + R[1] * t10 + R[2] * t20,
            R[0] * t01 + R[1] * t11 + R[2] * t21,
            R[0] * t02 + R[1] * t12 + R[2] * t22,
            R[3] * t00 + R[4] * t10 + R[5] * t20,
            R[3] * t01 + R[4] * t11 + R[5] * t21,
            R[3] * t02 + R[4] * t12 + R[5] * t22,
            R[6] * t00 + R[7] * t10 + R[8] * t20,
            R[6] * t01 + R[7] * t11 + R[8] * t21,
            R[6] * t02 + R[7] * t12 + R[8] * t22)


@kernel
def link_inertias(c, mass, inertia):
    """Each link's spatial inertia about O_k in its zero-position axes, a constant of the arm.

    With m = m_k+1, c = c_0,k+1 (O_k to the mass centre G_k+1) and I = I_0,k+1 (about G):
    [[I + m (|c|^2 1 - c c^T), m [c]], [m [c]^T, m 1]], stored as 10 numbers per link: the
    angular block (00, 11, 22, 01, 02, 12), the first moment m c, and m.
    """
    n = c.shape[0]
    out = np.empty((n, 10))
    for j in range(n):
        m = mass[j]
        cx = c[j, 0]
        cy = c[j, 1]
        cz = c[j, 2]
        hx = m * cx
        hy = m * cy
        hz = m * cz
        # I + m (|c|^2 1 - c c^T)   (parallel axes)
        out[j, 0] = inertia[j, 0] + hy * cy + hz * cz
        out[j, 1] = inertia[j, 1] + hx * cx + hz * cz
        out[j, 2] = inertia[j, 2] + hx * cx + hy * cy
        out[j, 3] = inertia[j, 3] - hx * cy
        out[j, 4] = inertia[j, 4] - hx * cz
        out[j, 5] = inertia[j, 5] - hy * cz
        out[j, 6] = hx
        out[j, 7] = hy
        out[j, 8] = hz
        out[j, 9] = m
    return out


@kernel
def _articulated_batch(u, c, b, mass, inertia, prismatic, a_base, q, qd, tau, hand, qdd,
                       start, stop):
    """The articulated-body recursion (module docstring) for the states start..stop-1.

    Args:
        u, c, b, mass, inertia, prismatic: :class:`zrp._jit.ModelArrays` fields.
        a_base: -g, base axes, ``(N or 1, 3)``.
        q, qd, tau: the states, ``(N, n)``.
        hand: the wrench (F_h, M_h) applied to the hand at h, base axes, ``(N or 1, 6)``, or
            ``(0, 6)`` for none.
        qdd: out, ``(N, n)``.

    Returns:
        -1, or the first state at which a pivot D_k is not positive (H not positive definite).

    Work arrays (per joint row j): R (R(q_k, u_0k), row major), L (lever O_k-1 -> O_k in link
    k's axes), V (c_k), IA (I^A_k: angular block 6, coupling block row major 9, linear block
    6), P (p^A_k), UD (U_k / D_k), UU (u_k / D_k).
    """
    n = u.shape[0]
    rigid = link_inertias(c, mass, inertia)
    R = np.empty((n, 9))
    L = np.empty((n, 3))
    V = np.empty((n, 6))
    IA = np.empty((n, 21))
    P = np.empty((n, 6))
    UD = np.empty((n, 6))
    UU = np.empty(n)
    has_hand = hand.shape[0] > 0
    for i in range(start, stop):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        mx = 0.0
        my = 0.0
        mz = 0.0
        if has_hand:
            w = row(hand, i)
            fx = w[0]
            fy = w[1]
            fz = w[2]
            mx = w[3]
            my = w[4]
            mz = w[5]

        # ---- pass 1, base to hand: velocities, c_k, p_k, I^A_k = I_k ----
        wx = 0.0
        wy = 0.0
        wz = 0.0
        vx = 0.0
        vy = 0.0
        vz = 0.0
        for j in range(n):
            ux = u[j, 0]
            uy = u[j, 1]
            uz = u[j, 2]
            qdj = qd[i, j]
            if j > 0:
                # lever O_k-1 -> O_k in link k's axes: b_0k, q_k u_0k longer for a prismatic
                # joint (eqs 20, 21)
                lx = b[j - 1, 0]
                ly = b[j - 1, 1]
                lz = b[j - 1, 2]
                if prismatic[j]:
                    lx = lx + q[i, j] * ux
                    ly = ly + q[i, j] * uy
                    lz = lz + q[i, j] * uz
                L[j, 0] = lx
                L[j, 1] = ly
                L[j, 2] = lz
                # velocity of O_k as a point of link k
                ex, ey, ez = cross(wx, wy, wz, lx, ly, lz)
                vx = vx + ex
                vy = vy + ey
                vz = vz + ez
            if prismatic[j]:
                # omega*_k+1 = omega*_k (eq 40); v_O gains qd_k u_0k
                vx = vx + qdj * ux
                vy = vy + qdj * uy
                vz = vz + qdj * uz
                # c = v x (0, qd u) = (0, omega x u qd)
                ex, ey, ez = cross(wx, wy, wz, ux, uy, uz)
                V[j, 0] = 0.0
                V[j, 1] = 0.0
                V[j, 2] = 0.0
                V[j, 3] = qdj * ex
                V[j, 4] = qdj * ey
                V[j, 5] = qdj * ez
            else:
                # R(theta_k, u_0k)   (eq 1b)
                Rj = rotation(math.sin(q[i, j]), math.cos(q[i, j]), ux, uy, uz)
                for r in range(9):
                    R[j, r] = Rj[r]
                # omega*_k+1 = R^T omega*_k + qd_k u_0k   (eq 40); v* = R^T v
                wx, wy, wz = rotate_t(Rj, wx, wy, wz)
                vx, vy, vz = rotate_t(Rj, vx, vy, vz)
                if has_hand:
                    fx, fy, fz = rotate_t(Rj, fx, fy, fz)
                    mx, my, mz = rotate_t(Rj, mx, my, mz)
                # c = v x (qd u, 0) = (omega x u qd, v x u qd), before omega gains qd u
                ex, ey, ez = cross(wx, wy, wz, ux, uy, uz)
                sx, sy, sz = cross(vx, vy, vz, ux, uy, uz)
                V[j, 0] = qdj * ex
                V[j, 1] = qdj * ey
                V[j, 2] = qdj * ez
                V[j, 3] = qdj * sx
                V[j, 4] = qdj * sy
                V[j, 5] = qdj * sz
                wx = wx + qdj * ux
                wy = wy + qdj * uy
                wz = wz + qdj * uz
            # the link's inertia about O_k: angular block J, first moment h = m c, mass m
            J00 = rigid[j, 0]
            J11 = rigid[j, 1]
            J22 = rigid[j, 2]
            J01 = rigid[j, 3]
            J02 = rigid[j, 4]
            J12 = rigid[j, 5]
            hx = rigid[j, 6]
            hy = rigid[j, 7]
            hz = rigid[j, 8]
            m = rigid[j, 9]
            # momentum I v: linear m v + omega x h... = m v - h x omega; angular J w + h x v
            ex, ey, ez = cross(wx, wy, wz, hx, hy, hz)
            gx = m * vx + ex
            gy = m * vy + ey
            gz = m * vz + ez
            ex, ey, ez = cross(hx, hy, hz, vx, vy, vz)
            kx = J00 * wx + J01 * wy + J02 * wz + ex
            ky = J01 * wx + J11 * wy + J12 * wz + ey
            kz = J02 * wx + J12 * wy + J22 * wz + ez
            # p = v x* (I v) = (omega x k + v x g, omega x g)
            ex, ey, ez = cross(wx, wy, wz, kx, ky, kz)
            sx, sy, sz = cross(vx, vy, vz, gx, gy, gz)
            P[j, 0] = ex + sx
            P[j, 1] = ey + sy
            P[j, 2] = ez + sz
            ex, ey, ez = cross(wx, wy, wz, gx, gy, gz)
            P[j, 3] = ex
            P[j, 4] = ey
            P[j, 5] = ez
            IA[j, 0] = J00
            IA[j, 1] = J11
            IA[j, 2] = J22
            IA[j, 3] = J01
            IA[j, 4] = J02
            IA[j, 5] = J12
            # coupling block m [c] (moment from linear acceleration), row major
            IA[j, 6] = 0.0
            IA[j, 7] = -hz
            IA[j, 8] = hy
            IA[j, 9] = hz
            IA[j, 10] = 0.0
            IA[j, 11] = -hx
            IA[j, 12] = -hy
            IA[j, 13] = hx
            IA[j, 14] = 0.0
            IA[j, 15] = m
            IA[j, 16] = m
            IA[j, 17] = m
            IA[j, 18] = 0.0
            IA[j, 19] = 0.0
            IA[j, 20] = 0.0
        if has_hand:
            # the wrench applied at h = O_n + b_0,n+1 is a negative bias force about O_n
            ex, ey, ez = cross(b[n - 1, 0], b[n - 1, 1], b[n - 1, 2], fx, fy, fz)
            P[n - 1, 0] = P[n - 1, 0] - mx - ex
            P[n - 1, 1] = P[n - 1, 1] - my - ey
            P[n - 1, 2] = P[n - 1, 2] - mz - ez
            P[n - 1, 3] = P[n - 1, 3] - fx
            P[n - 1, 4] = P[n - 1, 4] - fy
            P[n - 1, 5] = P[n - 1, 5] - fz

        # ---- pass 2, hand to base: articulated inertias and bias forces ----
        for j in range(n - 1, -1, -1):
            ux = u[j, 0]
            uy = u[j, 1]
            uz = u[j, 2]
            A00 = IA[j, 0]
            A11 = IA[j, 1]
            A22 = IA[j, 2]
            A01 = IA[j, 3]
            A02 = IA[j, 4]
            A12 = IA[j, 5]
            B00 = IA[j, 6]
            B01 = IA[j, 7]
            B02 = IA[j, 8]
            B10 = IA[j, 9]
            B11 = IA[j, 10]
            B12 = IA[j, 11]
            B20 = IA[j, 12]
            B21 = IA[j, 13]
            B22 = IA[j, 14]
            C00 = IA[j, 15]
            C11 = IA[j, 16]
            C22 = IA[j, 17]
            C01 = IA[j, 18]
            C02 = IA[j, 19]
            C12 = IA[j, 20]
            p0 = P[j, 0]
            p1 = P[j, 1]
            p2 = P[j, 2]
            p3 = P[j, 3]
            p4 = P[j, 4]
            p5 = P[j, 5]
            if prismatic[j]:
                # U = I^A (0, u): (B u, C u)
                U0 = B00 * ux + B01 * uy + B02 * uz
                U1 = B10 * ux + B11 * uy + B12 * uz
                U2 = B20 * ux + B21 * uy + B22 * uz
                U3 = C00 * ux + C01 * uy + C02 * uz
                U4 = C01 * ux + C11 * uy + C12 * uz
                U5 = C02 * ux + C12 * uy + C22 * uz
                Dj = ux * U3 + uy * U4 + uz * U5
                scale = C00 + C11 + C22
                uj = tau[i, j] - (ux * p3 + uy * p4 + uz * p5)
            else:
                # U = I^A (u, 0): (A u, B^T u)
                U0 = A00 * ux + A01 * uy + A02 * uz
                U1 = A01 * ux + A11 * uy + A12 * uz
                U2 = A02 * ux + A12 * uy + A22 * uz
                U3 = B00 * ux + B10 * uy + B20 * uz
                U4 = B01 * ux + B11 * uy + B21 * uz
                U5 = B02 * ux + B12 * uy + B22 * uz
                Dj = ux * U0 + uy * U1 + uz * U2
                scale = A00 + A11 + A22
                uj = tau[i, j] - (ux * p0 + uy * p1 + uz * p2)
            if not Dj > PIVOT_RTOL * scale:
                return i
            inv = 1.0 / Dj
            W0 = U0 * inv
            W1 = U1 * inv
            W2 = U2 * inv
            W3 = U3 * inv
            W4 = U4 * inv
            W5 = U5 * inv
            UD[j, 0] = W0
            UD[j, 1] = W1
            UD[j, 2] = W2
            UD[j, 3] = W3
            UD[j, 4] = W4
            UD[j, 5] = W5
            uD = uj * inv
            UU[j] = uD
            if j == 0:
                break
            # I^a = I^A - U D^-1 U^T
            A00 = A00 - W0 * U0
            A11 = A11 - W1 * U1
            A22 = A22 - W2 * U2
            A01 = A01 - W0 * U1
            A02 = A02 - W0 * U2
            A12 = A12 - W1 * U2
            B00 = B00 - W0 * U3
            B01 = B01 - W0 * U4
            B02 = B02 - W0 * U5
            B10 = B10 - W1 * U3
            B11 = B11 - W1 * U4
            B12 = B12 - W1 * U5
            B20 = B20 - W2 * U3
            B21 = B21 - W2 * U4
            B22 = B22 - W2 * U5
            C00 = C00 - W3 * U3
            C11 = C11 - W4 * U4
            C22 = C22 - W5 * U5
            C01 = C01 - W3 * U4
            C02 = C02 - W3 * U5
            C12 = C12 - W4 * U5
            # p^a = p^A + I^a c + U D^-1 u
            c0 = V[j, 0]
            c1 = V[j, 1]
            c2 = V[j, 2]
            c3 = V[j, 3]
            c4 = V[j, 4]
            c5 = V[j, 5]
            n0 = p0 + A00 * c0 + A01 * c1 + A02 * c2 + B00 * c3 + B01 * c4 + B02 * c5 + U0 * uD
            n1 = p1 + A01 * c0 + A11 * c1 + A12 * c2 + B10 * c3 + B11 * c4 + B12 * c5 + U1 * uD
            n2 = p2 + A02 * c0 + A12 * c1 + A22 * c2 + B20 * c3 + B21 * c4 + B22 * c5 + U2 * uD
            f0 = p3 + B00 * c0 + B10 * c1 + B20 * c2 + C00 * c3 + C01 * c4 + C02 * c5 + U3 * uD
            f1 = p4 + B01 * c0 + B11 * c1 + B21 * c2 + C01 * c3 + C11 * c4 + C12 * c5 + U4 * uD
            f2 = p5 + B02 * c0 + B12 * c1 + B22 * c2 + C02 * c3 + C12 * c4 + C22 * c5 + U5 * uD
            if not prismatic[j]:
                # into link k's axes: R(theta_k, u_0k) (.) R^T   (eqs 27, 28 for inertias)
                Rj = R[j]
                A00, A11, A22, A01, A02, A12 = _rotate_symmetric(Rj, A00, A11, A22, A01, A02,
                                                                 A12)
                B00, B01, B02, B10, B11, B12, B20, B21, B22 = _rotate_general(
                    Rj, B00, B01, B02, B10, B11, B12, B20, B21, B22)
                C00, C11, C22, C01, C02, C12 = _rotate_symmetric(Rj, C00, C11, C22, C01, C02,
                                                                 C12)
                n0, n1, n2 = rotate(Rj, n0, n1, n2)
                f0, f1, f2 = rotate(Rj, f0, f1, f2)
            # about O_k-1, O_k = O_k-1 + l: moment n + l x f; blocks B + [l] C and
            # A - B [l] - (B [l])^T - [l] C [l]
            lx = L[j, 0]
            ly = L[j, 1]
            lz = L[j, 2]
            ex, ey, ez = cross(lx, ly, lz, f0, f1, f2)
            P[j - 1, 0] = P[j - 1, 0] + n0 + ex
            P[j - 1, 1] = P[j - 1, 1] + n1 + ey
            P[j - 1, 2] = P[j - 1, 2] + n2 + ez
            P[j - 1, 3] = P[j - 1, 3] + f0
            P[j - 1, 4] = P[j - 1, 4] + f1
            P[j - 1, 5] = P[j - 1, 5] + f2
            # M = [l] C
            M00 = ly * C02 - lz * C01
            M01 = ly * C12 - lz * C11
            M02 = ly * C22 - lz * C12
            M10 = lz * C00 - lx * C02
            M11 = lz * C01 - lx * C12
            M12 = lz * C02 - lx * C22
            M20 = lx * C01 - ly * C00
            M21 = lx * C11 - ly * C01
            M22 = lx * C12 - ly * C02
            # K = B [l]
            K00 = B01 * lz - B02 * ly
            K01 = B02 * lx - B00 * lz
            K02 = B00 * ly - B01 * lx
            K10 = B11 * lz - B12 * ly
            K11 = B12 * lx - B10 * lz
            K12 = B10 * ly - B11 * lx
            K20 = B21 * lz - B22 * ly
            K21 = B22 * lx - B20 * lz
            K22 = B20 * ly - B21 * lx
            # the upper triangle of [l] C [l] = M [l]
            N00 = M01 * lz - M02 * ly
            N11 = M12 * lx - M10 * lz
            N22 = M20 * ly - M21 * lx
            N01 = M02 * lx - M00 * lz
            N02 = M00 * ly - M01 * lx
            N12 = M10 * ly - M11 * lx
            IA[j - 1, 0] = IA[j - 1, 0] + A00 - 2.0 * K00 - N00
            IA[j - 1, 1] = IA[j - 1, 1] + A11 - 2.0 * K11 - N11
            IA[j - 1, 2] = IA[j - 1, 2] + A22 - 2.0 * K22 - N22
            IA[j - 1, 3] = IA[j - 1, 3] + A01 - K01 - K10 - N01
            IA[j - 1, 4] = IA[j - 1, 4] + A02 - K02 - K20 - N02
            IA[j - 1, 5] = IA[j - 1, 5] + A12 - K12 - K21 - N12
            IA[j - 1, 6] = IA[j - 1, 6] + B00 + M00
            IA[j - 1, 7] = IA[j - 1, 7] + B01 + M01
            IA[j - 1, 8] = IA[j - 1, 8] + B02 + M02
            IA[j - 1, 9] = IA[j - 1, 9] + B10 + M10
            IA[j - 1, 10] = IA[j - 1, 10] + B11 + M11
            IA[j - 1, 11] = IA[j - 1, 11] + B12 + M12
            IA[j - 1, 12] = IA[j - 1, 12] + B20 + M20
            IA[j - 1, 13] = IA[j - 1, 13] + B21 + M21
            IA[j - 1, 14] = IA[j - 1, 14] + B22 + M22
            IA[j - 1, 15] = IA[j - 1, 15] + C00
            IA[j - 1, 16] = IA[j - 1, 16] + C11
            IA[j - 1, 17] = IA[j - 1, 17] + C22
            IA[j - 1, 18] = IA[j - 1, 18] + C01
            IA[j - 1, 19] = IA[j - 1, 19] + C02
            IA[j - 1, 20] = IA[j - 1, 20] + C12

        # ---- pass 3, base to hand: accelerations ----
        ab = row(a_base, i)
        # the base accelerates by -g without turning: alpha = 0
        alx = 0.0
        aly = 0.0
        alz = 0.0
        ax = ab[0]
        ay = ab[1]
        az = ab[2]
        for j in range(n):
            ux = u[j, 0]
            uy = u[j, 1]
            uz = u[j, 2]
            if j > 0:
                # acceleration of O_k as a point of link k: a + alpha x l
                ex, ey, ez = cross(alx, aly, alz, L[j, 0], L[j, 1], L[j, 2])
                ax = ax + ex
                ay = ay + ey
                az = az + ez
            if not prismatic[j]:
                Rj = R[j]
                alx, aly, alz = rotate_t(Rj, alx, aly, alz)
                ax, ay, az = rotate_t(Rj, ax, ay, az)
            alx = alx + V[j, 0]
            aly = aly + V[j, 1]
            alz = alz + V[j, 2]
            ax = ax + V[j, 3]
            ay = ay + V[j, 4]
            az = az + V[j, 5]
            # qdd_k = (u_k - U_k^T a) / D_k
            x = UU[j] - (UD[j, 0] * alx + UD[j, 1] * aly + UD[j, 2] * alz
                         + UD[j, 3] * ax + UD[j, 4] * ay + UD[j, 5] * az)
            qdd[i, j] = x
            if prismatic[j]:
                ax = ax + x * ux
                ay = ay + x * uy
                az = az + x * uz
            else:
                alx = alx + x * ux
                aly = aly + x * uy
                alz = alz + x * uz
    return -1


@kernel
def _mirror(H):
    """The lower triangle of H from its upper one, in tiles: a row of H is a multiple of 4 KB
    apart from the next for some n (n = 192: 1.5 KB, 8 cache sets), so a plain column walk
    thrashes the cache."""
    n = H.shape[0]
    for j0 in range(0, n, _TILE):
        for k0 in range(0, j0 + 1, _TILE):
            for j in range(j0, min(j0 + _TILE, n)):
                for k in range(k0, min(k0 + _TILE, j)):
                    H[j, k] = H[k, j]


@kernel
def _composite_rigid_body_batch(u, c, b, mass, inertia, prismatic, q, H, start, stop):
    """The mass matrix H by the composite-rigid-body recursion, states start..stop-1.

    Featherstone's CRBA (*Rigid Body Dynamics Algorithms*, section 6.2, Table 6.2) with the
    composite inertias in the star quantities: from the hand to the base, the composite inertia
    I^C_k of links k+1..n+1 (a rigid-body inertia: mass, first moment, angular block about
    O_k, in link k+1's zero-position axes) is link k+1's constant inertia plus its child's,
    carried across joint k+1 by one rotation R(q_k+1, u_0,k+1) and a shift of reference point.
    F_k = I^C_k S_k is the force that accelerates the composite body along S_k, and
    H_jk = S_j^T F_k (j <= k) with both in one frame: the base's axes about joint 1's centre,
    where each is one 6-D dot product. The star quantities reach the base by R_k of eq 3 (the
    running product of the joint rotations) and the joint centres, computed once per state in
    O(n); the O(n^2) part is the dot products alone.

    Args:
        u, c, b, mass, inertia, prismatic: :class:`zrp._jit.ModelArrays` fields.
        q: joint values, ``(N, n)``.
        H: out, ``(N, n, n)``, full (mirrored).

    Work arrays: Rq (R(q_k, u_0k)), Rk (R_k of eq 3), both row major; P (O_k, base axes,
    from O_1); S (S_k, base axes about
    O_1: (u, p x u) revolute, (0, u) prismatic), F (F_k likewise, one column per joint).
    """
    n = u.shape[0]
    rigid = link_inertias(c, mass, inertia)
    Rq = np.empty((n, 9))
    Rk = np.empty((n, 9))
    P = np.empty((n, 3))
    S = np.empty((n, 6))
    F = np.empty((6, n))
    for i in range(start, stop):
        Hs = H[i]
        # ---- base to hand: R_k (eq 3) and the joint centres in base axes ----
        C = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        px = 0.0
        py = 0.0
        pz = 0.0
        for j in range(n):
            ux = u[j, 0]
            uy = u[j, 1]
            uz = u[j, 2]
            if j > 0:
                # O_k = O_k-1 + R_k-1 l, l = b_0k (+ q_k u_0k for a prismatic joint, eqs 20, 21)
                lx = b[j - 1, 0]
                ly = b[j - 1, 1]
                lz = b[j - 1, 2]
                if prismatic[j]:
                    lx = lx + q[i, j] * ux
                    ly = ly + q[i, j] * uy
                    lz = lz + q[i, j] * uz
                ex, ey, ez = rotate(C, lx, ly, lz)
                px = px + ex
                py = py + ey
                pz = pz + ez
            # u_k in base axes: R_k-1 u_0k (= R_k u_0k)
            wx, wy, wz = rotate(C, ux, uy, uz)
            if prismatic[j]:
                S[j, 0] = 0.0
                S[j, 1] = 0.0
                S[j, 2] = 0.0
                S[j, 3] = wx
                S[j, 4] = wy
                S[j, 5] = wz
            else:
                ex, ey, ez = cross(px, py, pz, wx, wy, wz)
                S[j, 0] = wx
                S[j, 1] = wy
                S[j, 2] = wz
                S[j, 3] = ex
                S[j, 4] = ey
                S[j, 5] = ez
                # R(q_k, u_0k) (eq 1b), kept for the inward pass; R_k = R_k-1 R   (eq 3)
                Rj = rotation(math.sin(q[i, j]), math.cos(q[i, j]), ux, uy, uz)
                for r in range(9):
                    Rq[j, r] = Rj[r]
                C = compose(C, Rj)
            for r in range(9):
                Rk[j, r] = C[r]
            P[j, 0] = px
            P[j, 1] = py
            P[j, 2] = pz

        # ---- hand to base: composite inertias (star), F_k, row k of H ----
        J00 = 0.0
        J11 = 0.0
        J22 = 0.0
        J01 = 0.0
        J02 = 0.0
        J12 = 0.0
        hx = 0.0
        hy = 0.0
        hz = 0.0
        m = 0.0
        for j in range(n - 1, -1, -1):
            # I^C_k = I_k + the child's composite inertia (already in these axes, about O_k)
            J00 = J00 + rigid[j, 0]
            J11 = J11 + rigid[j, 1]
            J22 = J22 + rigid[j, 2]
            J01 = J01 + rigid[j, 3]
            J02 = J02 + rigid[j, 4]
            J12 = J12 + rigid[j, 5]
            hx = hx + rigid[j, 6]
            hy = hy + rigid[j, 7]
            hz = hz + rigid[j, 8]
            m = m + rigid[j, 9]
            ux = u[j, 0]
            uy = u[j, 1]
            uz = u[j, 2]
            if prismatic[j]:
                # F = I^C (0, u) = (h x u, m u)
                nx, ny, nz = cross(hx, hy, hz, ux, uy, uz)
                fx = m * ux
                fy = m * uy
                fz = m * uz
            else:
                # F = I^C (u, 0) = (J u, u x h)
                nx = J00 * ux + J01 * uy + J02 * uz
                ny = J01 * ux + J11 * uy + J12 * uz
                nz = J02 * ux + J12 * uy + J22 * uz
                fx, fy, fz = cross(ux, uy, uz, hx, hy, hz)
            # into base axes about O_1: f = R_k f*, n = R_k n* + O_k x f
            Cj = Rk[j]
            fx, fy, fz = rotate(Cj, fx, fy, fz)
            nx, ny, nz = rotate(Cj, nx, ny, nz)
            ex, ey, ez = cross(P[j, 0], P[j, 1], P[j, 2], fx, fy, fz)
            F[0, j] = nx + ex
            F[1, j] = ny + ey
            F[2, j] = nz + ez
            F[3, j] = fx
            F[4, j] = fy
            F[5, j] = fz
            s0 = S[j, 0]
            s1 = S[j, 1]
            s2 = S[j, 2]
            s3 = S[j, 3]
            s4 = S[j, 4]
            s5 = S[j, 5]
            for k in range(j, n):
                # H_jk = S_j^T F_k   (joint k's composite body is carried by joint j)
                Hs[j, k] = (s0 * F[0, k] + s1 * F[1, k] + s2 * F[2, k]
                            + s3 * F[3, k] + s4 * F[4, k] + s5 * F[5, k])
            if j == 0:
                break
            # the composite inertia across joint k, into link k's axes about O_k-1
            lx = b[j - 1, 0]
            ly = b[j - 1, 1]
            lz = b[j - 1, 2]
            if prismatic[j]:
                lx = lx + q[i, j] * ux
                ly = ly + q[i, j] * uy
                lz = lz + q[i, j] * uz
            else:
                R = Rq[j]
                J00, J11, J22, J01, J02, J12 = _rotate_symmetric(R, J00, J11, J22, J01, J02, J12)
                hx, hy, hz = rotate(R, hx, hy, hz)
            # parallel axes, O_k = O_k-1 + l: h + m l; J + 2 (l . e) 1 - (e l^T + l e^T)
            # with e = h + m l / 2
            half = 0.5 * m
            ex = hx + half * lx
            ey = hy + half * ly
            ez = hz + half * lz
            s = 2.0 * (lx * ex + ly * ey + lz * ez)
            J00 = J00 + s - 2.0 * ex * lx
            J11 = J11 + s - 2.0 * ey * ly
            J22 = J22 + s - 2.0 * ez * lz
            J01 = J01 - (ex * ly + lx * ey)
            J02 = J02 - (ex * lz + lx * ez)
            J12 = J12 - (ey * lz + ly * ez)
            hx = hx + m * lx
            hy = hy + m * ly
            hz = hz + m * lz
        _mirror(Hs)
