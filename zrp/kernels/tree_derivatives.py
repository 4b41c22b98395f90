"""Analytic derivatives of the inverse and forward dynamics of a tree, and its regressor.

The derivatives are those of :mod:`zrp.derivatives` (the serial arm: joint screws'
derivatives as Lie brackets, d S_k / d q_j = S_j x S_k) carried to a tree with a fixed or
floating base. Everything is in world axes about the world origin (the star vectors of eq 17
taken back to the base, :func:`zrp.kernels.passes.outward_poses`), where the brackets of
different links can be added and the inward pass is a plain sum over each subtree.

Per velocity coordinate (a "dof" r) the kernel keeps its screw S_r, the screw's rate
-psi_r (d S_r / dt = V_anchor x S_r, with V_anchor the velocity of the link the axis is
fixed in), and the motion (Vbar_r, Abar_r) of what a change of q_r does not move. A change
of q_r moves the set M(r) of links by exp(dq_r S_r) (a joint: its subtree; any base
coordinate: every link), holding v fixed; then for a link m of M(r)

    d V_m / d q_r = S_r x (V_m - Vbar_r)
    d A_m / d q_r = S_r x (A_m - Abar_r) - psibar_r x (V_m - Vbar_r),  psibar_r = S_r x Vbar_r
    d V_m / d v_r = S_r,   d A_m / d v_r = S_r x V_m - psibar_r - psi_r

(the Jacobi identity; the serial module's formulas with Vbar = the joint's own link, where
psibar = psi). With the composite inertia IC_k and the composite velocity term C_k of the
links below joint k (the serial module's B_m summed over the subtree), eq 29
tau_k = S_k . F_k differentiated gives, for k in the subtree of r (or r a base coordinate),

    d tau_k / d q_r = S_k . (IC_k eta_r - C_k psibar_r)  [+ S_k . (S_r x* F_k), k fixed in
                                                          the world: a base translation]
    d tau_k / d v_r = S_k . (C_k S_r - IC_k (psibar_r + psi_r))

with eta_r = psibar_r x Vbar_r - S_r x Abar_r; and for k an ancestor of joint r, d tau_k =
S_k . Phi_r, S_k . Psi_r with Phi_r = S_r x* F_r + IC_r eta_r - C_r psi_r (d F_r / d q_r)
and Psi_r = C_r S_r - 2 IC_r psi_r (d F_r / d v_r), which every joint above r transmits
unchanged (eqs 27, 28). Pairs on different branches are zero.

The floating base (MuJoCo's free joint, see :class:`zrp.Robot`) is six such coordinates:
the translations (0, e_i) fixed in the world (psi = 0), and the rotations about the base
axes through the base origin p, S = (R e_i, p x R e_i), fixed in the base link. Its tangent
space is MuJoCo's ``mj_integratePos``: p + dp in world axes, quat (x) exp(d omega / 2) with
d omega in base axes, which is exactly exp(dp . S_trans + d omega . S_rot) applied to every
link. What none of them moves is the translation: Vbar = (0, pdot), Abar = (0, pddot - g).

The regressor (:func:`regressor_batch`) is the star form's recursion with the inertial
parameters left out, as :func:`zrp.regressor.regressor` for an arm: each link's 6 x 10
block (eqs 25, 26 made linear) in its own axes, carried inward to every ancestor (eqs 27,
28) and projected on its axis (eq 29).
"""

from __future__ import annotations

import numpy as np

from .._jit import all_finite, in_range, kernel, row
from ..derivatives import velocity_block
from ..regressor import _link_block
from ..spatial import cross, dot, rotate
from .passes import (
    base_motion,
    joint_component,
    outward_motion,
    outward_poses,
    outward_positions,
    outward_spatial,
    quaternion_rotation,
    set3,
    set6,
    spatial_cross,
    to_parent,
)
from .tree_dynamics import (
    composites,
    crba_state,
    dof_parents,
    ltdl,
    ltdl_solve,
    rnea_state,
    rotate_inertia,
    sym_times,
)
from .tree_model import unpack, workspace

# ------------------------------------------------------------------------------------------
# small spatial algebra (6-tuples: angular then linear part)
# ------------------------------------------------------------------------------------------


@kernel
def dot6(A, i, B, j):
    """Row i of A . row j of B, 6-vectors (indexed in place: no views in the pair loops)."""
    return (A[i, 0] * B[j, 0] + A[i, 1] * B[j, 1] + A[i, 2] * B[j, 2] + A[i, 3] * B[j, 3]
            + A[i, 4] * B[j, 4] + A[i, 5] * B[j, 5])


@kernel
def cross_star(s, f):
    """s x* f for a motion s and a force f (moment, force): (s_w x n + s_v x f, s_w x f)."""
    ax, ay, az = cross(s[0], s[1], s[2], f[0], f[1], f[2])
    bx, by, bz = cross(s[3], s[4], s[5], f[3], f[4], f[5])
    cx, cy, cz = cross(s[0], s[1], s[2], f[3], f[4], f[5])
    return (ax + bx, ay + by, az + bz, cx, cy, cz)


@kernel
def inertia_motion(CM, CH, CI, k, x):
    """IC x for the spatial inertia in row k (mass, first moment h, inertia about the world
    origin) and a motion x: ([I_O] x_w + h x x_v, m x_v - h x x_w)."""
    ax, ay, az = sym_times(CI, k, x[0], x[1], x[2])
    bx, by, bz = cross(CH[k, 0], CH[k, 1], CH[k, 2], x[3], x[4], x[5])
    cx, cy, cz = cross(CH[k, 0], CH[k, 1], CH[k, 2], x[0], x[1], x[2])
    m = CM[k]
    return (ax + bx, ay + by, az + bz, m * x[3] - cx, m * x[4] - cy, m * x[5] - cz)


@kernel
def velocity_term(CS, HM, k, x):
    """C x for the composite velocity term in row k (its symmetric block CS and the
    composite momentum HM): ([CS] x_w - n_h x x_w, -2 f_h x x_w); it reads only x_w."""
    ax, ay, az = sym_times(CS, k, x[0], x[1], x[2])
    bx, by, bz = cross(HM[k, 0], HM[k, 1], HM[k, 2], x[0], x[1], x[2])
    cx, cy, cz = cross(HM[k, 3], HM[k, 4], HM[k, 5], x[0], x[1], x[2])
    return (ax - bx, ay - by, az - bz, -2.0 * cx, -2.0 * cy, -2.0 * cz)


@kernel
def velocity_term_t(CS, HM, k, s):
    """C^T s (its angular part; the linear part is zero): [CS] s_w + n_h x s_w + 2 f_h x s_v."""
    ax, ay, az = sym_times(CS, k, s[0], s[1], s[2])
    bx, by, bz = cross(HM[k, 0], HM[k, 1], HM[k, 2], s[0], s[1], s[2])
    cx, cy, cz = cross(HM[k, 3], HM[k, 4], HM[k, 5], s[3], s[4], s[5])
    return (ax + bx + 2.0 * cx, ay + by + 2.0 * cy, az + bz + 2.0 * cz)


# ------------------------------------------------------------------------------------------
# inverse dynamics derivatives
# ------------------------------------------------------------------------------------------


@kernel
def derivative_workspace(n, nv):
    """Work arrays: per link (one more row, the base's, last) C, P (pose), V, Acc (spatial
    motion), CM, CH, CI (composite inertia), CS, HM (composite velocity term and momentum),
    F (composite force); per dof S, Psi, Psb (psibar), Eta, Rr (IC S), Cw (C^T S); per joint
    Phi, Ps."""
    return (np.empty((n + 1, 9)), np.empty((n + 1, 3)), np.empty((n + 1, 6)),
            np.empty((n + 1, 6)), np.empty(n + 1), np.empty((n + 1, 3)), np.empty((n + 1, 6)),
            np.empty((n + 1, 6)), np.empty((n + 1, 6)), np.empty((n + 1, 6)),
            np.empty((nv, 6)), np.empty((nv, 6)), np.empty((nv, 6)), np.empty((nv, 6)),
            np.empty((nv, 6)), np.empty((nv, 3)), np.empty((n, 6)), np.empty((n, 6)))


@kernel
def own_link(c, mass, inertia, j, k, C, P, V, Acc, CM, CH, CI, CS, HM, F):
    """Row k of the composites set to one link's own (its data in row j; its pose and motion
    in row k): mass, first moment h = m G, [I_O] = C [I_0] C^T + m (|G|^2 1 - G G^T) (eq 2e
    moved to the world origin), momentum I V, the symmetric block of B (see the module
    docstring of :mod:`zrp.derivatives`) and the load f = I A + V x* I V (eqs 25, 26)."""
    m = mass[j]
    gx, gy, gz = rotate(C[k], c[j, 0], c[j, 1], c[j, 2])
    gx += P[k, 0]
    gy += P[k, 1]
    gz += P[k, 2]
    hx = m * gx
    hy = m * gy
    hz = m * gz
    Iw = rotate_inertia(C[k], inertia, j)
    g2 = gx * gx + gy * gy + gz * gz
    Ixx = Iw[0] + m * g2 - hx * gx
    Iyy = Iw[1] + m * g2 - hy * gy
    Izz = Iw[2] + m * g2 - hz * gz
    Ixy = Iw[3] - hx * gy
    Ixz = Iw[4] - hx * gz
    Iyz = Iw[5] - hy * gz
    CM[k] = m
    set3(CH, k, hx, hy, hz)
    CI[k, 0] = Ixx
    CI[k, 1] = Iyy
    CI[k, 2] = Izz
    CI[k, 3] = Ixy
    CI[k, 4] = Ixz
    CI[k, 5] = Iyz
    v = V[k]
    hm = inertia_motion(CM, CH, CI, k, v)
    set6(HM, k, hm)
    vh = cross_star(v, hm)
    ia = inertia_motion(CM, CH, CI, k, Acc[k])
    for e in range(6):
        F[k, e] = ia[e] + vh[e]
    velocity_block(CS, k, v[0], v[1], v[2], v[3], v[4], v[5], hx, hy, hz, Ixx, Iyy, Izz, Ixy,
                   Ixz, Iyz)


@kernel
def zero_row(a, k):
    for e in range(a.shape[1]):
        a[k, e] = 0.0


@kernel
def inward_sums(parent, CM, CH, CI, CS, HM, F):
    """From the leaves inward, add each link's composites to its parent's: in world axes
    about the world origin the inward pass of eqs 27, 28 is a plain sum."""
    for j in range(parent.shape[0] - 1, -1, -1):
        p = parent[j]
        CM[p] += CM[j]
        for e in range(3):
            CH[p, e] += CH[j, e]
        for e in range(6):
            CI[p, e] += CI[j, e]
            CS[p, e] += CS[j, e]
            HM[p, e] += HM[j, e]
            F[p, e] += F[j, e]


@kernel
def id_derivatives_state(floats, ints, q, qd, qdd, g, dq, dv, ws, dw):
    """d tau / d q (tangent) and d tau / d v of one state into ``dq``, ``dv`` (nv, nv), which
    the caller zeroes (pairs on different branches stay 0); ``ws`` from
    :func:`zrp.kernels.tree_model.workspace`, ``dw`` from :func:`derivative_workspace`."""
    parent, prismatic, floating, u, lever, c, mass, inertia, base, _ = unpack(floats, ints)
    R, L = ws[0], ws[1]
    C, P, V, Acc, CM, CH, CI, CS, HM, F, S, Psi, Psb, Eta, Rr, Cw, Phi, Ps = dw
    n = u.shape[0]
    ov = 6 if floating else 0
    outward_positions(prismatic, u, lever, q, 7 if floating else 0, R, L)
    if floating:
        Rb = quaternion_rotation(q, 3)
        for m in range(9):
            C[n, m] = Rb[m]
        set3(P, n, q[0], q[1], q[2])
        wx, wy, wz = rotate(Rb, qd[3], qd[4], qd[5])
        bx, by, bz = rotate(Rb, qdd[3], qdd[4], qdd[5])
        ex, ey, ez = cross(q[0], q[1], q[2], wx, wy, wz)
        fx, fy, fz = cross(q[0], q[1], q[2], bx, by, bz)
        hx, hy, hz = cross(qd[0], qd[1], qd[2], wx, wy, wz)
        set6(V, n, (wx, wy, wz, qd[0] + ex, qd[1] + ey, qd[2] + ez))
        set6(Acc, n, (bx, by, bz, qdd[0] - g[0] + hx + fx, qdd[1] - g[1] + hy + fy,
                      qdd[2] - g[2] + hz + fz))
        for i in range(3):
            # translations: fixed in the world, nothing rotates them
            e = (1.0 if i == 0 else 0.0, 1.0 if i == 1 else 0.0, 1.0 if i == 2 else 0.0)
            set6(S, i, (0.0, 0.0, 0.0, e[0], e[1], e[2]))
            zero_row(Psi, i)
            zero_row(Psb, i)
            zero_row(Eta, i)
            # rotations about base axis i through p: fixed in the base link
            ax = Rb[i]
            ay = Rb[3 + i]
            az = Rb[6 + i]
            mx, my, mz = cross(q[0], q[1], q[2], ax, ay, az)
            s = (ax, ay, az, mx, my, mz)
            set6(S, 3 + i, s)
            set6(Psi, 3 + i, spatial_cross(s, V[n]))
            # psibar = S x (0, pdot), eta = -S x (0, pddot - g)
            x, y, z = cross(ax, ay, az, qd[0], qd[1], qd[2])
            set6(Psb, 3 + i, (0.0, 0.0, 0.0, x, y, z))
            x, y, z = cross(ax, ay, az, qdd[0] - g[0], qdd[1] - g[1], qdd[2] - g[2])
            set6(Eta, 3 + i, (0.0, 0.0, 0.0, -x, -y, -z))
    else:
        for m in range(9):
            C[n, m] = 1.0 if m % 4 == 0 else 0.0
        set3(P, n, 0.0, 0.0, 0.0)
        zero_row(V, n)
        set6(Acc, n, (0.0, 0.0, 0.0, -g[0], -g[1], -g[2]))  # gravity as the base's
    outward_poses(parent, R, L, C, P)
    outward_spatial(parent, prismatic, u, C, P, qd, qdd, ov, S, Psi, V, Acc)
    for j in range(n):
        r = ov + j
        for e in range(6):
            Psb[r, e] = Psi[r, e]
        # eta = psi x V_j - S x A_j
        a = spatial_cross(Psi[r], V[j])
        b = spatial_cross(S[r], Acc[j])
        for e in range(6):
            Eta[r, e] = a[e] - b[e]
        own_link(c, mass, inertia, j, j, C, P, V, Acc, CM, CH, CI, CS, HM, F)
    if floating:
        bc = base[0:3].reshape((1, 3))
        own_link(bc, base[3:4], base[4:10].reshape((1, 6)), 0, n, C, P, V, Acc, CM, CH, CI,
                 CS, HM, F)
    else:
        CM[n] = 0.0
        for a_ in (CH, CI, CS, HM, F):
            zero_row(a_, n)
    inward_sums(parent, CM, CH, CI, CS, HM, F)
    # per dof: IC S and C^T S of the composite below it
    for r in range(ov + n):
        k = n if r < ov else r - ov
        s = S[r]
        set6(Rr, r, inertia_motion(CM, CH, CI, k, s))
        x, y, z = velocity_term_t(CS, HM, k, s)
        set3(Cw, r, x, y, z)
    # per joint: the columns its ancestors transmit
    for j in range(n):
        r = ov + j
        s = S[r]
        a = cross_star(s, F[j])
        b = inertia_motion(CM, CH, CI, j, Eta[r])
        d = velocity_term(CS, HM, j, Psi[r])
        for e in range(6):
            Phi[j, e] = a[e] + b[e] - d[e]
        a = velocity_term(CS, HM, j, s)
        b = inertia_motion(CM, CH, CI, j, Psi[r])
        for e in range(6):
            Ps[j, e] = a[e] - 2.0 * b[e]
    # assembly: k below (or at) r by the composite at k; k above joint r by Phi_r, Psi_r
    for k in range(n):
        ok = ov + k
        j = k
        while j >= 0:
            below(S, Psb, Psi, Eta, Rr, Cw, Phi, Ps, k, ok, ov + j, dq, dv)
            j = parent[j]
        for r in range(ov):
            below(S, Psb, Psi, Eta, Rr, Cw, Phi, Ps, k, ok, r, dq, dv)
    if floating:
        for r1 in range(6):
            for r2 in range(6):
                dq[r1, r2] = composite_q(Rr, Cw, Eta, Psb, r1, r2)
                dv[r1, r2] = composite_v(Rr, Cw, S, Psb, Psi, r1, r2)
        # a translation is fixed in the world: + S_r1 . (S_r2 x* F) for the rotations r2,
        # the whole tree's force turned with the base
        for r2 in range(3, 6):
            x, y, z = cross(S[r2, 0], S[r2, 1], S[r2, 2], F[n, 3], F[n, 4], F[n, 5])
            dq[0, r2] += x
            dq[1, r2] += y
            dq[2, r2] += z


@kernel
def composite_q(Rr, Cw, Eta, Psb, k, r):
    """S_k . (IC_k eta_r - C_k psibar_r): d tau_k / d q_r for k moved by q_r."""
    return dot6(Rr, k, Eta, r) - dot(Cw[k, 0], Cw[k, 1], Cw[k, 2], Psb[r, 0], Psb[r, 1],
                                     Psb[r, 2])


@kernel
def composite_v(Rr, Cw, S, Psb, Psi, k, r):
    """S_k . (C_k S_r - IC_k (psibar_r + psi_r)): d tau_k / d v_r for k moved by q_r."""
    return (dot(Cw[k, 0], Cw[k, 1], Cw[k, 2], S[r, 0], S[r, 1], S[r, 2])
            - dot6(Rr, k, Psb, r) - dot6(Rr, k, Psi, r))


@kernel
def below(S, Psb, Psi, Eta, Rr, Cw, Phi, Ps, k, ok, r, dq, dv):
    """The pair of joint k (dof ok) and dof r at or above it: entry (ok, r) by the
    composite at k, entry (r, ok) by the column Phi_k, Psi_k that r transmits."""
    dq[ok, r] = composite_q(Rr, Cw, Eta, Psb, ok, r)
    dv[ok, r] = composite_v(Rr, Cw, S, Psb, Psi, ok, r)
    if r != ok:
        dq[r, ok] = dot6(S, r, Phi, k)
        dv[r, ok] = dot6(S, r, Ps, k)


@kernel
def id_derivatives_batch(floats, ints, q, qd, qdd, g, dq, dv, start, stop):
    """:func:`id_derivatives_state` over the states start..stop-1 (dq, dv (N, nv, nv))."""
    n = (ints.shape[0] - 1) // 2
    nv = qd.shape[1]
    ws = workspace(n)
    dw = derivative_workspace(n, nv)
    for i in range(start, stop):
        dq[i] = 0.0
        dv[i] = 0.0
        id_derivatives_state(floats, ints, q[i], qd[i], qdd[i], row(g, i), dq[i], dv[i], ws, dw)


@kernel
def ltdl_solve_columns(H, lam, B):
    """Solve L^T D L X = B in place for every column of B at once, with
    :func:`zrp.kernels.tree_dynamics.ltdl`'s factor: the substitutions of
    :func:`~zrp.kernels.tree_dynamics.ltdl_solve` as operations on whole rows of B, so the
    columns, which are independent, run side by side."""
    n = H.shape[0]
    m = B.shape[1]
    for i in range(n - 1, -1, -1):
        j = lam[i]
        while j >= 0:
            h = H[i, j]
            for c in range(m):
                B[j, c] -= h * B[i, c]
            j = lam[j]
    for i in range(n):
        d = H[i, i]
        for c in range(m):
            B[i, c] /= d
    for i in range(n):
        j = lam[i]
        while j >= 0:
            h = H[i, j]
            for c in range(m):
                B[i, c] -= h * B[j, c]
            j = lam[j]


@kernel
def fd_derivatives_state(floats, ints, q, qd, tau, g, dq, dv, dtau, ws, dw, comp, lam, H, zero,
                         bias, qdd):
    """d qdd / d q, d qdd / d v and d qdd / d tau = H^-1 of one state: qdd = H^-1 (tau - (C +
    g)) by the paper's method (H by composite rigid bodies, C + g by the inverse dynamics at
    qdd = 0, H = L^T D L with the tree's sparsity), then eq 39 differentiated, H d qdd +
    d tau_ID = d tau: d qdd / d x = -H^-1 d tau_ID / d x at that qdd, all columns solved with
    the one factorisation. Returns False if H is not positive definite."""
    nv = qd.shape[0]
    model = unpack(floats, ints)
    rnea_state(model, q, qd, zero, g, bias, ws)
    H[:, :] = 0.0
    crba_state(model, q, H, ws, comp[0], comp[1], comp[2])
    if not ltdl(H, lam):
        return False
    for r in range(nv):
        qdd[r] = tau[r] - bias[r]
    ltdl_solve(H, lam, qdd)
    dq[:, :] = 0.0
    dv[:, :] = 0.0
    id_derivatives_state(floats, ints, q, qd, qdd, g, dq, dv, ws, dw)
    for r in range(nv):
        for c_ in range(nv):
            dq[r, c_] = -dq[r, c_]
            dv[r, c_] = -dv[r, c_]
            dtau[r, c_] = 1.0 if r == c_ else 0.0
    ltdl_solve_columns(H, lam, dq)
    ltdl_solve_columns(H, lam, dv)
    ltdl_solve_columns(H, lam, dtau)
    return True


@kernel
def fd_workspace(ints, nv):
    """The work arrays of :func:`fd_derivatives_state` after ``ws`` and ``dw``: composites,
    the parent of each dof, H, a zero acceleration, the bias forces and qdd."""
    n = (ints.shape[0] - 1) // 2
    return (composites(n), dof_parents(ints), np.empty((nv, nv)), np.zeros(nv), np.empty(nv),
            np.empty(nv))


@kernel
def fd_derivatives_batch(floats, ints, q, qd, tau, g, dq, dv, dtau, start, stop):
    """:func:`fd_derivatives_state` over the states start..stop-1. Returns the first state
    whose H is not positive definite, or -1."""
    n = (ints.shape[0] - 1) // 2
    nv = qd.shape[1]
    ws = workspace(n)
    dw = derivative_workspace(n, nv)
    comp, lam, H, zero, bias, qdd = fd_workspace(ints, nv)
    for i in range(start, stop):
        if not fd_derivatives_state(floats, ints, q[i], qd[i], tau[i], row(g, i), dq[i], dv[i],
                                    dtau[i], ws, dw, comp, lam, H, zero, bias, qdd):
            return i
    return -1


@kernel
def state_in_range(floats, ints, q, v, x, limit):
    """Whether one state (q, v and a or tau, 1-D) has the robot's sizes, every value within
    ``limit`` in magnitude (False for NaN) and, for a floating base, a non-zero quaternion:
    the checks of :func:`zrp.trees.coordinates`, in compiled code."""
    n = (ints.shape[0] - 1) // 2
    floating = ints[ints.shape[0] - 1] != 0
    nv = n + 6 * floating
    if q.shape[0] != n + 7 * floating or v.shape[0] != nv or x.shape[0] != nv:
        return False
    if not (in_range(q, limit) and in_range(v, limit) and in_range(x, limit)):
        return False
    return not floating or q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6] > 1e-24


@kernel
def derivatives_one(floats, ints, q, v, x, limit, forward, dq, dv, dtau):
    """The derivatives of one state with the robot's gravity: inverse dynamics (``forward``
    false, x = a) or forward dynamics (x = tau; ``dtau`` gets H^-1). Returns False, with
    nothing promised about the outputs, when an input or a result is not finite or H is not
    positive definite: the caller then takes the checked path, which says what is wrong."""
    if not state_in_range(floats, ints, q, v, x, limit):
        return False
    n = (ints.shape[0] - 1) // 2
    nv = v.shape[0]
    g = unpack(floats, ints)[9]
    ws = workspace(n)
    dw = derivative_workspace(n, nv)
    if forward:
        comp, lam, H, zero, bias, qdd = fd_workspace(ints, nv)
        if not fd_derivatives_state(floats, ints, q, v, x, g, dq, dv, dtau, ws, dw, comp, lam,
                                    H, zero, bias, qdd):
            return False
        if not all_finite(dtau.ravel()):
            return False
    else:
        dq[:, :] = 0.0
        dv[:, :] = 0.0
        id_derivatives_state(floats, ints, q, v, x, g, dq, dv, ws, dw)
    return all_finite(dq.ravel()) and all_finite(dv.ravel())


# ------------------------------------------------------------------------------------------
# the regressor
# ------------------------------------------------------------------------------------------


@kernel
def regressor_state(floats, ints, q, qd, qdd, g, out, ws, Y):
    """Y (nv, 10 (n + 1) for a floating base, its base link first; 10 n fixed) of one state,
    zeroed by the caller."""
    parent, prismatic, floating, u, lever, c, mass, inertia, base, _ = unpack(floats, ints)
    R, L, W, AL, A, WT = ws[0], ws[1], ws[2], ws[3], ws[4], ws[8]
    n = u.shape[0]
    ov = 6 if floating else 0
    Rb = base_motion(floating, q, qd, qdd, g, W, AL, A)
    outward_positions(prismatic, u, lever, q, 7 if floating else 0, R, L)
    outward_motion(parent, prismatic, u, R, L, qd, qdd, ov, not floating, W, AL, A, WT)
    first = 10 if floating else 0
    for link in range(n + 1 if floating else n):
        k = n if link == n else link
        _link_block(W[k, 0], W[k, 1], W[k, 2], AL[k, 0], AL[k, 1], AL[k, 2], A[k, 0], A[k, 1],
                    A[k, 2], Y)
        c0 = 0 if link == n else first + 10 * link
        for col in range(10):
            fx = Y[0, col]
            fy = Y[1, col]
            fz = Y[2, col]
            tx = Y[3, col]
            ty = Y[4, col]
            tz = Y[5, col]
            j = k if link < n else -1
            while j >= 0:
                # f_j = N* . u_0j or T* . u_0j (eq 29), then into the parent's axes (eqs 27, 28)
                out[ov + j, c0 + col] = joint_component(prismatic, u, j, fx, fy, fz, tx, ty, tz)
                fx, fy, fz, tx, ty, tz = to_parent(R, L, j, fx, fy, fz, tx, ty, tz)
                j = parent[j]
            if floating:
                x, y, z = rotate(Rb, fx, fy, fz)  # a world-axes force on the base origin
                out[0, c0 + col] = x
                out[1, c0 + col] = y
                out[2, c0 + col] = z
                out[3, c0 + col] = tx
                out[4, c0 + col] = ty
                out[5, c0 + col] = tz


@kernel
def regressor_batch(floats, ints, q, qd, qdd, g, out, start, stop):
    """:func:`regressor_state` over the states start..stop-1."""
    ws = workspace((ints.shape[0] - 1) // 2)
    Y = np.empty((6, 10))
    for i in range(start, stop):
        out[i] = 0.0
        regressor_state(floats, ints, q[i], qd[i], qdd[i], row(g, i), out[i], ws, Y)
