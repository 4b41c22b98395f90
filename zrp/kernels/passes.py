"""The traversal every tree algorithm shares: outward and inward passes over the parent array.

Links are visited in joint order, parents before children (outward), or in reverse (inward);
row ``parent[j]`` of a work array is the parent link's, and the base link is row ``-1``, the
last row of every work array (:func:`zrp.kernels.tree_model.workspace`), so the base needs no
branch of its own. Star vectors throughout (see :mod:`zrp.kernels`): link j's vectors are in
its own zero-position axes, about its reference point O_j (joint j's centre as a point of
link j).

Joint j (axis u, from the parent link to link j, lever L from O_parent to O_j in the parent's
axes):

* revolute: link j turns by R = R(q_j, u) relative to its parent (eq 1b); star vectors of the
  parent become link j's by R^T (eq 17);
* prismatic: R = I, and O_j lies q_j u further along: L = lever + q_j u (eqs 20, 21).

Outward (:func:`outward_motion`), the paper's eqs 40-44 on a tree, with classical (not
spatial) accelerations, as the paper carries them:

  omega_j = R^T (omega_p + qd_j u)                          (revolute; prismatic: omega_p)
  alpha_j = R^T (alpha_p + qdd_j u + qd_j omega_p x u)      (revolute; prismatic: alpha_p)
  a_j     = R^T (a_p + alpha_p x L + omega_p x (omega_p x L)
                 [+ qdd_j u + 2 qd_j omega_p x u, prismatic])

Inward (:func:`inward_forces`), eqs 25-29: each link's inertia load about O_j, then the force
and moment each link receives from its children (R f, R n + L x R f), and the actuator force
tau_j = u . n_j (revolute) or u . f_j (prismatic).
"""

from __future__ import annotations

import math

from .._jit import kernel
from ..spatial import compose, cross, dot, rotate, rotate_t, rotation


@kernel
def quaternion_rotation(q, i):
    """R (row major) of the unit quaternion (w, x, y, z) = q[i:i+4], normalised first as
    MuJoCo's kinematics does."""
    w = q[i]
    x = q[i + 1]
    y = q[i + 2]
    z = q[i + 3]
    s = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    w *= s
    x *= s
    y *= s
    z *= s
    return (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w),
            2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w),
            2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y))


@kernel
def set3(a, j, x, y, z):
    a[j, 0] = x
    a[j, 1] = y
    a[j, 2] = z


@kernel
def add3(a, j, x, y, z):
    a[j, 0] += x
    a[j, 1] += y
    a[j, 2] += z


@kernel
def base_motion(floating, q, qd, qdd, g, W, AL, A):
    """The base link's row (-1) of W, AL, A, and its rotation (row major): a floating base's
    angular velocity and acceleration (base axes, q's v and a) and the acceleration of its
    origin less g in base axes; a fixed base at rest, accelerating by -g (gravity as the
    base's acceleration)."""
    n = W.shape[0] - 1
    if floating:
        Rb = quaternion_rotation(q, 3)
        set3(W, n, qd[3], qd[4], qd[5])
        set3(AL, n, qdd[3], qdd[4], qdd[5])
        x, y, z = rotate_t(Rb, qdd[0] - g[0], qdd[1] - g[1], qdd[2] - g[2])
        set3(A, n, x, y, z)
    else:
        Rb = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        set3(W, n, 0.0, 0.0, 0.0)
        set3(AL, n, 0.0, 0.0, 0.0)
        set3(A, n, -g[0], -g[1], -g[2])
    return Rb


@kernel
def outward_positions(prismatic, u, lever, q, off, R, L):
    """Joint rotations R[j] (eq 1b) and levers L[j] of the state ``q[off:]`` (joints only)."""
    for j in range(u.shape[0]):
        qj = q[off + j]
        if prismatic[j]:
            for m in range(9):
                R[j, m] = 1.0 if m % 4 == 0 else 0.0
            set3(L, j, lever[j, 0] + qj * u[j, 0], lever[j, 1] + qj * u[j, 1],
                 lever[j, 2] + qj * u[j, 2])
        else:
            Rj = rotation(math.sin(qj), math.cos(qj), u[j, 0], u[j, 1], u[j, 2])
            for m in range(9):
                R[j, m] = Rj[m]
            set3(L, j, lever[j, 0], lever[j, 1], lever[j, 2])


@kernel
def acceleration_tensor(W, AL, j, WT):
    """WT[j] := [W] = [alpha] + [omega]^2 of link j (row major), so that for two points of
    the link a_B = a_A + [W] (B - A): the two lever-arm terms of eqs 42 and 44 in one
    product (6m + 9a, then 9m + 9a per point instead of two cross products)."""
    wx = W[j, 0]
    wy = W[j, 1]
    wz = W[j, 2]
    wxy = wx * wy
    wxz = wx * wz
    wyz = wy * wz
    wxx = wx * wx
    wyy = wy * wy
    wzz = wz * wz
    WT[j, 0] = -(wyy + wzz)
    WT[j, 1] = wxy - AL[j, 2]
    WT[j, 2] = wxz + AL[j, 1]
    WT[j, 3] = wxy + AL[j, 2]
    WT[j, 4] = -(wxx + wzz)
    WT[j, 5] = wyz - AL[j, 0]
    WT[j, 6] = wxz - AL[j, 1]
    WT[j, 7] = wyz + AL[j, 0]
    WT[j, 8] = -(wxx + wyy)


@kernel
def outward_motion(parent, prismatic, u, R, L, qd, qdd, off, still, W, AL, A, WT):
    """Angular velocities W, angular accelerations AL, accelerations A of O_j (classical) and
    acceleration tensors WT of every link, from the base link's (row -1: W, AL, A set by the
    caller, WT here) outward. ``still``: the base link does not move (a fixed base), so a
    joint on it needs neither its parent's rotation nor its levers (eqs 40, 41 on link 1)."""
    n = u.shape[0]
    if not still:
        acceleration_tensor(W, AL, n, WT)
    for j in range(n):
        p = parent[j]
        ux = u[j, 0]
        uy = u[j, 1]
        uz = u[j, 2]
        rate = qd[off + j]
        acc = qdd[off + j]
        if still and p < 0:
            # on the fixed base: omega = qd u, alpha = qdd u, a = R^T a_base
            if prismatic[j]:
                set3(W, j, 0.0, 0.0, 0.0)
                set3(AL, j, 0.0, 0.0, 0.0)
                set3(A, j, A[p, 0] + acc * ux, A[p, 1] + acc * uy, A[p, 2] + acc * uz)
            else:
                set3(W, j, rate * ux, rate * uy, rate * uz)
                set3(AL, j, acc * ux, acc * uy, acc * uz)
                x, y, z = rotate_t(R[j], A[p, 0], A[p, 1], A[p, 2])
                set3(A, j, x, y, z)
            acceleration_tensor(W, AL, j, WT)
            continue
        wx = W[p, 0]
        wy = W[p, 1]
        wz = W[p, 2]
        bx = AL[p, 0]
        by = AL[p, 1]
        bz = AL[p, 2]
        lx = L[j, 0]
        ly = L[j, 1]
        lz = L[j, 2]
        # acceleration of O_j's place as a point of the parent: a_p + [W_p] L   (eqs 42, 44)
        Wp = WT[p]
        px = A[p, 0] + Wp[0] * lx + Wp[1] * ly + Wp[2] * lz
        py = A[p, 1] + Wp[3] * lx + Wp[4] * ly + Wp[5] * lz
        pz = A[p, 2] + Wp[6] * lx + Wp[7] * ly + Wp[8] * lz
        zx = rate * ux
        zy = rate * uy
        zz = rate * uz
        if prismatic[j]:
            # R = I: omega, alpha carry over; a + qdd u + 2 omega x qd u   (eq 43)
            cx, cy, cz = cross(wx, wy, wz, zx, zy, zz)
            set3(W, j, wx, wy, wz)
            set3(AL, j, bx, by, bz)
            set3(A, j, px + acc * ux + 2.0 * cx, py + acc * uy + 2.0 * cy,
                 pz + acc * uz + 2.0 * cz)
            for m in range(9):
                WT[j, m] = Wp[m]
            continue
        Rj = R[j]
        # omega_j = R^T omega_p + qd u; alpha_j = R^T alpha_p + qdd u + omega_j x qd u
        # (eqs 40, 41; R^T u = u, so R^T (omega_p x u) = (omega_j - qd u) x u)
        x, y, z = rotate_t(Rj, wx, wy, wz)
        wx = x + zx
        wy = y + zy
        wz = z + zz
        set3(W, j, wx, wy, wz)
        x, y, z = rotate_t(Rj, bx, by, bz)
        cx, cy, cz = cross(wx, wy, wz, zx, zy, zz)
        set3(AL, j, x + acc * ux + cx, y + acc * uy + cy, z + acc * uz + cz)
        x, y, z = rotate_t(Rj, px, py, pz)
        set3(A, j, x, y, z)
        acceleration_tensor(W, AL, j, WT)


@kernel
def inertia_times(I, j, x, y, z):
    """I v for the symmetric inertia row ``I[j]`` = (Ixx Iyy Izz Ixy Ixz Iyz)."""
    return (I[j, 0] * x + I[j, 3] * y + I[j, 4] * z,
            I[j, 3] * x + I[j, 1] * y + I[j, 5] * z,
            I[j, 4] * x + I[j, 5] * y + I[j, 2] * z)


@kernel
def link_load(c, mass, inertia, j, W, AL, A, WT, F, T, k):
    """Row k of F, T: the inertia load of a link (its data in row j of c, mass, inertia; its
    motion in row k of W, AL, A, WT) about O: F = m a_G with a_G = a + [W] c (eqs 25, 44;
    gravity is in a), T = [I] alpha + omega x [I] omega + c x F (eq 26, moved from G to O)."""
    wx = W[k, 0]
    wy = W[k, 1]
    wz = W[k, 2]
    bx = AL[k, 0]
    by = AL[k, 1]
    bz = AL[k, 2]
    cx = c[j, 0]
    cy = c[j, 1]
    cz = c[j, 2]
    m = mass[j]
    Wk = WT[k]
    Fx = m * (A[k, 0] + Wk[0] * cx + Wk[1] * cy + Wk[2] * cz)
    Fy = m * (A[k, 1] + Wk[3] * cx + Wk[4] * cy + Wk[5] * cz)
    Fz = m * (A[k, 2] + Wk[6] * cx + Wk[7] * cy + Wk[8] * cz)
    set3(F, k, Fx, Fy, Fz)
    hx, hy, hz = inertia_times(inertia, j, wx, wy, wz)
    ix, iy, iz = inertia_times(inertia, j, bx, by, bz)
    nx, ny, nz = cross(wx, wy, wz, hx, hy, hz)
    mx, my, mz = cross(cx, cy, cz, Fx, Fy, Fz)
    set3(T, k, ix + nx + mx, iy + ny + my, iz + nz + mz)


@kernel
def to_parent(R, L, j, fx, fy, fz, nx, ny, nz):
    """A force and moment about O_j in link j's axes, as seen by the parent about O_parent
    in its axes (eqs 27, 28): (R f, R n + L x R f)."""
    Rj = R[j]
    gx, gy, gz = rotate(Rj, fx, fy, fz)
    mx, my, mz = rotate(Rj, nx, ny, nz)
    lx, ly, lz = cross(L[j, 0], L[j, 1], L[j, 2], gx, gy, gz)
    return gx, gy, gz, mx + lx, my + ly, mz + lz


@kernel
def inward_forces(parent, prismatic, u, R, L, F, T, tau, off, still):
    """From the leaves inward: add each link's F, T (its own load, set before) to its
    parent's, and tau[off + j] = u . T_j (revolute) or u . F_j (prismatic), eq 29. The base
    link's row (-1) ends with the whole tree's load about the base origin, unless ``still``
    (a fixed base, whose load no one asks for)."""
    for j in range(u.shape[0] - 1, -1, -1):
        if prismatic[j]:
            tau[off + j] = dot(u[j, 0], u[j, 1], u[j, 2], F[j, 0], F[j, 1], F[j, 2])
        else:
            tau[off + j] = dot(u[j, 0], u[j, 1], u[j, 2], T[j, 0], T[j, 1], T[j, 2])
        p = parent[j]
        if still and p < 0:
            continue
        fx, fy, fz, nx, ny, nz = to_parent(R, L, j, F[j, 0], F[j, 1], F[j, 2], T[j, 0], T[j, 1],
                                           T[j, 2])
        add3(F, p, fx, fy, fz)
        add3(T, p, nx, ny, nz)


@kernel
def base_pose(floating, q, RA, PA, n):
    """Row n (the base link's) of the absolute rotations RA and positions PA: the free joint's
    (q[0:3], quaternion q[3:7]) or the world frame for a fixed base."""
    if floating:
        Rb = quaternion_rotation(q, 3)
        for m in range(9):
            RA[n, m] = Rb[m]
        set3(PA, n, q[0], q[1], q[2])
    else:
        for m in range(9):
            RA[n, m] = 1.0 if m % 4 == 0 else 0.0
        set3(PA, n, 0.0, 0.0, 0.0)


# ------------------------------------------------------------------------------------------
# world (base) axes: poses, joint screws and spatial motion, for the derivatives
# ------------------------------------------------------------------------------------------


@kernel
def outward_poses(parent, R, L, C, P):
    """Each link's rotation C[j] from its zero position (row major) and the place P[j] of its
    O_j, in world axes, from the base link's (row -1, set by the caller): C_j = C_p R_j,
    P_j = P_p + C_p L_j (eq 3 on the tree; eq 17 undone)."""
    for j in range(parent.shape[0]):
        p = parent[j]
        Cp = C[p]
        x, y, z = rotate(Cp, L[j, 0], L[j, 1], L[j, 2])
        set3(P, j, P[p, 0] + x, P[p, 1] + y, P[p, 2] + z)
        Cj = compose(Cp, R[j])
        for m in range(9):
            C[j, m] = Cj[m]


@kernel
def joint_component(prismatic, u, j, fx, fy, fz, nx, ny, nz):
    """The part of a force f and moment n about O_j (link j's axes) that joint j carries
    (eq 29): u . f for a prismatic joint, u . n for a revolute one."""
    if prismatic[j]:
        return dot(u[j, 0], u[j, 1], u[j, 2], fx, fy, fz)
    return dot(u[j, 0], u[j, 1], u[j, 2], nx, ny, nz)


@kernel
def set6(a, j, x):
    for m in range(6):
        a[j, m] = x[m]


@kernel
def spatial_cross(a, b):
    """a x b of two spatial motions (angular, linear; about the world origin): (a_w x b_w,
    a_w x b_v + a_v x b_w)."""
    wx, wy, wz = cross(a[0], a[1], a[2], b[0], b[1], b[2])
    x1, y1, z1 = cross(a[0], a[1], a[2], b[3], b[4], b[5])
    x2, y2, z2 = cross(a[3], a[4], a[5], b[0], b[1], b[2])
    return (wx, wy, wz, x1 + x2, y1 + y2, z1 + z2)


@kernel
def outward_spatial(parent, prismatic, u, C, P, qd, qdd, off, S, Psi, V, Acc):
    """World-axes spatial motion about the world origin, from the base link's (row -1 of V
    and Acc, set by the caller) outward: joint j's screw S (row off + j: (u, P_j x u)
    revolute, (0, u) prismatic, u = C_p u_0j), the link's velocity V_j = V_p + S qd_j
    (eq 40), psi = S x V_p (the qd_j omega* x u_0j terms of eqs 41, 43: d S / dt = -psi)
    and acceleration Acc_j = Acc_p + S qdd_j - psi qd_j (eqs 41-44 as one spatial equation;
    gravity is in the base's)."""
    for j in range(parent.shape[0]):
        p = parent[j]
        r = off + j
        ux, uy, uz = rotate(C[p], u[j, 0], u[j, 1], u[j, 2])
        if prismatic[j]:
            s = (0.0, 0.0, 0.0, ux, uy, uz)
        else:
            mx, my, mz = cross(P[j, 0], P[j, 1], P[j, 2], ux, uy, uz)
            s = (ux, uy, uz, mx, my, mz)
        set6(S, r, s)
        psi = spatial_cross(s, V[p])
        set6(Psi, r, psi)
        rate = qd[r]
        acc = qdd[r]
        for m in range(6):
            V[j, m] = V[p, m] + s[m] * rate
            Acc[j, m] = Acc[p, m] + s[m] * acc - psi[m] * rate
