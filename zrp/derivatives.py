"""Analytical derivatives of the inverse and direct dynamics (eqs 25-29, 39-44).

``inverse_dynamics_derivatives`` gives d tau / d q and d tau / d qd (d tau / d qdd is the mass
matrix H of eq 39); ``forward_dynamics_derivatives`` gives d qdd / d q, d qdd / d qd and
d qdd / d tau = H^-1 of the direct dynamics, by differentiating H qdd + C + g = tau:
d qdd / d x = -H^-1 d tau / d x at qdd = H^-1 (tau - C - g).

The zero reference position makes the derivatives short. The joint screws of the ZRP
description are product-of-exponentials screws: joint k's screw in base axes is its
zero-position screw (u_0k, Q_0k x u_0k) carried by the rotations and translations of the
joints before it (eq 3), S_k = (u_k, Q_k x u_k) for a revolute joint, (0, u_k) for a
prismatic one, with u_k = R_(k-1) u_0k and Q_k the joint's centre, all in base axes. Every
quantity fixed in link k+1 then moves with joint j <= k as S_j acts on it, so

    d S_k / d q_j = [S_j, S_k] = S_j x S_k      (j < k; zero for j >= k),

the Lie bracket of two screws, and the same bracket carries the derivative of every other
link quantity. The recursion is the star form's (eqs 40-44 outward, eqs 25-29 inward) with
each link's star vectors taken back to base axes (eq 17 undone: omega_k = R_k omega*_k, ...),
where the brackets of different links can be added:

* outward, per link (eqs 40, 41, 43 as spatial vectors in base axes):
  v_k = v_(k-1) + S_k qd_k, a_k = a_(k-1) + S_k qdd_k - psi_k qd_k with psi_k = S_k x v_k
  (the qd_k omega* x u_0k terms of eqs 41, 43), a_0 = -g;
  the link's loads -(F* + W*), -M* of eqs 25, 26 as the spatial force f_k = I_k a_k +
  v_k x* I_k v_k;
* inward (eqs 27, 28): F_k = f_k + F_(k+1), F_(n+1) the load the hand passes on;
  tau_k = S_k . F_k (eq 29);
* their derivatives: d v_m / d q_j = S_j x (v_m - v_j) and
  d a_m / d q_j = S_j x (a_m - a_j) - psi_j x (v_m - v_j) (m >= j, by the bracket and the
  Jacobi identity); d v_m / d qd_j = S_j, d a_m / d qd_j = S_j x v_m - 2 psi_j. With the
  composite inertia IC_k = sum_(m >= k) I_m and the composite C_k = sum_(m >= k) B_m, where
  B_m x = v_m x* I_m x - I_m (v_m x x) + x x* I_m v_m (the derivative of f_m's velocity
  terms), this gives, for m = max(k, j),

      d tau_k / d q_j  = S_k . (IC_m eta_j - C_m psi_j + eps_j) [+ S_j x* F_j when k < j]
      d tau_k / d qd_j = S_k . (C_m S_j - 2 IC_m psi_j)

  with eta_j = psi_j x v_j - S_j x a_j and eps_j the change of the hand wrench's moment as
  the hand point moves. B_m has only two non-zero 3 x 3 blocks (it does not depend on the
  translational part of x), so C_k is 12 numbers: a symmetric block, the composite
  momentum's moment and its force.

Everything is O(n) per link plus 6-vector dot products per pair of joints (O(n^2)), in one
compiled kernel per batch (:mod:`zrp._jit`), written as scalar arithmetic so that
:mod:`zrp.opcount` counts it on the same source.

>>> import numpy as np, zrp
>>> arm = zrp.examples.puma_type()
>>> dq, dqd = zrp.inverse_dynamics_derivatives(arm, np.zeros(6), np.zeros(6), np.zeros(6))
>>> round(float(dq[1, 1]), 6)  # d tau_2 / d q_2 at rest: the slope of the gravity load, lbf-in
263.0
>>> float(np.abs(dqd).max())  # at rest nothing depends on the rates to first order
0.0
"""

from __future__ import annotations

import math

import numpy as np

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
from .direct_dynamics import _ldlt_factor, _ldlt_substitute, _not_positive_definite
from .errors import StateError
from .robot import Robot
from .spatial import compose, cross, dot, rotate, rotation


@kernel
def _sym(I, x, y, z):
    """[I] (x, y, z) for a symmetric 3 x 3 stored as (xx, yy, zz, xy, xz, yz): 9m + 6a."""
    return (I[0] * x + I[3] * y + I[4] * z,
            I[3] * x + I[1] * y + I[5] * z,
            I[4] * x + I[5] * y + I[2] * z)


@kernel
def velocity_block(Sym, j, wx, wy, wz, ox, oy, oz, hx, hy, hz, Ixx, Iyy, Izz, Ixy, Ixz, Iyz):
    """Row j of ``Sym``: the symmetric block of B (see the module docstring) of a body with
    angular velocity omega, velocity v_O of the point at the origin, first moment h and
    inertia [I_O] about the origin: [omega][I_O] - [I_O][omega] - (h v_O^T + v_O h^T)
    + 2 (h.v_O) 1."""
    ax, ay, az = cross(wx, wy, wz, Ixx, Ixy, Ixz)
    bx, by, bz = cross(wx, wy, wz, Ixy, Iyy, Iyz)
    sx, sy, sz = cross(wx, wy, wz, Ixz, Iyz, Izz)
    hv = dot(hx, hy, hz, ox, oy, oz)
    Sym[j, 0] = 2.0 * (ax - hx * ox + hv)
    Sym[j, 1] = 2.0 * (by - hy * oy + hv)
    Sym[j, 2] = 2.0 * (sz - hz * oz + hv)
    Sym[j, 3] = bx + ay - hx * oy - ox * hy
    Sym[j, 4] = sx + az - hx * oz - ox * hz
    Sym[j, 5] = sy + bz - hy * oz - oy * hz


@kernel
def _link_kinematics(u, c, b, mass, inertia, prismatic, q, qd, S, Io, hG, v, psi, hm, vh, Sym):
    """Base to hand: screws, inertias, velocities and velocity products in base axes.

    Per link k+1 (row j): the screw S_j (eq 3 and the screw of eq 1b), the spatial inertia
    about the base origin (mass, first moment m G, and [I_O] = R [I_0] R^T + m(|G|^2 - G G^T),
    eq 2e), the spatial velocity (eq 40), psi_j = S_j x v_j (the Coriolis screw of eqs 41,
    43), the momentum I v, v x* I v (the gyroscopic part of eqs 25, 26) and the symmetric
    block of B_j (see the module docstring). Returns the hand point h in base axes.
    """
    n = u.shape[0]
    # R_k, the link's rotation from its zero position (eq 3), row major
    C = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    # Q_k, the centre of joint k (the origin for joint 1)
    Px = 0.0
    Py = 0.0
    Pz = 0.0
    wx = 0.0
    wy = 0.0
    wz = 0.0
    ox = 0.0
    oy = 0.0
    oz = 0.0
    for j in range(n):
        if j > 0:
            lx = b[j - 1, 0]
            ly = b[j - 1, 1]
            lz = b[j - 1, 2]
            if prismatic[j]:
                # the centre of a prismatic joint lies q_k u_0k further along link k (eqs 20, 21)
                lx = lx + q[j] * u[j, 0]
                ly = ly + q[j] * u[j, 1]
                lz = lz + q[j] * u[j, 2]
            # Q_k = Q_k-1 + R_k-1 (p_k-1 p_k)*   (eq 17 undone)
            dx, dy, dz = rotate(C, lx, ly, lz)
            Px = Px + dx
            Py = Py + dy
            Pz = Pz + dz
        # u_k = R_k-1 u_0k
        ex, ey, ez = rotate(C, u[j, 0], u[j, 1], u[j, 2])
        if prismatic[j]:
            # S_k = (0, u_k)
            S[j, 0] = 0.0
            S[j, 1] = 0.0
            S[j, 2] = 0.0
            S[j, 3] = ex
            S[j, 4] = ey
            S[j, 5] = ez
        else:
            # S_k = (u_k, Q_k x u_k): the velocity of the base origin as a point of link k+1
            mx, my, mz = cross(Px, Py, Pz, ex, ey, ez)
            S[j, 0] = ex
            S[j, 1] = ey
            S[j, 2] = ez
            S[j, 3] = mx
            S[j, 4] = my
            S[j, 5] = mz
            # R_k = R_k-1 R(q_k, u_0k)   (eqs 1b, 3)
            C = compose(C, rotation(math.sin(q[j]), math.cos(q[j]), u[j, 0], u[j, 1], u[j, 2]))
        # G_k+1 = Q_k + R_k c_0,k+1
        gx, gy, gz = rotate(C, c[j, 0], c[j, 1], c[j, 2])
        gx = gx + Px
        gy = gy + Py
        gz = gz + Pz
        m_ = mass[j]
        hx = m_ * gx
        hy = m_ * gy
        hz = m_ * gz
        hG[j, 0] = hx
        hG[j, 1] = hy
        hG[j, 2] = hz
        # [I_G] in base axes = R_k [I_0] R_k^T   (eq 2e): rows of R_k [I_0], then . rows of R_k
        I0 = inertia[j]
        k0x, k0y, k0z = _sym(I0, C[0], C[1], C[2])
        k1x, k1y, k1z = _sym(I0, C[3], C[4], C[5])
        k2x, k2y, k2z = _sym(I0, C[6], C[7], C[8])
        g2 = dot(gx, gy, gz, gx, gy, gz)
        # [I_O] = [I_G] + m (|G|^2 1 - G G^T): about the base origin (parallel axes)
        Ixx = dot(k0x, k0y, k0z, C[0], C[1], C[2]) + m_ * g2 - hx * gx
        Iyy = dot(k1x, k1y, k1z, C[3], C[4], C[5]) + m_ * g2 - hy * gy
        Izz = dot(k2x, k2y, k2z, C[6], C[7], C[8]) + m_ * g2 - hz * gz
        Ixy = dot(k0x, k0y, k0z, C[3], C[4], C[5]) - hx * gy
        Ixz = dot(k0x, k0y, k0z, C[6], C[7], C[8]) - hx * gz
        Iyz = dot(k1x, k1y, k1z, C[6], C[7], C[8]) - hy * gz
        Io[j, 0] = Ixx
        Io[j, 1] = Iyy
        Io[j, 2] = Izz
        Io[j, 3] = Ixy
        Io[j, 4] = Ixz
        Io[j, 5] = Iyz
        # v_k+1 = v_k + S_k qd_k: omega (eq 40) and the velocity of the base origin
        qdj = qd[j]
        wx = wx + S[j, 0] * qdj
        wy = wy + S[j, 1] * qdj
        wz = wz + S[j, 2] * qdj
        ox = ox + S[j, 3] * qdj
        oy = oy + S[j, 4] * qdj
        oz = oz + S[j, 5] * qdj
        v[j, 0] = wx
        v[j, 1] = wy
        v[j, 2] = wz
        v[j, 3] = ox
        v[j, 4] = oy
        v[j, 5] = oz
        # psi_k = S_k x v_k+1 = -(d S_k / dt): the qd_k omega* x u_0k terms of eqs 41, 43
        ax, ay, az = cross(S[j, 0], S[j, 1], S[j, 2], wx, wy, wz)
        bx, by, bz = cross(S[j, 0], S[j, 1], S[j, 2], ox, oy, oz)
        sx, sy, sz = cross(S[j, 3], S[j, 4], S[j, 5], wx, wy, wz)
        psi[j, 0] = ax
        psi[j, 1] = ay
        psi[j, 2] = az
        psi[j, 3] = bx + sx
        psi[j, 4] = by + sy
        psi[j, 5] = bz + sz
        # momentum I v = ([I_O] omega + m G x v_O, m v_O - m G x omega)
        nx, ny, nz = _sym(Io[j], wx, wy, wz)
        tx, ty, tz = cross(hx, hy, hz, ox, oy, oz)
        nx = nx + tx
        ny = ny + ty
        nz = nz + tz
        tx, ty, tz = cross(hx, hy, hz, wx, wy, wz)
        fx = m_ * ox - tx
        fy = m_ * oy - ty
        fz = m_ * oz - tz
        hm[j, 0] = nx
        hm[j, 1] = ny
        hm[j, 2] = nz
        hm[j, 3] = fx
        hm[j, 4] = fy
        hm[j, 5] = fz
        # v x* I v: omega* x [I_0] omega* of eq 26 and the centripetal part of eq 25
        ax, ay, az = cross(wx, wy, wz, nx, ny, nz)
        bx, by, bz = cross(ox, oy, oz, fx, fy, fz)
        vh[j, 0] = ax + bx
        vh[j, 1] = ay + by
        vh[j, 2] = az + bz
        ax, ay, az = cross(wx, wy, wz, fx, fy, fz)
        vh[j, 3] = ax
        vh[j, 4] = ay
        vh[j, 5] = az
        velocity_block(Sym, j, wx, wy, wz, ox, oy, oz, hx, hy, hz, Ixx, Iyy, Izz, Ixy, Ixz, Iyz)
    # the hand point h = Q_n + R_n b_0,n+1
    dx, dy, dz = rotate(C, b[n - 1, 0], b[n - 1, 1], b[n - 1, 2])
    return Px + dx, Py + dy, Pz + dz


@kernel
def _composites(mass, S, Io, hG, hm, Sym, ICm, ICh, ICo, CS, HM, r, cw):
    """Hand to base: the composite inertia IC_k and composite B of links k+1..n+1, and
    r_k = IC_k S_k, c_k = (composite B)^T S_k (angular part only: its linear part is zero).

    IC_k S_k are the rows of the mass matrix (H_kj = r_k . S_j for j <= k, the inward sums of
    eqs 27, 28 applied to the qdd columns).
    """
    n = S.shape[0]
    for j in range(n - 1, -1, -1):
        # IC_k = I_k+1 + IC_k+1, and likewise the composite B and momentum
        if j == n - 1:
            ICm[j] = mass[j]
            for e in range(3):
                ICh[j, e] = hG[j, e]
            for e in range(6):
                ICo[j, e] = Io[j, e]
                CS[j, e] = Sym[j, e]
                HM[j, e] = hm[j, e]
        else:
            ICm[j] = ICm[j + 1] + mass[j]
            for e in range(3):
                ICh[j, e] = ICh[j + 1, e] + hG[j, e]
            for e in range(6):
                ICo[j, e] = ICo[j + 1, e] + Io[j, e]
                CS[j, e] = CS[j + 1, e] + Sym[j, e]
                HM[j, e] = HM[j + 1, e] + hm[j, e]
        m_ = ICm[j]
        hx = ICh[j, 0]
        hy = ICh[j, 1]
        hz = ICh[j, 2]
        sw0 = S[j, 0]
        sw1 = S[j, 1]
        sw2 = S[j, 2]
        sv0 = S[j, 3]
        sv1 = S[j, 4]
        sv2 = S[j, 5]
        # r_k = IC_k S_k = ([I_O] s_w + h x s_v, m s_v - h x s_w)
        ax, ay, az = _sym(ICo[j], sw0, sw1, sw2)
        bx, by, bz = cross(hx, hy, hz, sv0, sv1, sv2)
        r[j, 0] = ax + bx
        r[j, 1] = ay + by
        r[j, 2] = az + bz
        bx, by, bz = cross(hx, hy, hz, sw0, sw1, sw2)
        r[j, 3] = m_ * sv0 - bx
        r[j, 4] = m_ * sv1 - by
        r[j, 5] = m_ * sv2 - bz
        # c_k = [Sym] s_w + n_h x s_w + 2 f_h x s_v (n_h, f_h: the composite momentum)
        ax, ay, az = _sym(CS[j], sw0, sw1, sw2)
        bx, by, bz = cross(HM[j, 0], HM[j, 1], HM[j, 2], sw0, sw1, sw2)
        ex, ey, ez = cross(HM[j, 3], HM[j, 4], HM[j, 5], sv0, sv1, sv2)
        cw[j, 0] = ax + bx + 2.0 * ex
        cw[j, 1] = ay + by + 2.0 * ey
        cw[j, 2] = az + bz + 2.0 * ez


@kernel
def _loads(mass, S, Io, hG, psi, vh, a_base, qd, qdd, fext, acc, F, tau):
    """Spatial accelerations (eqs 41-44), link loads (eqs 25, 26), reactions from the hand
    inward (eqs 27, 28) and actuator forces (eq 29), all in base axes about the base origin.

    Writes ``acc`` (row j: the spatial acceleration of link k+1, gravity included), ``F``
    (row j: the wrench link k exerts on link k+1) and ``tau``.
    """
    n = S.shape[0]
    # a_1 = (0, -g): gravity as an acceleration of the base
    ax = 0.0
    ay = 0.0
    az = 0.0
    lx = a_base[0]
    ly = a_base[1]
    lz = a_base[2]
    for j in range(n):
        # a_k+1 = a_k + S_k qdd_k - psi_k qd_k   (eqs 41, 43 as one spatial equation)
        ax = ax + S[j, 0] * qdd[j] - psi[j, 0] * qd[j]
        ay = ay + S[j, 1] * qdd[j] - psi[j, 1] * qd[j]
        az = az + S[j, 2] * qdd[j] - psi[j, 2] * qd[j]
        lx = lx + S[j, 3] * qdd[j] - psi[j, 3] * qd[j]
        ly = ly + S[j, 4] * qdd[j] - psi[j, 4] * qd[j]
        lz = lz + S[j, 5] * qdd[j] - psi[j, 5] * qd[j]
        acc[j, 0] = ax
        acc[j, 1] = ay
        acc[j, 2] = az
        acc[j, 3] = lx
        acc[j, 4] = ly
        acc[j, 5] = lz
        # f_k+1 = I a + v x* I v: -(W* + F*) and -(M* + c x (W* + F*)) of eqs 25, 26
        nx, ny, nz = _sym(Io[j], ax, ay, az)
        tx, ty, tz = cross(hG[j, 0], hG[j, 1], hG[j, 2], lx, ly, lz)
        F[j, 0] = nx + tx + vh[j, 0]
        F[j, 1] = ny + ty + vh[j, 1]
        F[j, 2] = nz + tz + vh[j, 2]
        tx, ty, tz = cross(hG[j, 0], hG[j, 1], hG[j, 2], ax, ay, az)
        F[j, 3] = mass[j] * lx - tx + vh[j, 3]
        F[j, 4] = mass[j] * ly - ty + vh[j, 4]
        F[j, 5] = mass[j] * lz - tz + vh[j, 5]
    # what the hand passes on: minus the wrench applied to it
    nx = -fext[0]
    ny = -fext[1]
    nz = -fext[2]
    fx = -fext[3]
    fy = -fext[4]
    fz = -fext[5]
    for j in range(n - 1, -1, -1):
        # T_k = T_k+1 + f_k+1 (moment), N_k = N_k+1 + f_k+1 (force)   (eqs 27, 28)
        nx = nx + F[j, 0]
        ny = ny + F[j, 1]
        nz = nz + F[j, 2]
        fx = fx + F[j, 3]
        fy = fy + F[j, 4]
        fz = fz + F[j, 5]
        F[j, 0] = nx
        F[j, 1] = ny
        F[j, 2] = nz
        F[j, 3] = fx
        F[j, 4] = fy
        F[j, 5] = fz
        # f_k = S_k . F_k: T_k . u_k (revolute) or N_k . u_k (prismatic)   (eq 29)
        tau[j] = dot(S[j, 0], S[j, 1], S[j, 2], nx, ny, nz) + \
            dot(S[j, 3], S[j, 4], S[j, 5], fx, fy, fz)


@kernel
def _brackets(S, v, psi, acc, F, ICm, ICh, ICo, CS, HM, eps, eta, Phi, Psi):
    """The per-joint terms of the derivatives (see the module docstring).

    eta_j = psi_j x v_j - S_j x a_j (the bracket part of d a / d q_j); for j > 0, the columns
    of the upper triangle: Phi_j = S_j x* F_j + IC_j eta_j - C_j psi_j + eps_j and
    Psi_j = C_j S_j - 2 IC_j psi_j (d F_j / d q_j and d F_j / d qd_j, which every joint
    before j transmits unchanged, eqs 27, 28).
    """
    n = S.shape[0]
    for j in range(n):
        pwx = psi[j, 0]
        pwy = psi[j, 1]
        pwz = psi[j, 2]
        # eta = psi x v - S x a (spatial cross products: (w, v) x (w', v') = (w x w',
        # w x v' + v x w'))
        ax, ay, az = cross(pwx, pwy, pwz, v[j, 0], v[j, 1], v[j, 2])
        bx, by, bz = cross(S[j, 0], S[j, 1], S[j, 2], acc[j, 0], acc[j, 1], acc[j, 2])
        ewx = ax - bx
        ewy = ay - by
        ewz = az - bz
        ax, ay, az = cross(pwx, pwy, pwz, v[j, 3], v[j, 4], v[j, 5])
        bx, by, bz = cross(psi[j, 3], psi[j, 4], psi[j, 5], v[j, 0], v[j, 1], v[j, 2])
        sx, sy, sz = cross(S[j, 0], S[j, 1], S[j, 2], acc[j, 3], acc[j, 4], acc[j, 5])
        tx, ty, tz = cross(S[j, 3], S[j, 4], S[j, 5], acc[j, 0], acc[j, 1], acc[j, 2])
        evx = ax + bx - sx - tx
        evy = ay + by - sy - ty
        evz = az + bz - sz - tz
        eta[j, 0] = ewx
        eta[j, 1] = ewy
        eta[j, 2] = ewz
        eta[j, 3] = evx
        eta[j, 4] = evy
        eta[j, 5] = evz
        if j == 0:
            continue  # no joint before the first transmits its column
        m_ = ICm[j]
        hx = ICh[j, 0]
        hy = ICh[j, 1]
        hz = ICh[j, 2]
        Io = ICo[j]
        Z = CS[j]
        # S x* F = (s_w x n + s_v x f, s_w x f)
        ax, ay, az = cross(S[j, 0], S[j, 1], S[j, 2], F[j, 0], F[j, 1], F[j, 2])
        bx, by, bz = cross(S[j, 3], S[j, 4], S[j, 5], F[j, 3], F[j, 4], F[j, 5])
        sx, sy, sz = cross(S[j, 0], S[j, 1], S[j, 2], F[j, 3], F[j, 4], F[j, 5])
        # + IC eta = ([I_O] eta_w + h x eta_v, m eta_v - h x eta_w)
        nx, ny, nz = _sym(Io, ewx, ewy, ewz)
        tx, ty, tz = cross(hx, hy, hz, evx, evy, evz)
        ax = ax + bx + nx + tx
        ay = ay + by + ny + ty
        az = az + bz + nz + tz
        tx, ty, tz = cross(hx, hy, hz, ewx, ewy, ewz)
        sx = sx + m_ * evx - tx
        sy = sy + m_ * evy - ty
        sz = sz + m_ * evz - tz
        # - C psi = -([Sym] psi_w - n_h x psi_w, -2 f_h x psi_w)
        nx, ny, nz = _sym(Z, pwx, pwy, pwz)
        tx, ty, tz = cross(HM[j, 0], HM[j, 1], HM[j, 2], pwx, pwy, pwz)
        bx, by, bz = cross(HM[j, 3], HM[j, 4], HM[j, 5], pwx, pwy, pwz)
        Phi[j, 0] = ax - nx + tx + eps[j, 0]
        Phi[j, 1] = ay - ny + ty + eps[j, 1]
        Phi[j, 2] = az - nz + tz + eps[j, 2]
        Phi[j, 3] = sx + 2.0 * bx + eps[j, 3]
        Phi[j, 4] = sy + 2.0 * by + eps[j, 4]
        Phi[j, 5] = sz + 2.0 * bz + eps[j, 5]
        # Psi = C S - 2 IC psi
        nx, ny, nz = _sym(Z, S[j, 0], S[j, 1], S[j, 2])
        tx, ty, tz = cross(HM[j, 0], HM[j, 1], HM[j, 2], S[j, 0], S[j, 1], S[j, 2])
        bx, by, bz = cross(HM[j, 3], HM[j, 4], HM[j, 5], S[j, 0], S[j, 1], S[j, 2])
        ax, ay, az = _sym(Io, pwx, pwy, pwz)
        ex, ey, ez = cross(hx, hy, hz, psi[j, 3], psi[j, 4], psi[j, 5])
        Psi[j, 0] = nx - tx - 2.0 * (ax + ex)
        Psi[j, 1] = ny - ty - 2.0 * (ay + ey)
        Psi[j, 2] = nz - tz - 2.0 * (az + ez)
        ex, ey, ez = cross(hx, hy, hz, pwx, pwy, pwz)
        Psi[j, 3] = -2.0 * bx - 2.0 * (m_ * psi[j, 3] - ex)
        Psi[j, 4] = -2.0 * by - 2.0 * (m_ * psi[j, 4] - ey)
        Psi[j, 5] = -2.0 * bz - 2.0 * (m_ * psi[j, 5] - ez)


@kernel
def _dot6(a, b):
    """a . b for two spatial 6-vectors (array rows): 6m + 5a."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


@kernel
def _assemble(S, psi, r, cw, eta, eps, has_hand, Phi, Psi, dq, dqd):
    """d tau / d q and d tau / d qd from the per-joint terms: for k >= j (joint j before or
    at k) the composite at k, r_k = IC_k S_k and c_k; for k < j the column d F_j that joint
    k transmits (eq 29 differentiated: d tau_k = d S_k . F_k + S_k . d F_k)."""
    n = S.shape[0]
    for k in range(n):
        for j in range(k + 1):
            # S_k . (IC_k eta_j - C_k psi_j + eps_j)
            dq[k, j] = _dot6(r[k], eta[j]) - \
                dot(cw[k, 0], cw[k, 1], cw[k, 2], psi[j, 0], psi[j, 1], psi[j, 2])
            if has_hand:
                dq[k, j] = dq[k, j] + _dot6(S[k], eps[j])
            # S_k . (C_k S_j - 2 IC_k psi_j)
            dqd[k, j] = dot(cw[k, 0], cw[k, 1], cw[k, 2], S[j, 0], S[j, 1], S[j, 2]) - \
                2.0 * _dot6(r[k], psi[j])
        for j in range(k + 1, n):
            dq[k, j] = _dot6(S[k], Phi[j])
            dqd[k, j] = _dot6(S[k], Psi[j])


@kernel
def _hand_terms(S, hx, hy, hz, w, fext, eps):
    """The hand wrench (F_h, M_h at h, base axes) about the base origin, and eps_j: moving
    joint j carries the point h with it while F_h, M_h keep their base-axes directions, so
    d(S_j x* f_ext) differs from d f_ext by the wrench (u_j x F_h, u_j x M_h) at h."""
    n = S.shape[0]
    mx, my, mz = cross(hx, hy, hz, w[0], w[1], w[2])
    fext[0] = mx + w[3]
    fext[1] = my + w[4]
    fext[2] = mz + w[5]
    fext[3] = w[0]
    fext[4] = w[1]
    fext[5] = w[2]
    for j in range(n):
        # prismatic joints (s_w = 0) translate h without turning anything: eps = 0
        tx, ty, tz = cross(S[j, 0], S[j, 1], S[j, 2], w[0], w[1], w[2])
        ax, ay, az = cross(hx, hy, hz, tx, ty, tz)
        bx, by, bz = cross(S[j, 0], S[j, 1], S[j, 2], w[3], w[4], w[5])
        eps[j, 0] = ax + bx
        eps[j, 1] = ay + by
        eps[j, 2] = az + bz
        eps[j, 3] = tx
        eps[j, 4] = ty
        eps[j, 5] = tz


@kernel
def _ldlt_substitute_columns(H, B):
    """Solve L D L^T X = B in place for every column of ``B`` at once, with the factors
    :func:`zrp.direct_dynamics._ldlt_factor` left in ``H`` (the substitutions of
    :func:`zrp.direct_dynamics._ldlt_substitute`, ordered so that the columns, which are
    independent, run side by side)."""
    n = H.shape[0]
    m = B.shape[1]
    for i in range(n):
        # L Y = B (forward substitution)
        for k in range(i):
            L_ik = H[i, k]
            for c in range(m):
                B[i, c] = B[i, c] - L_ik * B[k, c]
    for i in range(n):
        # D Z = Y
        inv = 1.0 / H[i, i]
        for c in range(m):
            B[i, c] = B[i, c] * inv
    for i in range(n - 1, -1, -1):
        # L^T X = Z (back substitution)
        for k in range(i + 1, n):
            L_ki = H[k, i]
            for c in range(m):
                B[i, c] = B[i, c] - L_ki * B[k, c]


@kernel
def _derivatives_batch(u, c, b, mass, inertia, prismatic, a_base, q, qd, x, hand, forward,
                       dq, dqd, dtau, start, stop):
    """Derivatives of the inverse (``forward`` false: ``x`` is qdd) or direct dynamics
    (``forward`` true: ``x`` is tau) for the states start..stop-1.

    Inverse: ``dq``, ``dqd`` get d tau / d q, d tau / d qd. Direct: H (H_kj = r_k . S_j) and
    C + g (eq 29 at qdd = 0) give qdd by LDL^T (eq 39); then ``dq``, ``dqd``, ``dtau`` get
    -H^-1 d tau / d q, -H^-1 d tau / d qd (at that qdd) and H^-1, by substitution with the
    one factorisation. Returns -1, or the first state whose H is not positive definite.
    """
    n = u.shape[0]
    S = np.empty((n, 6))
    Io = np.empty((n, 6))
    hG = np.empty((n, 3))
    v = np.empty((n, 6))
    psi = np.empty((n, 6))
    hm = np.empty((n, 6))
    vh = np.empty((n, 6))
    Sym = np.empty((n, 6))
    ICm = np.empty(n)
    ICh = np.empty((n, 3))
    ICo = np.empty((n, 6))
    CS = np.empty((n, 6))
    HM = np.empty((n, 6))
    r = np.empty((n, 6))
    cw = np.empty((n, 3))
    acc = np.empty((n, 6))
    F = np.empty((n, 6))
    tau = np.empty(n)
    eta = np.empty((n, 6))
    Phi = np.zeros((n, 6))
    Psi = np.zeros((n, 6))
    eps = np.zeros((n, 6))
    fext = np.zeros(6)
    Dq = np.empty((n, n))
    Dqd = np.empty((n, n))
    H = np.empty((n, n))
    qdd = np.zeros(n)
    rhs = np.empty(n)
    B = np.empty((n, 3 * n))
    work = np.empty(n)
    has_hand = hand.shape[0] > 0
    for i in range(start, stop):
        hx, hy, hz = _link_kinematics(u, c, b, mass, inertia, prismatic, q[i], qd[i], S, Io,
                                      hG, v, psi, hm, vh, Sym)
        _composites(mass, S, Io, hG, hm, Sym, ICm, ICh, ICo, CS, HM, r, cw)
        if has_hand:
            _hand_terms(S, hx, hy, hz, row(hand, i), fext, eps)
        g = row(a_base, i)
        if forward:
            for k in range(n):
                # H_kj = S_k . IC_k S_j, j <= k (eq 39's H, the qdd columns of eqs 27-29)
                for j in range(k + 1):
                    H[k, j] = _dot6(r[k], S[j])
                qdd[k] = 0.0
            # C + g: eqs 25-29 at qdd = 0
            _loads(mass, S, Io, hG, psi, vh, g, qd[i], qdd, fext, acc, F, tau)
            for k in range(n):
                rhs[k] = x[i, k] - tau[k]
            if _ldlt_factor(H, work) >= 0:
                return i
            # qdd = H^-1 (tau - C - g)   (eq 39)
            _ldlt_substitute(H, rhs, qdd)
            _loads(mass, S, Io, hG, psi, vh, g, qd[i], qdd, fext, acc, F, tau)
            _brackets(S, v, psi, acc, F, ICm, ICh, ICo, CS, HM, eps, eta, Phi, Psi)
            _assemble(S, psi, r, cw, eta, eps, has_hand, Phi, Psi, Dq, Dqd)
            for k in range(n):
                for j in range(n):
                    # d qdd / d q = -H^-1 d tau / d q, d qdd / d qd likewise, H^-1 = H^-1 1
                    B[k, j] = -Dq[k, j]
                    B[k, n + j] = -Dqd[k, j]
                    B[k, 2 * n + j] = 0.0
                B[k, 2 * n + k] = 1.0
            _ldlt_substitute_columns(H, B)
            for k in range(n):
                for j in range(n):
                    dq[i, k, j] = B[k, j]
                    dqd[i, k, j] = B[k, n + j]
                    dtau[i, k, j] = B[k, 2 * n + j]
        else:
            _loads(mass, S, Io, hG, psi, vh, g, qd[i], x[i], fext, acc, F, tau)
            _brackets(S, v, psi, acc, F, ICm, ICh, ICo, CS, HM, eps, eta, Phi, Psi)
            _assemble(S, psi, r, cw, eta, eps, has_hand, Phi, Psi, dq[i], dqd[i])
    return -1


# ------------------------------------------------------------------------------------------
# Public functions
# ------------------------------------------------------------------------------------------


@kernel
def _derivatives_one(floats, flags, q, qd, x, forward, dq, dqd, dtau):
    """:func:`_derivatives_batch` for one state ``(n,)`` with the arm's gravity and no hand
    load, the model taken from :func:`zrp._jit.packed_model` (``dtau`` is ``(0, 0)`` for the
    inverse dynamics).

    Returns False, with nothing promised about the outputs, when an input or a result is not
    finite or H is not positive definite: the caller then takes the checked path, which says
    what is wrong.
    """
    n = q.shape[0]
    if not inputs_in_range(q, qd, x, floats):
        return False
    u, c, d, b, mass, inertia, prismatic, distal, proximal, gravity = unpack(floats, flags, n)
    failed = _derivatives_batch(u, c, b, mass, inertia, prismatic, gravity_row(gravity, -1.0),
                                q.reshape((1, n)), qd.reshape((1, n)), x.reshape((1, n)),
                                np.empty((0, 6)), forward, dq.reshape((1, n, n)),
                                dqd.reshape((1, n, n)),
                                dtau.reshape((1, dtau.shape[0], dtau.shape[1])), 0, 1)
    return (failed < 0 and all_finite(dq.ravel()) and all_finite(dqd.ravel())
            and all_finite(dtau.ravel()))


def _no_hand(hand_wrench) -> dict:
    """A tree has frames, not one hand: its derivatives take no hand wrench."""
    if hand_wrench is not None:
        raise StateError("hand_wrench: a zrp.Robot has no hand point; its derivatives take "
                         "q, v and a (or tau) only")
    return {}


#: placeholder for the H^-1 output of a single-state inverse-dynamics call
_NO_SQUARE = np.empty((0, 0))


def _model(arm: Arm) -> tuple:
    m = model_arrays(arm)
    return m.u, m.c, m.b, m.mass, m.inertia, m.prismatic


def inverse_dynamics_derivatives(arm: Arm, q, qd, qdd, *, gravity=None,
                                 hand_wrench=None) -> tuple[np.ndarray, np.ndarray]:
    """d tau / d q and d tau / d qd of :func:`zrp.inverse_dynamics`, analytically.

    The derivatives of the star-form recursion (eqs 40-44 outward, 25-29 inward) with respect
    to every q_j and qd_j, with the joint screws' derivatives as Lie brackets (see the module
    docstring). d tau / d qdd is :func:`zrp.mass_matrix`.

    Args:
        arm, q, qd, qdd, gravity, hand_wrench: as for :func:`zrp.inverse_dynamics` (the
            wrench is applied at the hand point h and keeps its base-axes components as the
            arm moves).

    Returns:
        ``(dtau_dq, dtau_dqd)``, each ``(..., n, n)``: entry ``[..., k, j]`` is
        d tau_k / d q_j (force*length per rad, force per length, ... in the arm's units).

    Raises:
        StateError: an argument of the wrong shape, or with NaN or inf (names the argument).

    Single states: when q, qd and qdd are each a C-contiguous float64 array of shape ``(n,)`` and
    gravity and hand_wrench are left out, one compiled call checks and computes them (about
    5 us for 6 joints, against ~17 us through the general argument handling); bad values
    give the same errors either way.

    >>> import numpy as np, zrp
    >>> arm = zrp.examples.puma_type()
    >>> dq, dqd = zrp.inverse_dynamics_derivatives(arm, np.zeros(6), np.ones(6), np.zeros(6))
    >>> dq.shape, dqd.shape
    ((6, 6), (6, 6))

    A :class:`zrp.Robot` (a tree, its base fixed or floating) goes to
    :func:`zrp.tree_derivatives.inverse_dynamics_derivatives`: (q, v, a) in MuJoCo's
    coordinates, q's columns in its tangent space, ``(..., nv, nv)`` each.
    """
    if isinstance(arm, Robot):
        from .tree_derivatives import inverse_dynamics_derivatives as tree

        return tree(arm, q, qd, qdd, gravity=gravity, **_no_hand(hand_wrench))
    floats, flags, n = packed_model(arm)
    if gravity is None and hand_wrench is None and are_states(q, qd, qdd):
        dq, dqd = np.empty((n, n)), np.empty((n, n))
        if _derivatives_one(floats, flags, q, qd, qdd, False, dq, dqd, _NO_SQUARE):
            return dq, dqd
    joints = [joint_array(arm, q, "q"), joint_array(arm, qd, "qd"), joint_array(arm, qdd, "qdd")]
    batch, (q_, qd_, qdd_), g, hand = dynamics_arguments(arm, joints, gravity, hand_wrench)
    count, n = q_.shape
    dq = np.empty((count, n, n))
    dqd = np.empty((count, n, n))
    run_batch(_derivatives_batch, (*_model(arm), -g, q_, qd_, qdd_, hand, False, dq, dqd,
                                   _NO_MATRIX), count)
    return dq.reshape(batch + (n, n)), dqd.reshape(batch + (n, n))


#: placeholder for the H^-1 output of the inverse-dynamics call
_NO_MATRIX = np.empty((0, 0, 0))


def forward_dynamics_derivatives(arm: Arm, q, qd, tau, *, gravity=None, hand_wrench=None
                                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """d qdd / d q, d qdd / d qd and d qdd / d tau of :func:`zrp.forward_dynamics`.

    Eq 39 differentiated: H d qdd + d tau_ID = d tau, so d qdd / d x = -H^-1 d tau / d x
    (:func:`inverse_dynamics_derivatives` at qdd = H^-1 (tau - C - g)) and d qdd / d tau =
    H^-1, each solved with one LDL^T factorisation of H per state (the factorisation of
    :func:`zrp.forward_dynamics`).

    Args:
        arm, q, qd, tau, gravity, hand_wrench: as for :func:`zrp.forward_dynamics`.

    Returns:
        ``(dqdd_dq, dqdd_dqd, dqdd_dtau)``, each ``(..., n, n)``; entry ``[..., k, j]`` is
        d qdd_k / d x_j.

    Raises:
        StateError: wrong shapes, NaN or inf (naming the argument), or H not positive
            definite.

    Single states: when q, qd and tau are each a C-contiguous float64 array of shape ``(n,)`` and
    gravity and hand_wrench are left out, one compiled call checks and computes them (about
    6 us for 6 joints, against ~19 us through the general argument handling); bad values
    give the same errors either way.

    >>> import numpy as np, zrp
    >>> arm = zrp.examples.puma_type()
    >>> q = np.zeros(6)
    >>> _, _, Hinv = zrp.forward_dynamics_derivatives(arm, q, q, q)
    >>> bool(np.allclose(Hinv @ zrp.mass_matrix(arm, q), np.eye(6)))
    True

    A :class:`zrp.Robot` goes to :func:`zrp.tree_derivatives.forward_dynamics_derivatives`.
    """
    if isinstance(arm, Robot):
        from .tree_derivatives import forward_dynamics_derivatives as tree

        return tree(arm, q, qd, tau, gravity=gravity, **_no_hand(hand_wrench))
    floats, flags, n = packed_model(arm)
    if gravity is None and hand_wrench is None and are_states(q, qd, tau):
        dq, dqd, dtau = np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
        if _derivatives_one(floats, flags, q, qd, tau, True, dq, dqd, dtau):
            return dq, dqd, dtau
    joints = [joint_array(arm, q, "q"), joint_array(arm, qd, "qd"), joint_array(arm, tau, "tau")]
    batch, (q_, qd_, tau_), g, hand = dynamics_arguments(arm, joints, gravity, hand_wrench)
    count, n = q_.shape
    out = [np.empty((count, n, n)) for _ in range(3)]
    failed = run_batch(_derivatives_batch, (*_model(arm), -g, q_, qd_, tau_, hand, True, *out),
                       count)
    if failed >= 0:
        raise _not_positive_definite(arm, q_, failed, batch)
    return tuple(a.reshape(batch + (n, n)) for a in out)
