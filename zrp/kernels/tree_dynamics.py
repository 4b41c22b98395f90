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

from .._jit import in_range, kernel, row
from ..arm import MAX_MAGNITUDE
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
def rnea_state(model, q, qd, qdd, g, tau, ws):
    """tau for one state (rows of q, qd, qdd, tau; g the gravity (3,)) of the unpacked
    ``model`` (:func:`zrp.kernels.tree_model.unpack`), with the workspace ``ws`` of
    :func:`zrp.kernels.tree_model.workspace`."""
    parent, prismatic, floating, u, lever, c, mass, inertia, base, _ = model
    R, L, W, AL, A, V, F, T, WT = ws
    n = u.shape[0]
    Rb = base_motion(floating, q, qd, qdd, g, W, AL, A)
    oq = 7 if floating else 0
    ov = 6 if floating else 0
    outward_positions(prismatic, u, lever, q, oq, R, L)
    outward_motion(parent, prismatic, u, R, L, qd, qdd, ov, not floating, W, AL, A, WT)
    for j in range(n):
        link_load(c, mass, inertia, j, W, AL, A, WT, F, T, j)
    if floating:
        bc, bm, bI = base_views(base)
        link_load(bc, bm, bI, 0, W, AL, A, WT, F, T, n)
    inward_forces(parent, prismatic, u, R, L, F, T, tau, ov, not floating)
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
    model = unpack(floats, ints)  # once: taking the arrays apart costs more than a state
    ws = workspace(model[3].shape[0])
    for i in range(start, stop):
        rnea_state(model, q[i], qd[i], qdd[i], row(g, i), tau[i], ws)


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
def crba_state(model, q, H, ws, CM, CH, CI):
    """H for one state (q a row, H (nv, nv))."""
    parent, prismatic, floating, u, lever, c, mass, inertia, base, _ = model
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
    model = unpack(floats, ints)
    n = model[3].shape[0]
    ws = workspace(n)
    CM, CH, CI = composites(n)
    for i in range(start, stop):
        H[i] = 0.0
        crba_state(model, q[i], H[i], ws, CM, CH, CI)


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
    model = unpack(floats, ints)
    n = model[3].shape[0]
    ws = workspace(n)
    CM, CH, CI = composites(n)
    lam = dof_parents(ints)
    zero = np.zeros(qd.shape[1])
    bias = np.empty(qd.shape[1])
    for i in range(start, stop):
        rnea_state(model, q[i], qd[i], zero, row(g, i), bias, ws)
        H[:, :] = 0.0
        crba_state(model, q[i], H, ws, CM, CH, CI)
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
    """Work arrays of the articulated-body recursion: per link (the base link's last) the
    articulated inertia IA (6 x 6, rows and columns (omega, v): [[A, B], [B^T, C]]), the bias
    force P (moment, force), the velocity product Cv, U = IA S, D = S^T U, u = tau - S^T P,
    the spatial acceleration Ac; and scratch for one link (Ia, pa, four 3 x 3 blocks)."""
    return (np.empty((n + 1, 6, 6)), np.empty((n + 1, 6)), np.empty((n + 1, 6)),
            np.empty((n + 1, 6)), np.empty(n + 1), np.empty(n + 1), np.empty((n + 1, 6)),
            np.empty((6, 6)), np.empty(6), np.empty((4, 3, 3)))


@kernel
def spatial_inertia(c, mass, inertia, j, IA, k):
    """IA[k] := a link's spatial inertia about O (its data in row j): the moment is
    I_O omega + h x v and the force m v - h x omega, h = m c, I_O = I_G + m (|c|^2 1 - c c^T)."""
    m = mass[j]
    cx = c[j, 0]
    cy = c[j, 1]
    cz = c[j, 2]
    hx = m * cx
    hy = m * cy
    hz = m * cz
    cc = cx * cx + cy * cy + cz * cz
    X = IA[k]
    X[0, 0] = inertia[j, 0] + m * cc - hx * cx
    X[1, 1] = inertia[j, 1] + m * cc - hy * cy
    X[2, 2] = inertia[j, 2] + m * cc - hz * cz
    X[0, 1] = X[1, 0] = inertia[j, 3] - hx * cy
    X[0, 2] = X[2, 0] = inertia[j, 4] - hx * cz
    X[1, 2] = X[2, 1] = inertia[j, 5] - hy * cz
    # B = [h] and its transpose
    X[0, 3] = X[3, 0] = 0.0
    X[0, 4] = X[4, 0] = -hz
    X[0, 5] = X[5, 0] = hy
    X[1, 3] = X[3, 1] = hz
    X[1, 4] = X[4, 1] = 0.0
    X[1, 5] = X[5, 1] = -hx
    X[2, 3] = X[3, 2] = -hy
    X[2, 4] = X[4, 2] = hx
    X[2, 5] = X[5, 2] = 0.0
    for a in range(3, 6):
        for b in range(3, 6):
            X[a, b] = m if a == b else 0.0


@kernel
def rotate_block(Rj, X, r, s, Y, out, symmetric):
    """out := R X[r:r+3, s:s+3] R^T (R row major), through Y = X R^T (54m + 36a; a symmetric
    block's lower triangle is mirrored: 45m + 30a)."""
    for k in range(3):
        x0 = X[r + k, s]
        x1 = X[r + k, s + 1]
        x2 = X[r + k, s + 2]
        for b in range(3):
            Y[k, b] = x0 * Rj[3 * b] + x1 * Rj[3 * b + 1] + x2 * Rj[3 * b + 2]
    for a in range(3):
        r0 = Rj[3 * a]
        r1 = Rj[3 * a + 1]
        r2 = Rj[3 * a + 2]
        for b in range(a if symmetric else 0, 3):
            out[a, b] = r0 * Y[0, b] + r1 * Y[1, b] + r2 * Y[2, b]
    if symmetric:
        out[1, 0] = out[0, 1]
        out[2, 0] = out[0, 2]
        out[2, 1] = out[1, 2]


@kernel
def times_skew(M, lx, ly, lz, out):
    """out := M [l] for a 3 x 3 M and the cross-product matrix [l]."""
    for a in range(3):
        m0 = M[a, 0]
        m1 = M[a, 1]
        m2 = M[a, 2]
        out[a, 0] = m1 * lz - m2 * ly
        out[a, 1] = m2 * lx - m0 * lz
        out[a, 2] = m0 * ly - m1 * lx


@kernel
def inertia_to_parent(Rj, lx, ly, lz, Ia, IA, p, blocks):
    """Add to IA[p] the articulated inertia Ia (about O_j, link j's axes) seen from the
    parent: rotated block by block, then moved from O_j to O_p = O_j - L:
    A' = A - B[L] + [L]B^T - [L]C[L], B' = B + [L]C, C' = C."""
    Ar = blocks[0]
    Br = blocks[1]
    Cr = blocks[2]
    Tm = blocks[3]
    rotate_block(Rj, Ia, 0, 0, Tm, Ar, True)
    rotate_block(Rj, Ia, 0, 3, Tm, Br, False)
    rotate_block(Rj, Ia, 3, 3, Tm, Cr, True)
    X = IA[p]
    # [L] C = -(C [L])^T since both are... C symmetric, [L]^T = -[L]
    times_skew(Cr, lx, ly, lz, Tm)  # C [L]
    for a in range(3):
        for b in range(3):
            X[3 + a, 3 + b] += Cr[a, b]
            lc = -Tm[b, a]  # ([L] C)_ab
            X[a, 3 + b] += Br[a, b] + lc
            X[3 + b, a] += Br[a, b] + lc
    # [L] C [L] = -(C [L])^T [L]: times_skew of -(Tm^T)
    for a in range(3):
        for b in range(3):
            Cr[a, b] = -Tm[b, a]
    times_skew(Cr, lx, ly, lz, Tm)  # [L] C [L]
    times_skew(Br, lx, ly, lz, Cr)  # B [L]
    for a in range(3):
        for b in range(3):
            X[a, b] += Ar[a, b] - Cr[a, b] - Cr[b, a] - Tm[a, b]


@kernel
def aba_state(model, q, qd, tau, g, qdd, ws, aw):
    """qdd for one state by the articulated-body recursion (three passes), spatial vectors
    (omega, v of O) in each link's axes, gravity as the base's acceleration. Returns False
    (qdd not finished) where a joint's articulated inertia D = S^T I^A S, or the floating
    base's, is not positive: H is not positive definite there."""
    parent, prismatic, floating, u, lever, c, mass, inertia, base, _ = model
    R, L, W, AL, A, V, F, T, WT = ws
    IA, P, Cv, U, Dd, uu, Ac, Ia, pa, blocks = aw
    n = u.shape[0]
    ov = 6 if floating else 0
    outward_positions(prismatic, u, lever, q, 7 if floating else 0, R, L)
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
        if prismatic[j]:
            vx += zx
            vy += zy
            vz += zz
        else:
            wx += zx
            wy += zy
            wz += zz
        Rj = R[j]
        wx, wy, wz = rotate_t(Rj, wx, wy, wz)
        vx, vy, vz = rotate_t(Rj, vx, vy, vz)
        set3(W, j, wx, wy, wz)
        set3(V, j, vx, vy, vz)
        # c = v x (S qd): revolute (w x z, v x z), prismatic (0, w x z); R^T z = z
        a, b, d = cross(wx, wy, wz, zx, zy, zz)
        if prismatic[j]:
            Cv[j, 0] = 0.0
            Cv[j, 1] = 0.0
            Cv[j, 2] = 0.0
            Cv[j, 3] = a
            Cv[j, 4] = b
            Cv[j, 5] = d
        else:
            Cv[j, 0] = a
            Cv[j, 1] = b
            Cv[j, 2] = d
            a, b, d = cross(vx, vy, vz, zx, zy, zz)
            Cv[j, 3] = a
            Cv[j, 4] = b
            Cv[j, 5] = d
    last = n + 1 if floating else n
    for j in range(last):
        if j < n:
            spatial_inertia(c, mass, inertia, j, IA, j)
        else:
            bc, bm, bI = base_views(base)
            spatial_inertia(bc, bm, bI, 0, IA, n)
        # p = v x* (I v) = (w x n + v x f, w x f)
        X = IA[j]
        for a in range(6):
            pa[a] = (X[a, 0] * W[j, 0] + X[a, 1] * W[j, 1] + X[a, 2] * W[j, 2]
                     + X[a, 3] * V[j, 0] + X[a, 4] * V[j, 1] + X[a, 5] * V[j, 2])
        a1, b1, c1 = cross(W[j, 0], W[j, 1], W[j, 2], pa[0], pa[1], pa[2])
        a2, b2, c2 = cross(V[j, 0], V[j, 1], V[j, 2], pa[3], pa[4], pa[5])
        P[j, 0] = a1 + a2
        P[j, 1] = b1 + b2
        P[j, 2] = c1 + c2
        a1, b1, c1 = cross(W[j, 0], W[j, 1], W[j, 2], pa[3], pa[4], pa[5])
        P[j, 3] = a1
        P[j, 4] = b1
        P[j, 5] = c1
    # pass 2, inward: articulated inertias and bias forces
    for j in range(n - 1, -1, -1):
        col = 3 if prismatic[j] else 0
        ux = u[j, 0]
        uy = u[j, 1]
        uz = u[j, 2]
        X = IA[j]
        for a in range(6):
            U[j, a] = X[a, col] * ux + X[a, col + 1] * uy + X[a, col + 2] * uz
        D = U[j, col] * ux + U[j, col + 1] * uy + U[j, col + 2] * uz
        if not D > 0.0:
            return False
        Dd[j] = D
        uu[j] = tau[ov + j] - (P[j, col] * ux + P[j, col + 1] * uy + P[j, col + 2] * uz)
        p = parent[j]
        if p < 0 and not floating:
            continue
        # Ia = IA - U U^T / D, pa = P + Ia c + U u / D, about O_j in link j's axes
        for a in range(6):
            ua = U[j, a] / D
            for b in range(6):
                Ia[a, b] = X[a, b] - ua * U[j, b]
        for a in range(6):
            t = P[j, a] + U[j, a] * uu[j] / D
            for b in range(6):
                t += Ia[a, b] * Cv[j, b]
            pa[a] = t
        inertia_to_parent(R[j], L[j, 0], L[j, 1], L[j, 2], Ia, IA, p, blocks)
        fx, fy, fz, mx, my, mz = to_parent(R, L, j, pa[3], pa[4], pa[5], pa[0], pa[1], pa[2])
        P[p, 0] += mx
        P[p, 1] += my
        P[p, 2] += mz
        P[p, 3] += fx
        P[p, 4] += fy
        P[p, 5] += fz
    # pass 3, outward: accelerations a' = a - (0, g), gravity as the base's acceleration
    if floating:
        gx, gy, gz = rotate_t(Rb, g[0], g[1], g[2])
        x, y, z = rotate_t(Rb, tau[0], tau[1], tau[2])
        for a in range(6):
            for b in range(6):
                Ia[a, b] = IA[n, a, b]
        pa[0] = tau[3] - P[n, 0]
        pa[1] = tau[4] - P[n, 1]
        pa[2] = tau[5] - P[n, 2]
        pa[3] = x - P[n, 3]
        pa[4] = y - P[n, 4]
        pa[5] = z - P[n, 5]
        if not solve6(Ia, pa):
            return False
        for a in range(6):
            Ac[n, a] = pa[a]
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
        # X a_p = (R^T alpha_p, R^T (a_p + alpha_p x L)), plus c
        ex, ey, ez = cross(Ac[p, 0], Ac[p, 1], Ac[p, 2], L[j, 0], L[j, 1], L[j, 2])
        Rj = R[j]
        a1, b1, c1 = rotate_t(Rj, Ac[p, 0], Ac[p, 1], Ac[p, 2])
        a2, b2, c2 = rotate_t(Rj, Ac[p, 3] + ex, Ac[p, 4] + ey, Ac[p, 5] + ez)
        Ac[j, 0] = a1 + Cv[j, 0]
        Ac[j, 1] = b1 + Cv[j, 1]
        Ac[j, 2] = c1 + Cv[j, 2]
        Ac[j, 3] = a2 + Cv[j, 3]
        Ac[j, 4] = b2 + Cv[j, 4]
        Ac[j, 5] = c2 + Cv[j, 5]
        t = 0.0
        for a in range(6):
            t += U[j, a] * Ac[j, a]
        x = (uu[j] - t) / Dd[j]
        qdd[ov + j] = x
        col = 3 if prismatic[j] else 0
        Ac[j, col] += x * u[j, 0]
        Ac[j, col + 1] += x * u[j, 1]
        Ac[j, col + 2] += x * u[j, 2]
    if floating:
        # omega-dot is the spatial acceleration's angular part; the origin's acceleration in
        # world axes is R (a_lin + omega x v), gravity added back
        a, b, d = cross(W[n, 0], W[n, 1], W[n, 2], V[n, 0], V[n, 1], V[n, 2])
        x, y, z = rotate(Rb, Ac[n, 3] + gx + a, Ac[n, 4] + gy + b, Ac[n, 5] + gz + d)
        qdd[0] = x
        qdd[1] = y
        qdd[2] = z
        qdd[3] = Ac[n, 0]
        qdd[4] = Ac[n, 1]
        qdd[5] = Ac[n, 2]
    return True


@kernel
def solve6(M, b):
    """b := M^-1 b for the symmetric positive definite 6 x 6 M (Cholesky, in place in M);
    False if M is not positive definite."""
    for k in range(6):
        d = M[k, k]
        for m in range(k):
            d -= M[k, m] * M[k, m]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        M[k, k] = d
        for r in range(k + 1, 6):
            t = M[r, k]
            for m in range(k):
                t -= M[r, m] * M[k, m]
            M[r, k] = t / d
    for k in range(6):
        t = b[k]
        for m in range(k):
            t -= M[k, m] * b[m]
        b[k] = t / M[k, k]
    for k in range(5, -1, -1):
        t = b[k]
        for m in range(k + 1, 6):
            t -= M[m, k] * b[m]
        b[k] = t / M[k, k]
    return True


@kernel
def aba_batch(floats, ints, q, qd, tau, g, qdd, start, stop):
    """:func:`aba_state` over the states start..stop-1; the first state whose H is not
    positive definite, or -1."""
    model = unpack(floats, ints)
    n = model[3].shape[0]
    ws = workspace(n)
    aw = aba_workspace(n)
    for i in range(start, stop):
        if not aba_state(model, q[i], qd[i], tau[i], row(g, i), qdd[i], ws, aw):
            return i
    return -1


# ------------------------------------------------------------------------------------------
# single states: one compiled call checks the arguments and computes
# ------------------------------------------------------------------------------------------


@kernel
def valid_state(model, q, v, x):
    """Whether q, v and x (a, tau) are one state of the model: sizes nq, nv, nv, every value
    within :data:`zrp.arm.MAX_MAGNITUDE` (not NaN), a floating base's quaternion not zero.
    Anything else goes the general way, whose checks name the argument."""
    floating = model[2]
    n = model[3].shape[0]
    nv = n + 6 if floating else n
    if q.shape[0] != (n + 7 if floating else n) or v.shape[0] != nv or x.shape[0] != nv:
        return False
    if not (in_range(q, MAX_MAGNITUDE) and in_range(v, MAX_MAGNITUDE)
            and in_range(x, MAX_MAGNITUDE)):
        return False
    return not floating or q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6] > 1e-24


@kernel
def rnea_one(floats, ints, q, v, a, tau):
    """tau of one state with the model's gravity; False (tau untouched) if the state is not
    :func:`valid_state`."""
    model = unpack(floats, ints)
    if not valid_state(model, q, v, a):
        return False
    rnea_state(model, q, v, a, model[9], tau, workspace(model[3].shape[0]))
    return True


@kernel
def aba_one(floats, ints, q, v, tau, qdd):
    """qdd of one state by :func:`aba_state`, or False as :func:`rnea_one` (and where H is
    not positive definite: the general path says so)."""
    model = unpack(floats, ints)
    if not valid_state(model, q, v, tau):
        return False
    n = model[3].shape[0]
    return aba_state(model, q, v, tau, model[9], qdd, workspace(n), aba_workspace(n))
