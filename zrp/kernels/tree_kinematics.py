"""Kinematics of a kinematic tree: frame poses and Jacobians, centre of mass, centroidal map.

All results are in world axes (the base frame at the zero position). A frame is given to the
kernels as the link it is fixed to (``links``, -1 for the base link), its origin relative to
that link's O in the link's zero-position axes (``offsets``) and its axes (``rotations``,
row major), so every link and every named frame of :class:`zrp.Robot` is one row.

Jacobian rows: the velocity of the point, then the angular velocity, both in world axes;
columns: the velocity coordinates v (a floating base's pdot in world axes, then omega in base
axes, then the joint rates). For a joint k above the point's link, with world axis z_k and
centre o_k (eq 4a on a tree): revolute (z_k x (p - o_k), z_k), prismatic (z_k, 0).
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from ..spatial import compose, cross, rotate
from .passes import base_pose, outward_poses, outward_positions
from .tree_dynamics import rotate_inertia
from .tree_model import unpack


@kernel
def poses(model, q, RA, PA):
    """Absolute rotations RA and O positions PA of every link (rows; the base link's last)
    for the state q of the unpacked ``model``."""
    parent, prismatic, floating, u, lever, _, _, _, _, _ = model
    n = u.shape[0]
    R = np.empty((n + 1, 9))
    L = np.empty((n + 1, 3))
    outward_positions(prismatic, u, lever, q, 7 if floating else 0, R, L)
    base_pose(floating, q, RA, PA, n)
    outward_poses(parent, R, L, RA, PA)


@kernel
def frames_batch(floats, ints, links, offsets, rotations, q, Rout, pout, start, stop):
    """Rotations Rout (N, k, 9) and origins pout (N, k, 3) of k frames."""
    model = unpack(floats, ints)
    n = model[3].shape[0]
    RA = np.empty((n + 1, 9))
    PA = np.empty((n + 1, 3))
    for i in range(start, stop):
        poses(model, q[i], RA, PA)
        for f in range(links.shape[0]):
            j = links[f]
            Rf = compose(RA[j], rotations[f])
            for m in range(9):
                Rout[i, f, m] = Rf[m]
            x, y, z = rotate(RA[j], offsets[f, 0], offsets[f, 1], offsets[f, 2])
            pout[i, f, 0] = PA[j, 0] + x
            pout[i, f, 1] = PA[j, 1] + y
            pout[i, f, 2] = PA[j, 2] + z


@kernel
def point_jacobian(parent, prismatic, u, floating, RA, PA, j, px, py, pz, Jw):
    """Jw (6, nv) := the Jacobian of the point p (world) fixed to link j (-1: the base link)."""
    Jw[:, :] = 0.0
    ov = 6 if floating else 0
    k = j
    while k >= 0:
        zx, zy, zz = rotate(RA[k], u[k, 0], u[k, 1], u[k, 2])
        if prismatic[k]:
            Jw[0, ov + k] = zx
            Jw[1, ov + k] = zy
            Jw[2, ov + k] = zz
        else:
            x, y, z = cross(zx, zy, zz, px - PA[k, 0], py - PA[k, 1], pz - PA[k, 2])
            Jw[0, ov + k] = x
            Jw[1, ov + k] = y
            Jw[2, ov + k] = z
            Jw[3, ov + k] = zx
            Jw[4, ov + k] = zy
            Jw[5, ov + k] = zz
        k = parent[k]
    if floating:
        b = RA.shape[0] - 1
        for s in range(3):
            Jw[s, s] = 1.0
            # omega in base axes: column s turns about R_b e_s
            ex = RA[b, s]
            ey = RA[b, 3 + s]
            ez = RA[b, 6 + s]
            x, y, z = cross(ex, ey, ez, px - PA[b, 0], py - PA[b, 1], pz - PA[b, 2])
            Jw[0, 3 + s] = x
            Jw[1, 3 + s] = y
            Jw[2, 3 + s] = z
            Jw[3, 3 + s] = ex
            Jw[4, 3 + s] = ey
            Jw[5, 3 + s] = ez


@kernel
def jacobians_batch(floats, ints, links, offsets, q, J, start, stop):
    """Jacobians J (N, k, 6, nv) of k frame origins."""
    model = unpack(floats, ints)
    parent, prismatic, floating, u, _, _, _, _, _, _ = model
    n = u.shape[0]
    RA = np.empty((n + 1, 9))
    PA = np.empty((n + 1, 3))
    for i in range(start, stop):
        poses(model, q[i], RA, PA)
        for f in range(links.shape[0]):
            j = links[f]
            x, y, z = rotate(RA[j], offsets[f, 0], offsets[f, 1], offsets[f, 2])
            point_jacobian(parent, prismatic, u, floating, RA, PA, j, PA[j, 0] + x,
                           PA[j, 1] + y, PA[j, 2] + z, J[i, f])


@kernel
def mass_centres(model, RA, PA, G):
    """G (n + 1, 3): every link's mass centre in world coordinates (the base link's last);
    returns the whole robot's mass centre and mass."""
    _, _, _, u, _, c, mass, _, base, _ = model
    n = u.shape[0]
    total = 0.0
    sx = 0.0
    sy = 0.0
    sz = 0.0
    for j in range(n + 1):
        if j < n:
            cx, cy, cz, m = c[j, 0], c[j, 1], c[j, 2], mass[j]
        else:
            cx, cy, cz, m = base[0], base[1], base[2], base[3]
        x, y, z = rotate(RA[j], cx, cy, cz)
        G[j, 0] = PA[j, 0] + x
        G[j, 1] = PA[j, 1] + y
        G[j, 2] = PA[j, 2] + z
        total += m
        sx += m * G[j, 0]
        sy += m * G[j, 1]
        sz += m * G[j, 2]
    if total > 0.0:
        return sx / total, sy / total, sz / total, total
    return 0.0, 0.0, 0.0, 0.0


@kernel
def centroidal_batch(floats, ints, q, com, Jc, Ag, start, stop):
    """Per state: the mass centre com (N, 3), its Jacobian Jc (N, 3, nv) and the centroidal
    momentum matrix Ag (N, 6, nv): linear momentum, then angular momentum about the mass
    centre, world axes (Pinocchio's ``ccrba``). The base link counts with its mass whether the
    base floats or not."""
    model = unpack(floats, ints)
    parent, prismatic, floating, u, _, _, mass, inertia, base, _ = model
    bI = base[4:10].reshape((1, 6))
    n = u.shape[0]
    nv = Ag.shape[2]
    RA = np.empty((n + 1, 9))
    PA = np.empty((n + 1, 3))
    G = np.empty((n + 1, 3))
    Jw = np.empty((6, nv))
    for i in range(start, stop):
        poses(model, q[i], RA, PA)
        gx, gy, gz, total = mass_centres(model, RA, PA, G)
        com[i, 0] = gx
        com[i, 1] = gy
        com[i, 2] = gz
        Ag[i] = 0.0
        for j in range(n + 1):
            m = mass[j] if j < n else base[3]
            if m == 0.0 and (j == n or (inertia[j, 0] == 0.0 and inertia[j, 1] == 0.0
                                        and inertia[j, 2] == 0.0)):
                continue
            link = j if j < n else -1
            point_jacobian(parent, prismatic, u, floating, RA, PA, link, G[j, 0], G[j, 1],
                           G[j, 2], Jw)
            # the link's inertia about its mass centre in world axes: RA I RA^T
            Iw = rotate_inertia(RA[j], inertia, j) if j < n else rotate_inertia(RA[j], bI, 0)
            rx = G[j, 0] - gx
            ry = G[j, 1] - gy
            rz = G[j, 2] - gz
            for k in range(nv):
                vx = Jw[0, k]
                vy = Jw[1, k]
                vz = Jw[2, k]
                wx = Jw[3, k]
                wy = Jw[4, k]
                wz = Jw[5, k]
                if vx == 0.0 and vy == 0.0 and vz == 0.0 and wx == 0.0 and wy == 0.0 \
                        and wz == 0.0:
                    continue
                Ag[i, 0, k] += m * vx
                Ag[i, 1, k] += m * vy
                Ag[i, 2, k] += m * vz
                ax, ay, az = cross(rx, ry, rz, m * vx, m * vy, m * vz)
                Ag[i, 3, k] += Iw[0] * wx + Iw[3] * wy + Iw[4] * wz + ax
                Ag[i, 4, k] += Iw[3] * wx + Iw[1] * wy + Iw[5] * wz + ay
                Ag[i, 5, k] += Iw[4] * wx + Iw[5] * wy + Iw[2] * wz + az
        for r in range(3):
            for k in range(nv):
                Jc[i, r, k] = Ag[i, r, k] / total if total > 0.0 else 0.0

