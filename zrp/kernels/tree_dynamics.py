"""Dynamics of a kinematic tree, fixed or floating base, built on the shared passes.

* :func:`rnea_batch`: inverse dynamics, the star-form recursion of section 3 on a tree
  (:func:`zrp.kernels.passes.outward_motion`, then each link's load and
  :func:`~zrp.kernels.passes.inward_forces`); a floating base's six components first;
* :func:`crba_batch`: the mass matrix H by composite rigid bodies (inward pass of composite
  inertias, then one column per joint carried from the joint to the base);
* :func:`paper_batch`: forward dynamics by the paper's method (section 4, eqs 39-44): H and
  C + g, then H = L^T D L, a factorisation whose L has the sparsity of the tree (an entry
  only where one joint is the other's ancestor), solved in O(n d) for depth d;
* :func:`aba_batch`: forward dynamics in O(n) by Featherstone's articulated-body recursion in
  star coordinates.

A floating base's coordinates are MuJoCo's free joint's (see :class:`zrp.Robot`): the first
three rates are the base origin's velocity in world axes, the next three the base's angular
velocity in base axes. Inside the kernels the base link moves like any link, in its own
axes; only the base's entries of tau, H and qdd are turned to world axes at the end.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import kernel, row
from ..spatial import cross, dot, rotate, rotate_t
from .passes import (
    base_motion,
    inward_forces,
    link_load,
    outward_motion,
    outward_positions,
    quaternion_rotation,
    set3,
    to_parent,
)
from .tree_model import unpack, workspace

# ------------------------------------------------------------------------------------------
# inverse dynamics
# ------------------------------------------------------------------------------------------


@kernel
def base_views(base):
    """The base link's c, mass, inertia as one-row arrays, the shapes :func:`link_load`
    reads."""
    return base[0:3].reshape((1, 3)), base[3:4], base[4:10].reshape((1, 6))


@kernel
def rnea_state(floats, ints, q, qd, qdd, g, tau, ws):
    """tau for one state (rows of q, qd, qdd, tau; g the gravity (3,)), with the workspace
    ``ws`` of :func:`zrp.kernels.tree_model.workspace`."""
    parent, prismatic, floating, u, lever, c, mass, inertia, base, _ = unpack(floats, ints)
    R, L, W, AL, A, V, F, T = ws
    n = u.shape[0]
    Rb = base_motion(floating, q, qd, qdd, g, W, AL, A)
    oq = 7 if floating else 0
    ov = 6 if floating else 0
    outward_positions(prismatic, u, lever, q, oq, R, L)
    outward_motion(parent, prismatic, u, R, L, qd, qdd, ov, W, AL, A)
    for j in range(n):
        link_load(c, mass, inertia, j, W, AL, A, F, T, j)
    if floating:
        bc, bm, bI = base_views(base)
        link_load(bc, bm, bI, 0, W, AL, A, F, T, n)
    else:
        set3(F, n, 0.0, 0.0, 0.0)
        set3(T, n, 0.0, 0.0, 0.0)
    inward_forces(parent, prismatic, u, R, L, F, T, tau, ov)
    if floating:
        x, y, z = rotate(Rb, F[n, 0], F[n, 1], F[n, 2])  # a world-axes force on the origin
        tau[0] = x
        tau[1] = y
        tau[2] = z
        tau[3] = T[n, 0]
        tau[4] = T[n, 1]
        tau[5] = T[n, 2]


@kernel
def rnea_batch(floats, ints, q, qd, qdd, g, tau, start, stop):
    """:func:`rnea_state` over the states start..stop-1 (``g``: one row or one per state)."""
    ws = workspace((ints.shape[0] - 1) // 2)
    for i in range(start, stop):
        rnea_state(floats, ints, q[i], qd[i], qdd[i], row(g, i), tau[i], ws)


# ------------------------------------------------------------------------------------------
# mass matrix
# ------------------------------------------------------------------------------------------


@kernel
def rotate_inertia(R, I, j):
    """R I R^T for the symmetric row ``I[j]`` (Ixx Iyy Izz Ixy Ixz Iyz), as such a row."""
    a00 = R[0] * I[j, 0] + R[1] * I[j, 3] + R[2] * I[j, 4]
    a01 = R[0] * I[j, 3] + R[1] * I[j, 1] + R[2] * I[j, 5]
    a02 = R[0] * I[j, 4] + R[1] * I[j, 5] + R[2] * I[j, 2]
    a10 = R[3] * I[j, 0] + R[4] * I[j, 3] + R[5] * I[j, 4]
    a11 = R[3] * I[j, 3] + R[4] * I[j, 1] + R[5] * I[j, 5]
    a12 = R[3] * I[j, 4] + R[4] * I[j, 5] + R[5] * I[j, 2]
    a20 = R[6] * I[j, 0] + R[7] * I[j, 3] + R[8] * I[j, 4]
    a21 = R[6] * I[j, 3] + R[7] * I[j, 1] + R[8] * I[j, 5]
    a22 = R[6] * I[j, 4] + R[7] * I[j, 5] + R[8] * I[j, 2]
    return (a00 * R[0] + a01 * R[1] + a02 * R[2],
            a10 * R[3] + a11 * R[4] + a12 * R[5],
            a20 * R[6] + a21 * R[7] + a22 * R[8],
            a00 * R[3] + a01 * R[4] + a02 * R[5],
            a00 * R[6] + a01 * R[7] + a02 * R[8],
            a10 * R[6] + a11 * R[7] + a12 * R[8])


@kernel
def add_shifted(m, hx, hy, hz, lx, ly, lz, I, k, J):
    """Add to I[k] the inertia J (a 6-tuple about a point O, axes of I[k]) of a body of mass m
    and first moment h about O, moved to the point O - L: J + m (|L|^2 1 - L L^T)
    + 2 (h . L) 1 - (h L^T + L h^T)."""
    ll = lx * lx + ly * ly + lz * lz
    hl = 2.0 * (hx * lx + hy * ly + hz * lz)
    I[k, 0] += J[0] + m * (ll - lx * lx) + hl - 2.0 * hx * lx
    I[k, 1] += J[1] + m * (ll - ly * ly) + hl - 2.0 * hy * ly
    I[k, 2] += J[2] + m * (ll - lz * lz) + hl - 2.0 * hz * lz
    I[k, 3] += J[3] - m * lx * ly - (hx * ly + lx * hy)
    I[k, 4] += J[4] - m * lx * lz - (hx * lz + lx * hz)
    I[k, 5] += J[5] - m * ly * lz - (hy * lz + ly * hz)


@kernel
def own_composite(c, mass, inertia, j, CM, CH, CI, k):
    """Row k of the composite inertias (mass CM, first moment CH about O, inertia CI about
    O) set to one link's own (its data in row j)."""
    m = mass[j]
    CM[k] = m
    set3(CH, k, m * c[j, 0], m * c[j, 1], m * c[j, 2])
    for e in range(6):
        CI[k, e] = 0.0
    add_shifted(m, 0.0, 0.0, 0.0, -c[j, 0], -c[j, 1], -c[j, 2], CI, k,
                (inertia[j, 0], inertia[j, 1], inertia[j, 2], inertia[j, 3], inertia[j, 4],
                 inertia[j, 5]))


@kernel
def inward_composites(parent, R, L, n, CM, CH, CI):
    """From the leaves inward, add each link's composite inertia to its parent's (about the
    parent's O, in its axes): the composite rigid bodies of Featherstone's CRBA."""
    for j in range(n - 1, -1, -1):
        p = parent[j]
        Rj = R[j]
        m = CM[j]
        hx, hy, hz = rotate(Rj, CH[j, 0], CH[j, 1], CH[j, 2])
        J = rotate_inertia(Rj, CI, j)
        lx = L[j, 0]
        ly = L[j, 1]
        lz = L[j, 2]
        add_shifted(m, hx, hy, hz, lx, ly, lz, CI, p, J)
        CM[p] += m
        CH[p, 0] += hx + m * lx
        CH[p, 1] += hy + m * ly
        CH[p, 2] += hz + m * lz


@kernel
def sym_times(I, k, x, y, z):
    """I[k] v for a symmetric row (Ixx Iyy Izz Ixy Ixz Iyz)."""
    return (I[k, 0] * x + I[k, 3] * y + I[k, 4] * z,
            I[k, 3] * x + I[k, 1] * y + I[k, 5] * z,
            I[k, 4] * x + I[k, 5] * y + I[k, 2] * z)


@kernel
def crba_state(floats, ints, q, H, ws, CM, CH, CI):
    """H for one state (q a row, H (nv, nv))."""
    parent, prismatic, floating, u, lever, c, mass, inertia, base, _ = unpack(floats, ints)
    R, L = ws[0], ws[1]
    n = u.shape[0]
    ov = 6 if floating else 0
    outward_positions(prismatic, u, lever, q, 7 if floating else 0, R, L)
    for j in range(n):
        own_composite(c, mass, inertia, j, CM, CH, CI, j)
    if floating:
        bc, bm, bI = base_views(base)
        own_composite(bc, bm, bI, 0, CM, CH, CI, n)
    else:
        CM[n] = 0.0
        for e in range(6):
            CI[n, e] = 0.0
        set3(CH, n, 0.0, 0.0, 0.0)
    inward_composites(parent, R, L, n, CM, CH, CI)
    if floating:
        Rb = quaternion_rotation(q, 3)
    else:
        Rb = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    for j in range(n):
        ux = u[j, 0]
        uy = u[j, 1]
        uz = u[j, 2]
        # the momentum (p, l) of the composite body j moving with joint j's unit rate
        if prismatic[j]:
            px = CM[j] * ux
            py = CM[j] * uy
            pz = CM[j] * uz
            lx, ly, lz = cross(CH[j, 0], CH[j, 1], CH[j, 2], ux, uy, uz)
            H[ov + j, ov + j] = dot(ux, uy, uz, px, py, pz)
        else:
            px, py, pz = cross(ux, uy, uz, CH[j, 0], CH[j, 1], CH[j, 2])
            lx, ly, lz = sym_times(CI, j, ux, uy, uz)
            H[ov + j, ov + j] = dot(ux, uy, uz, lx, ly, lz)
        k = j
        while True:
            px, py, pz, lx, ly, lz = to_parent(R, L, k, px, py, pz, lx, ly, lz)
            k = parent[k]
            if k < 0:
                break
            if prismatic[k]:
                h = dot(u[k, 0], u[k, 1], u[k, 2], px, py, pz)
            else:
                h = dot(u[k, 0], u[k, 1], u[k, 2], lx, ly, lz)
            H[ov + k, ov + j] = h
            H[ov + j, ov + k] = h
        if floating:
            x, y, z = rotate(Rb, px, py, pz)
            col = (x, y, z, lx, ly, lz)
            for r in range(6):
                H[r, ov + j] = col[r]
                H[ov + j, r] = col[r]
    if floating:
        m = CM[n]
        hx = CH[n, 0]
        hy = CH[n, 1]
        hz = CH[n, 2]
        for r in range(3):
            for s in range(3):
                H[r, s] = m if r == s else 0.0
        # d(R p)/d omega = R (-[h]): column s is R (e_s x h)
        for s in range(3):
            ex = 1.0 if s == 0 else 0.0
            ey = 1.0 if s == 1 else 0.0
            ez = 1.0 if s == 2 else 0.0
            cx, cy, cz = cross(ex, ey, ez, hx, hy, hz)
            x, y, z = rotate(Rb, cx, cy, cz)
            H[0, 3 + s] = x
            H[1, 3 + s] = y
            H[2, 3 + s] = z
            H[3 + s, 0] = x
            H[3 + s, 1] = y
            H[3 + s, 2] = z
        H[3, 3] = CI[n, 0]
        H[4, 4] = CI[n, 1]
        H[5, 5] = CI[n, 2]
        H[3, 4] = H[4, 3] = CI[n, 3]
        H[3, 5] = H[5, 3] = CI[n, 4]
        H[4, 5] = H[5, 4] = CI[n, 5]


@kernel
def composites(n):
    """Work arrays of the composite inertias: mass, first moment, inertia (rows as in
    :func:`zrp.kernels.tree_model.workspace`)."""
    return np.empty(n + 1), np.empty((n + 1, 3)), np.empty((n + 1, 6))


@kernel
def crba_batch(floats, ints, q, H, start, stop):
    """:func:`crba_state` over the states start..stop-1; H (N, nv, nv), zeroed first (an entry
    between joints on different branches is 0)."""
    n = (ints.shape[0] - 1) // 2
    ws = workspace(n)
    CM, CH, CI = composites(n)
    for i in range(start, stop):
        H[i] = 0.0
        crba_state(floats, ints, q[i], H[i], ws, CM, CH, CI)


# ------------------------------------------------------------------------------------------
# forward dynamics: the paper's method (H, C + g, a factorisation that keeps the sparsity)
# ------------------------------------------------------------------------------------------


@kernel
def dof_parents(ints):
    """The parent of every velocity coordinate: a floating base's six form a chain (each the
    one before), a joint's parent is its parent joint's coordinate (the last base one for a
    root joint)."""
    parent = ints[0:(ints.shape[0] - 1) // 2]
    floating = ints[ints.shape[0] - 1] != 0
    n = parent.shape[0]
    ov = 6 if floating else 0
    lam = np.empty(n + ov, dtype=np.int64)
    for r in range(ov):
        lam[r] = r - 1
    for j in range(n):
        lam[ov + j] = ov + parent[j] if parent[j] >= 0 else ov - 1
    return lam


@kernel
def ltdl(H, lam):
    """H = L^T D L in place (Featherstone's LTDL): L unit lower triangular below the diagonal,
    D on it; only entries (k, i) with i an ancestor of k are touched, so the factor keeps the
    tree's sparsity. Returns False if a pivot is not positive (H not positive definite)."""
    for k in range(H.shape[0] - 1, -1, -1):
        if not H[k, k] > 0.0:
            return False
        i = lam[k]
        while i >= 0:
            a = H[k, i] / H[k, k]
            j = i
            while j >= 0:
                H[i, j] -= a * H[k, j]
                j = lam[j]
            H[k, i] = a
            i = lam[i]
    return True


@kernel
def ltdl_solve(H, lam, x):
    """Solve L^T D L x = b in place (x holds b), with :func:`ltdl`'s factor."""
    n = H.shape[0]
    for i in range(n - 1, -1, -1):
        j = lam[i]
        while j >= 0:
            x[j] -= H[i, j] * x[i]
            j = lam[j]
    for i in range(n):
        x[i] /= H[i, i]
    for i in range(n):
        j = lam[i]
        while j >= 0:
            x[i] -= H[i, j] * x[j]
            j = lam[j]


@kernel
def paper_batch(floats, ints, q, qd, tau, g, qdd, H, start, stop):
    """qdd = H^-1 (tau - (C + g)) for the states start..stop-1 (section 4): C + g by the
    inverse dynamics at qdd = 0, H by :func:`crba_state`, solved with :func:`ltdl`. ``H`` is a
    work array (nv, nv). Returns the first state whose H is not positive definite, or -1."""
    n = (ints.shape[0] - 1) // 2
    ws = workspace(n)
    CM, CH, CI = composites(n)
    lam = dof_parents(ints)
    zero = np.zeros(qd.shape[1])
    bias = np.empty(qd.shape[1])
    for i in range(start, stop):
        rnea_state(floats, ints, q[i], qd[i], zero, row(g, i), bias, ws)
        H[:, :] = 0.0
        crba_state(floats, ints, q[i], H, ws, CM, CH, CI)
        if not ltdl(H, lam):
            return i
        for r in range(bias.shape[0]):
            qdd[i, r] = tau[i, r] - bias[r]
        ltdl_solve(H, lam, qdd[i])
    return -1


# ------------------------------------------------------------------------------------------
# forward dynamics: the articulated-body recursion
# ------------------------------------------------------------------------------------------


@kernel
def aba_workspace(n):
    """Articulated inertias (rows of 21: the 6 x 6 symmetric blocks A = omega-omega (6),
    B = omega-v (9, row major), C = v-v (6)), bias forces P (6: moment, force), velocity
    products Cv (6), U = I^A S (6), D, u, spatial accelerations Ac (6), one row per link and
    the base's last."""
    return (np.empty((n + 1, 21)), np.empty((n + 1, 6)), np.empty((n + 1, 6)),
            np.empty((n + 1, 6)), np.empty(n + 1), np.empty(n + 1), np.empty((n + 1, 6)))


@kernel
def spatial_inertia(c, mass, inertia, j, IA, k):
    """Row k of IA set to a link's spatial inertia about O (its data in row j): A = I_O,
    B = [h] (h = m c: the moment of a force... n = I_O omega + h x v), C = m 1."""
    m = mass[j]
    hx = m * c[j, 0]
    hy = m * c[j, 1]
    hz = m * c[j, 2]
    # I_O = I_G + m (|c|^2 1 - c c^T)
    cc = c[j, 0] * c[j, 0] + c[j, 1] * c[j, 1] + c[j, 2] * c[j, 2]
    IA[k, 0] = inertia[j, 0] + m * cc - hx * c[j, 0]
    IA[k, 1] = inertia[j, 1] + m * cc - hy * c[j, 1]
    IA[k, 2] = inertia[j, 2] + m * cc - hz * c[j, 2]
    IA[k, 3] = inertia[j, 3] - hx * c[j, 1]
    IA[k, 4] = inertia[j, 4] - hx * c[j, 2]
    IA[k, 5] = inertia[j, 5] - hy * c[j, 2]
    # B = [h]: n gets h x v
    IA[k, 6] = 0.0
    IA[k, 7] = -hz
    IA[k, 8] = hy
    IA[k, 9] = hz
    IA[k, 10] = 0.0
    IA[k, 11] = -hx
    IA[k, 12] = -hy
    IA[k, 13] = hx
    IA[k, 14] = 0.0
    IA[k, 15] = m
    IA[k, 16] = m
    IA[k, 17] = m
    IA[k, 18] = 0.0
    IA[k, 19] = 0.0
    IA[k, 20] = 0.0


@kernel
def sym6(I, k, a, b):
    """Entry (a, b) of the 6 x 6 symmetric matrix in row k of I (see :func:`aba_workspace`)."""
    if a < 3 and b < 3:
        if a == b:
            return I[k, a]
        return I[k, 2 + a + b] if a + b < 3 else I[k, 5]
    if a >= 3 and b >= 3:
        a -= 3
        b -= 3
        if a == b:
            return I[k, 15 + a]
        return I[k, 17 + a + b] if a + b < 3 else I[k, 20]
    if a < 3:
        return I[k, 6 + 3 * a + b - 3]
    return I[k, 6 + 3 * b + a - 3]


@kernel
def times6(I, k, x):
    """I[k] x for a 6-vector x (omega, v) -> (moment, force)."""
    out = np.empty(6)
    for a in range(6):
        s = 0.0
        for b in range(6):
            s += sym6(I, k, a, b) * x[b]
        out[a] = s
    return out


@kernel
def aba_state(floats, ints, q, qd, tau, g, qdd, ws, aw):
    """qdd for one state by the articulated-body recursion (three passes)."""
    parent, prismatic, floating, u, lever, c, mass, inertia, base, _ = unpack(floats, ints)
    R, L, W, AL, A, V, F, T = ws
    IA, P, Cv, U, Dd, uu, Ac = aw
    n = u.shape[0]
    oq = 7 if floating else 0
    ov = 6 if floating else 0
    outward_positions(prismatic, u, lever, q, oq, R, L)
    # pass 1, outward: velocities (W angular, V of O), velocity products, bias forces
    if floating:
        Rb = quaternion_rotation(q, 3)
        set3(W, n, qd[3], qd[4], qd[5])
        x, y, z = rotate_t(Rb, qd[0], qd[1], qd[2])
        set3(V, n, x, y, z)
    else:
        Rb = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        set3(W, n, 0.0, 0.0, 0.0)
        set3(V, n, 0.0, 0.0, 0.0)
    for j in range(n):
        p = parent[j]
        wx = W[p, 0]
        wy = W[p, 1]
        wz = W[p, 2]
        ex, ey, ez = cross(wx, wy, wz, L[j, 0], L[j, 1], L[j, 2])
        vx = V[p, 0] + ex
        vy = V[p, 1] + ey
        vz = V[p, 2] + ez
        rate = qd[ov + j]
        zx = rate * u[j, 0]
        zy = rate * u[j, 1]
        zz = rate * u[j, 2]
        Rj = R[j]
        if prismatic[j]:
            vx += zx
            vy += zy
            vz += zz
        else:
            wx += zx
            wy += zy
            wz += zz
        wx, wy, wz = rotate_t(Rj, wx, wy, wz)
        vx, vy, vz = rotate_t(Rj, vx, vy, vz)
        set3(W, j, wx, wy, wz)
        set3(V, j, vx, vy, vz)
        # c = v x (S qd): revolute (w x z, v x z), prismatic (0, w x z); z is unchanged by R^T
        if prismatic[j]:
            Cv[j, 0] = 0.0
            Cv[j, 1] = 0.0
            Cv[j, 2] = 0.0
            a, b, d = cross(wx, wy, wz, zx, zy, zz)
            Cv[j, 3] = a
            Cv[j, 4] = b
            Cv[j, 5] = d
        else:
            a, b, d = cross(wx, wy, wz, zx, zy, zz)
            Cv[j, 0] = a
            Cv[j, 1] = b
            Cv[j, 2] = d
            a, b, d = cross(vx, vy, vz, zx, zy, zz)
            Cv[j, 3] = a
            Cv[j, 4] = b
            Cv[j, 5] = d
    for j in range(n + 1):
        if j < n:
            spatial_inertia(c, mass, inertia, j, IA, j)
        elif floating:
            bc, bm, bI = base_views(base)
            spatial_inertia(bc, bm, bI, 0, IA, n)
        else:
            continue
        # p = v x* (I v): (w x n + v x f, w x f)
        vel = np.array([W[j, 0], W[j, 1], W[j, 2], V[j, 0], V[j, 1], V[j, 2]])
        h = times6(IA, j, vel)
        a1, b1, c1 = cross(W[j, 0], W[j, 1], W[j, 2], h[0], h[1], h[2])
        a2, b2, c2 = cross(V[j, 0], V[j, 1], V[j, 2], h[3], h[4], h[5])
        P[j, 0] = a1 + a2
        P[j, 1] = b1 + b2
        P[j, 2] = c1 + c2
        a1, b1, c1 = cross(W[j, 0], W[j, 1], W[j, 2], h[3], h[4], h[5])
        P[j, 3] = a1
        P[j, 4] = b1
        P[j, 5] = c1
    # pass 2, inward: articulated inertias and bias forces
    for j in range(n - 1, -1, -1):
        col = 3 if prismatic[j] else 0
        for a in range(6):
            U[j, a] = (sym6(IA, j, a, col) * u[j, 0] + sym6(IA, j, a, col + 1) * u[j, 1]
                       + sym6(IA, j, a, col + 2) * u[j, 2])
        D = U[j, col] * u[j, 0] + U[j, col + 1] * u[j, 1] + U[j, col + 2] * u[j, 2]
        Dd[j] = D
        uu[j] = tau[ov + j] - (P[j, col] * u[j, 0] + P[j, col + 1] * u[j, 1]
                               + P[j, col + 2] * u[j, 2])
        p = parent[j]
        if p < 0 and not floating:
            continue
        # Ia = IA - U U^T / D, pa = P + Ia c + U u / D, both about O_j in link j's axes
        Ia = np.empty((6, 6))
        for a in range(6):
            for b in range(6):
                Ia[a, b] = sym6(IA, j, a, b) - U[j, a] * U[j, b] / D
        pa = np.empty(6)
        for a in range(6):
            s = P[j, a] + U[j, a] * uu[j] / D
            for b in range(6):
                s += Ia[a, b] * Cv[j, b]
            pa[a] = s
        # to the parent: rotate (R X R^T per block), then move from O_j to O_p (lever L):
        # A' = A - B[L] + [L]B^T - [L]C[L], B' = B + [L]C, C' = C
        Rj = R[j]
        Rm = np.empty((3, 3))
        for a in range(3):
            for b in range(3):
                Rm[a, b] = Rj[3 * a + b]
        Ar = Rm @ Ia[0:3, 0:3] @ Rm.T
        Br = Rm @ Ia[0:3, 3:6] @ Rm.T
        Cr = Rm @ Ia[3:6, 3:6] @ Rm.T
        Lx = np.array([[0.0, -L[j, 2], L[j, 1]], [L[j, 2], 0.0, -L[j, 0]],
                       [-L[j, 1], L[j, 0], 0.0]])
        Ap = Ar - Br @ Lx + Lx @ Br.T - Lx @ Cr @ Lx
        Bp = Br + Lx @ Cr
        IA[p, 0] += Ap[0, 0]
        IA[p, 1] += Ap[1, 1]
        IA[p, 2] += Ap[2, 2]
        IA[p, 3] += 0.5 * (Ap[0, 1] + Ap[1, 0])
        IA[p, 4] += 0.5 * (Ap[0, 2] + Ap[2, 0])
        IA[p, 5] += 0.5 * (Ap[1, 2] + Ap[2, 1])
        for a in range(3):
            for b in range(3):
                IA[p, 6 + 3 * a + b] += Bp[a, b]
        IA[p, 15] += Cr[0, 0]
        IA[p, 16] += Cr[1, 1]
        IA[p, 17] += Cr[2, 2]
        IA[p, 18] += 0.5 * (Cr[0, 1] + Cr[1, 0])
        IA[p, 19] += 0.5 * (Cr[0, 2] + Cr[2, 0])
        IA[p, 20] += 0.5 * (Cr[1, 2] + Cr[2, 1])
        fx, fy, fz, mx, my, mz = to_parent(R, L, j, pa[3], pa[4], pa[5], pa[0], pa[1], pa[2])
        P[p, 0] += mx
        P[p, 1] += my
        P[p, 2] += mz
        P[p, 3] += fx
        P[p, 4] += fy
        P[p, 5] += fz
    # pass 3, outward: accelerations (spatial, gravity as the base's: a' = a - (0, g))
    if floating:
        gx, gy, gz = rotate_t(Rb, g[0], g[1], g[2])
        M6 = np.empty((6, 6))
        for a in range(6):
            for b in range(6):
                M6[a, b] = sym6(IA, n, a, b)
        x, y, z = rotate_t(Rb, tau[0], tau[1], tau[2])
        rhs = np.array([tau[3] - P[n, 0], tau[4] - P[n, 1], tau[5] - P[n, 2],
                        x - P[n, 3], y - P[n, 4], z - P[n, 5]])
        ab = np.linalg.solve(M6, rhs)
        for a in range(6):
            Ac[n, a] = ab[a]
    else:
        gx = gy = gz = 0.0
        Ac[n, 0] = 0.0
        Ac[n, 1] = 0.0
        Ac[n, 2] = 0.0
        Ac[n, 3] = -g[0]
        Ac[n, 4] = -g[1]
        Ac[n, 5] = -g[2]
    for j in range(n):
        p = parent[j]
        # X a_p: (R^T alpha_p, R^T (a_p + alpha_p x L))
        ex, ey, ez = cross(Ac[p, 0], Ac[p, 1], Ac[p, 2], L[j, 0], L[j, 1], L[j, 2])
        Rj = R[j]
        a1, b1, c1 = rotate_t(Rj, Ac[p, 0], Ac[p, 1], Ac[p, 2])
        a2, b2, c2 = rotate_t(Rj, Ac[p, 3] + ex, Ac[p, 4] + ey, Ac[p, 5] + ez)
        acc = (a1 + Cv[j, 0], b1 + Cv[j, 1], c1 + Cv[j, 2], a2 + Cv[j, 3], b2 + Cv[j, 4],
               c2 + Cv[j, 5])
        s = 0.0
        for a in range(6):
            s += U[j, a] * acc[a]
        x = (uu[j] - s) / Dd[j]
        qdd[ov + j] = x
        col = 3 if prismatic[j] else 0
        for a in range(6):
            Ac[j, a] = acc[a]
        Ac[j, col] += x * u[j, 0]
        Ac[j, col + 1] += x * u[j, 1]
        Ac[j, col + 2] += x * u[j, 2]
    if floating:
        # omega-dot is the spatial acceleration's angular part; the origin's acceleration in
        # world axes is R (a_lin + omega x v) with gravity added back
        a, b, d = cross(W[n, 0], W[n, 1], W[n, 2], V[n, 0], V[n, 1], V[n, 2])
        x, y, z = rotate(Rb, Ac[n, 3] + gx + a, Ac[n, 4] + gy + b, Ac[n, 5] + gz + d)
        qdd[0] = x
        qdd[1] = y
        qdd[2] = z
        qdd[3] = Ac[n, 0]
        qdd[4] = Ac[n, 1]
        qdd[5] = Ac[n, 2]
    _ = math


@kernel
def aba_batch(floats, ints, q, qd, tau, g, qdd, start, stop):
    """:func:`aba_state` over the states start..stop-1."""
    n = (ints.shape[0] - 1) // 2
    ws = workspace(n)
    aw = aba_workspace(n)
    for i in range(start, stop):
        aba_state(floats, ints, q[i], qd[i], tau[i], row(g, i), qdd[i], ws, aw)
