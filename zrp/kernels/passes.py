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
def outward_motion(parent, prismatic, u, R, L, qd, qdd, off, W, AL, A):
    """Angular velocities W, angular accelerations AL and accelerations A of O_j (classical)
    of every link, from the base link's (row -1, set by the caller) outward."""
    for j in range(u.shape[0]):
        p = parent[j]
        wx = W[p, 0]
        wy = W[p, 1]
        wz = W[p, 2]
        bx = AL[p, 0]
        by = AL[p, 1]
        bz = AL[p, 2]
        lx = L[j, 0]
        ly = L[j, 1]
        lz = L[j, 2]
        # acceleration of O_j's place as a point of the parent: a_p + alpha x L + w x (w x L)
        ex, ey, ez = cross(wx, wy, wz, lx, ly, lz)
        fx, fy, fz = cross(wx, wy, wz, ex, ey, ez)
        gx, gy, gz = cross(bx, by, bz, lx, ly, lz)
        px = A[p, 0] + gx + fx
        py = A[p, 1] + gy + fy
        pz = A[p, 2] + gz + fz
        ux = u[j, 0]
        uy = u[j, 1]
        uz = u[j, 2]
        rate = qd[off + j]
        acc = qdd[off + j]
        cx, cy, cz = cross(wx, wy, wz, rate * ux, rate * uy, rate * uz)
        if prismatic[j]:
            set3(W, j, wx, wy, wz)
            set3(AL, j, bx, by, bz)
            set3(A, j, px + acc * ux + 2.0 * cx, py + acc * uy + 2.0 * cy,
                 pz + acc * uz + 2.0 * cz)
        else:
            Rj = R[j]
            x, y, z = rotate_t(Rj, wx + rate * ux, wy + rate * uy, wz + rate * uz)
            set3(W, j, x, y, z)
            x, y, z = rotate_t(Rj, bx + acc * ux + cx, by + acc * uy + cy, bz + acc * uz + cz)
            set3(AL, j, x, y, z)
            x, y, z = rotate_t(Rj, px, py, pz)
            set3(A, j, x, y, z)


@kernel
def inertia_times(I, j, x, y, z):
    """I v for the symmetric inertia row ``I[j]`` = (Ixx Iyy Izz Ixy Ixz Iyz)."""
    return (I[j, 0] * x + I[j, 3] * y + I[j, 4] * z,
            I[j, 3] * x + I[j, 1] * y + I[j, 5] * z,
            I[j, 4] * x + I[j, 5] * y + I[j, 2] * z)


@kernel
def link_load(c, mass, inertia, j, W, AL, A, F, T, k):
    """Row k of F, T: the inertia load of a link (its data in row j of c, mass, inertia; its
    motion in row k of W, AL, A) about O: F = m a_G (eq 25; gravity is in a), T = [I] alpha
    + omega x [I] omega + c x F (eq 26, moved from G to O)."""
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
    ex, ey, ez = cross(wx, wy, wz, cx, cy, cz)
    fx, fy, fz = cross(wx, wy, wz, ex, ey, ez)
    gx, gy, gz = cross(bx, by, bz, cx, cy, cz)
    Fx = m * (A[k, 0] + gx + fx)
    Fy = m * (A[k, 1] + gy + fy)
    Fz = m * (A[k, 2] + gz + fz)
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
def inward_forces(parent, prismatic, u, R, L, F, T, tau, off):
    """From the leaves inward: add each link's F, T (its own load, set before) to its
    parent's, and tau[off + j] = u . T_j (revolute) or u . F_j (prismatic), eq 29. The base
    link's row (-1) ends with the whole tree's load about the base origin."""
    for j in range(u.shape[0] - 1, -1, -1):
        if prismatic[j]:
            tau[off + j] = dot(u[j, 0], u[j, 1], u[j, 2], F[j, 0], F[j, 1], F[j, 2])
        else:
            tau[off + j] = dot(u[j, 0], u[j, 1], u[j, 2], T[j, 0], T[j, 1], T[j, 2])
        fx, fy, fz, nx, ny, nz = to_parent(R, L, j, F[j, 0], F[j, 1], F[j, 2], T[j, 0], T[j, 1],
                                           T[j, 2])
        p = parent[j]
        add3(F, p, fx, fy, fz)
        add3(T, p, nx, ny, nz)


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
