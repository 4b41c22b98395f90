"""The joint-torque regressor: the actuator forces as a linear function of the inertial parameters.

The Newton-Euler equations of the star form (eqs 25-29) are linear in each link's mass, first
moment and inertia once these are taken about a point fixed in the link and in axes fixed in
the link. zrp takes, for link k+1, the point of the link that coincides with the centre of joint
k at the zero position (the origin of the star vectors, eqs 17-24) and the link's zero-position
axes (the base axes at the zero position), so that

    tau(q, qd, qdd) = Y(q, qd, qdd) pi,      pi = (pi_2, ..., pi_n+1),

with, per link (Pinocchio's ``Inertia.toDynamicParameters`` order),

    pi_k+1 = [m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz],

``c = c_0,k+1`` the vector from joint k's centre to the mass centre and
``I = [I_0,k+1] + m (|c|^2 1 - c c^T)`` the inertia about joint k's centre (parallel axes).

* :func:`inertial_parameters` gives pi of an arm, ``(n, 10)``;
* :func:`regressor` gives Y, ``(..., n, 10 n)``, a compiled kernel like the dynamics;
* :func:`base_parameters` says which combinations of pi the torques can see at all (the
  identifiable or "base" parameters): a difference of two arms' parameters that lies in the
  regressor's null space changes no torque on any motion.

A hand wrench is not an inertial parameter: Y gives the torques of the free arm, and
``inverse_dynamics(..., hand_wrench=w) = Y pi - J^T w``.

>>> import numpy as np, zrp
>>> arm = zrp.examples.puma_type()
>>> q, qd, qdd = np.full(6, 0.3), np.full(6, -0.2), np.full(6, 0.5)
>>> Y = zrp.regressor(arm, q, qd, qdd)
>>> Y.shape
(6, 60)
>>> bool(np.allclose(Y @ zrp.inertial_parameters(arm).ravel(),
...                  zrp.inverse_dynamics(arm, q, qd, qdd), rtol=1e-12, atol=1e-9))
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import kernel, model_arrays, row, run_batch
from .arguments import dynamics_arguments, joint_array
from .arm import Arm
from .robot import Robot
from .spatial import cross, rotate, rotate_t, rotation

#: names of the 10 parameters of a link, in order
PARAMETER_NAMES = ("m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz")


def inertial_parameters(arm: Arm) -> np.ndarray:
    """The inertial parameters of links 2..n+1, ``(n, 10)`` (eqs 12, 13 made linear).

    Row j (link k+1 = j + 2): ``[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]``
    with c = c_0,k+1 (joint k's centre to the mass centre G_k+1) and the inertia taken about
    joint k's centre by the parallel-axis theorem, all in base axes at the zero position and
    in the arm's units (Pinocchio's ``Inertia.toDynamicParameters`` order).

    A :class:`zrp.Robot` goes to :func:`zrp.tree_derivatives.inertial_parameters` (its base
    link's row first when the base floats).
    """
    if isinstance(arm, Robot):
        from .tree_derivatives import inertial_parameters as tree

        return tree(arm)
    m = np.asarray(arm.mass, float)
    c = np.asarray(arm.c, float)
    h = m[:, None] * c
    # I_O = I_G + m (|c|^2 1 - c c^T)
    I = arm.inertia + m[:, None, None] * (  # noqa: E741
        np.einsum("ni,ni->n", c, c)[:, None, None] * np.eye(3) - np.einsum("ni,nj->nij", c, c))
    return np.column_stack([m, h, I[:, 0, 0], I[:, 0, 1], I[:, 1, 1], I[:, 0, 2], I[:, 1, 2],
                            I[:, 2, 2]])


def parameter_labels(arm: Arm) -> list[str]:
    """``"link 3 (joint 2 'elbow') I_xx"`` for each of the 10 n parameters, in order."""
    return [f"link {j + 2} (joint {j + 1} {arm.joint_names[j]!r}) {p}"
            for j in range(arm.n) for p in PARAMETER_NAMES]


# ------------------------------------------------------------------------------------------
# The kernel
# ------------------------------------------------------------------------------------------


@kernel
def _link_block(wx, wy, wz, ax, ay, az, px, py, pz, Y):
    """One link's wrench as a linear map of its parameters, in its star axes (eqs 25, 26).

    With omega*, alpha* the link's angular velocity and acceleration and a*_p the acceleration
    (minus g) of its origin p, the wrench the link needs, about p, is

        F = m a*_p + alpha* x h + omega* x (omega* x h)                    (eq 25, m a*_G)
        T = [I_p] alpha* + omega* x [I_p] omega* + h x a*_p                (eq 26 about p)

    with h = m c. Writes ``Y`` ``(6, 10)``: rows (F, T), columns the 10 parameters.
    """
    for r in range(6):
        for k in range(10):
            Y[r, k] = 0.0
    # m: F = a_p
    Y[0, 0] = px
    Y[1, 0] = py
    Y[2, 0] = pz
    # h = m c: F = ([alpha]x + [omega]x^2) h, T = -[a_p]x h (columns e_x, e_y, e_z)
    for k in range(3):
        ex = 1.0 if k == 0 else 0.0
        ey = 1.0 if k == 1 else 0.0
        ez = 1.0 if k == 2 else 0.0
        sx, sy, sz = cross(ax, ay, az, ex, ey, ez)
        vx, vy, vz = cross(wx, wy, wz, ex, ey, ez)
        tx, ty, tz = cross(wx, wy, wz, vx, vy, vz)
        Y[0, 1 + k] = sx + tx
        Y[1, 1 + k] = sy + ty
        Y[2, 1 + k] = sz + tz
        rx, ry, rz = cross(ex, ey, ez, px, py, pz)
        Y[3, 1 + k] = rx
        Y[4, 1 + k] = ry
        Y[5, 1 + k] = rz
    # I_p: [I] v = L(v) (Ixx, Ixy, Iyy, Ixz, Iyz, Izz); T = L(alpha) + [omega]x L(omega)
    # L(v) = [[vx, vy, 0, vz, 0, 0], [0, vx, vy, 0, vz, 0], [0, 0, 0, vx, vy, vz]]
    for k in range(6):
        # column k of L(alpha) and L(omega)
        if k == 0:
            lx, ly, lz, mx, my, mz = ax, 0.0, 0.0, wx, 0.0, 0.0
        elif k == 1:
            lx, ly, lz, mx, my, mz = ay, ax, 0.0, wy, wx, 0.0
        elif k == 2:
            lx, ly, lz, mx, my, mz = 0.0, ay, 0.0, 0.0, wy, 0.0
        elif k == 3:
            lx, ly, lz, mx, my, mz = az, 0.0, ax, wz, 0.0, wx
        elif k == 4:
            lx, ly, lz, mx, my, mz = 0.0, az, ay, 0.0, wz, wy
        else:
            lx, ly, lz, mx, my, mz = 0.0, 0.0, az, 0.0, 0.0, wz
        cx, cy, cz = cross(wx, wy, wz, mx, my, mz)
        Y[3, 4 + k] = lx + cx
        Y[4, 4 + k] = ly + cy
        Y[5, 4 + k] = lz + cz


@kernel
def _regressor_batch(u, b, prismatic, a_base, q, qd, qdd, out, start, stop):
    """The joint-torque regressor for the states start..stop-1.

    Outward (eqs 40-44): each link's omega*, alpha* and the acceleration a*_p of its origin
    (joint k's centre as a point of link k+1), exactly as :func:`zrp.inverse_dynamics` carries
    them. Then each link's block (:func:`_link_block`) is carried inward joint by joint as the
    reactions are (eqs 27, 28: N* = R N*, T* = R T* + lever x R N*) and projected on each
    joint's axis (eq 29), giving the link's 10 columns of the rows of joints 1..k.

    Args:
        u, b, prismatic: :class:`zrp._jit.ModelArrays` fields.
        a_base: -g, ``(N or 1, 3)``.
        q, qd, qdd: ``(N, n)``.
        out: ``(N, n, 10 n)``, written.
    """
    n = u.shape[0]
    R = np.empty((n, 9))
    L = np.empty((n, 3))
    K = np.empty((n, 9))  # per link: omega*, alpha*, a*_p
    Y = np.empty((6, 10))
    for i in range(start, stop):
        ab = row(a_base, i)
        wx = 0.0
        wy = 0.0
        wz = 0.0
        ax = 0.0
        ay = 0.0
        az = 0.0
        px = ab[0]
        py = ab[1]
        pz = ab[2]
        for j in range(n):
            ux = u[j, 0]
            uy = u[j, 1]
            uz = u[j, 2]
            if j > 0:
                # lever from joint k-1's centre to joint k's, as points of link k (eqs 20, 21)
                lx = b[j - 1, 0]
                ly = b[j - 1, 1]
                lz = b[j - 1, 2]
                if prismatic[j]:
                    lx = lx + q[i, j] * ux
                    ly = ly + q[i, j] * uy
                    lz = lz + q[i, j] * uz
                L[j - 1, 0] = lx
                L[j - 1, 1] = ly
                L[j - 1, 2] = lz
                # a*_p += alpha* x l + omega* x (omega* x l)   (eqs 42, 44)
                sx, sy, sz = cross(ax, ay, az, lx, ly, lz)
                vx, vy, vz = cross(wx, wy, wz, lx, ly, lz)
                tx, ty, tz = cross(wx, wy, wz, vx, vy, vz)
                px = px + sx + tx
                py = py + sy + ty
                pz = pz + sz + tz
            zx = qd[i, j] * ux
            zy = qd[i, j] * uy
            zz = qd[i, j] * uz
            if prismatic[j]:
                # a*_p += qdd_k u_0k + 2 omega* x qd_k u_0k   (eq 43); omega*, alpha* carry over
                cx, cy, cz = cross(wx, wy, wz, zx, zy, zz)
                px = px + qdd[i, j] * ux + 2.0 * cx
                py = py + qdd[i, j] * uy + 2.0 * cy
                pz = pz + qdd[i, j] * uz + 2.0 * cz
            else:
                Rj = rotation(math.sin(q[i, j]), math.cos(q[i, j]), ux, uy, uz)
                for m in range(9):
                    R[j, m] = Rj[m]
                # omega*_k+1 = R^T omega*_k + qd u   (eq 40)
                wx, wy, wz = rotate_t(Rj, wx, wy, wz)
                wx = wx + zx
                wy = wy + zy
                wz = wz + zz
                # alpha*_k+1 = R^T alpha*_k + qdd u + omega*_k+1 x qd u   (eq 41)
                ax, ay, az = rotate_t(Rj, ax, ay, az)
                cx, cy, cz = cross(wx, wy, wz, zx, zy, zz)
                ax = ax + qdd[i, j] * ux + cx
                ay = ay + qdd[i, j] * uy + cy
                az = az + qdd[i, j] * uz + cz
                # a*_p,k+1 = R^T a*_p,k   (eq 43)
                px, py, pz = rotate_t(Rj, px, py, pz)
            K[j, 0] = wx
            K[j, 1] = wy
            K[j, 2] = wz
            K[j, 3] = ax
            K[j, 4] = ay
            K[j, 5] = az
            K[j, 6] = px
            K[j, 7] = py
            K[j, 8] = pz
        for r in range(n):
            for c in range(10 * n):
                out[i, r, c] = 0.0
        for link in range(n):
            _link_block(K[link, 0], K[link, 1], K[link, 2], K[link, 3], K[link, 4],
                        K[link, 5], K[link, 6], K[link, 7], K[link, 8], Y)
            for col in range(10):
                fx = Y[0, col]
                fy = Y[1, col]
                fz = Y[2, col]
                tx = Y[3, col]
                ty = Y[4, col]
                tz = Y[5, col]
                for j in range(link, -1, -1):
                    # f_k = N* . u_0k or T* . u_0k   (eq 29)
                    if prismatic[j]:
                        out[i, j, 10 * link + col] = fx * u[j, 0] + fy * u[j, 1] + fz * u[j, 2]
                    else:
                        out[i, j, 10 * link + col] = tx * u[j, 0] + ty * u[j, 1] + tz * u[j, 2]
                    if j == 0:
                        break
                    # into link k's axes, about joint k-1's centre   (eqs 27, 28)
                    if not prismatic[j]:
                        fx, fy, fz = rotate(R[j], fx, fy, fz)
                        tx, ty, tz = rotate(R[j], tx, ty, tz)
                    sx, sy, sz = cross(L[j - 1, 0], L[j - 1, 1], L[j - 1, 2], fx, fy, fz)
                    tx = tx + sx
                    ty = ty + sy
                    tz = tz + sz


def regressor(arm: Arm, q, qd, qdd, *, gravity=None) -> np.ndarray:
    """The joint-torque regressor Y with ``Y @ inertial_parameters(arm).ravel() = tau``.

    The star-form Newton-Euler recursion (eqs 40-44 outward, eqs 25-29 inward) with the
    inertial parameters left out: column ``10 j + p`` is the actuator forces produced by a
    unit value of parameter p of link j + 2 (:data:`PARAMETER_NAMES`) and all others zero.
    It equals Pinocchio's ``computeJointTorqueRegressor`` on a model whose joint frames are
    base-aligned at the joint centres at the zero position.

    Args:
        arm: the arm (its inertial parameters are not read, only its kinematics).
        q, qd, qdd: ``(..., n)`` each, broadcast against each other.
        gravity: ``(3,)`` or ``(..., 3)``, default ``arm.gravity``.

    Returns:
        Y, ``(..., n, 10 n)``.

    Raises:
        StateError: an argument of the wrong shape, or with NaN or inf.

    A :class:`zrp.Robot` goes to :func:`zrp.tree_derivatives.regressor`: (q, v, a) in
    MuJoCo's coordinates, ``(..., nv, 10 (n + 1))`` with a floating base.
    """
    if isinstance(arm, Robot):
        from .tree_derivatives import regressor as tree

        return tree(arm, q, qd, qdd, gravity=gravity)
    arrays = [joint_array(arm, q, "q"), joint_array(arm, qd, "qd"), joint_array(arm, qdd, "qdd")]
    batch, (q_, qd_, qdd_), g, _ = dynamics_arguments(arm, arrays, gravity)
    m = model_arrays(arm)
    n = arm.n
    out = np.empty((q_.shape[0], n, 10 * n))
    run_batch(_regressor_batch, (m.u, m.b, m.prismatic, -g, q_, qd_, qdd_, out), q_.shape[0])
    return out.reshape(batch + (n, 10 * n))


# ------------------------------------------------------------------------------------------
# Identifiable (base) parameters
# ------------------------------------------------------------------------------------------

#: singular values below this fraction of the largest (of the column-scaled stacked
#: regressor) count as zero: round-off of the stacked matrix is ~1e-15 of it, a combination
#: seen only through a 1e-8 lever is still seen
RANK_RTOL = 1e-10


@dataclass(frozen=True)
class BaseParameters:
    """Which combinations of an arm's 10 n inertial parameters the torques depend on.

    Attributes:
        rank: number of independent combinations (base parameters).
        scale: the column scaling used, ``(10 n,)`` (norm of each regressor column over the
            states; 0 for a column no torque depends on).
        basis: ``(rank, 10 n)``, orthonormal rows spanning the identifiable combinations of the
            scaled parameters ``scale * pi``.
        independent: indices of ``rank`` parameters that are identifiable together (the first
            ones in order), the usual choice of base parameters.
        labels: :func:`parameter_labels`.
    """

    rank: int
    scale: np.ndarray
    basis: np.ndarray
    independent: tuple[int, ...]
    labels: tuple[str, ...]

    def observable(self, dpi: np.ndarray, tol: float = 1e-6) -> bool:
        """Whether a parameter change ``dpi`` (``(n, 10)`` or ``(10 n,)``) moves the torques of
        some motion: its scaled component in the identifiable row space exceeds ``tol`` of it.

        (A change of one grouped parameter, say link 2's I_zz, is observable even though part
        of it lies in the null space: only a change entirely in the null space is not.)
        """
        x = self.scale * np.asarray(dpi, float).ravel()
        norm = np.linalg.norm(x)
        return bool(norm > 0 and np.linalg.norm(self.basis @ x) > tol * norm)


def _random_states(arm: Arm, count: int, seed: int = 0) -> tuple[np.ndarray, ...]:
    """(q, qd, qdd), ``(count, n)`` each: angles uniform in [-pi, pi], prismatic values within
    the arm's size, rates and accelerations standard normal (times that size for prismatic)."""
    rng = np.random.default_rng(seed)
    n = arm.n
    size = float(np.linalg.norm(arm.b, axis=1).sum()) or 1.0
    lin = np.where(arm.prismatic, size, 1.0)
    q = rng.uniform(-np.pi, np.pi, (count, n)) * np.where(arm.prismatic, size / np.pi, 1.0)
    qd = rng.standard_normal((count, n)) * lin
    qdd = rng.standard_normal((count, n)) * lin
    return q, qd, qdd


def base_parameters(arm: Arm, *, states: int | None = None, seed: int = 0) -> BaseParameters:
    """The identifiable combinations of the inertial parameters (numerical rank of Y).

    The regressors of random states (with the arm's gravity) are stacked, each column scaled
    to unit norm (the parameters have different units), and the rank and row space are read
    from the singular values; the first ``rank`` parameters that are independent in it are
    named as the base parameters. A parameter change ``dpi`` changes the torques
    of some motion exactly when it has a component in that row space
    (:meth:`BaseParameters.observable`): say, the inertia of link 2 about any axis but joint 1's
    never does.

    Args:
        arm: the arm.
        states: how many random states to stack (default 20 + 10 n, several times what the
            rank needs).
        seed: their seed.
    """
    n = arm.n
    count = 20 + 10 * n if states is None else int(states)
    q, qd, qdd = _random_states(arm, count, seed)
    Y = regressor(arm, q, qd, qdd).reshape(-1, 10 * n)
    scale = np.linalg.norm(Y, axis=0)
    floor = RANK_RTOL * max(scale.max(initial=0.0), 1e-300)
    seen = scale > floor
    Ys = np.where(seen, Y / np.where(seen, scale, 1.0), 0.0)
    _, sv, vt = np.linalg.svd(Ys, full_matrices=False)
    rank = int((sv > RANK_RTOL * max(sv[0] if sv.size else 0.0, 1e-300)).sum())
    return BaseParameters(rank=rank, scale=np.where(seen, scale, 0.0), basis=vt[:rank],
                          independent=_independent_columns(vt[:rank]),
                          labels=tuple(parameter_labels(arm)))


def _independent_columns(basis: np.ndarray) -> tuple[int, ...]:
    """The first columns, in order, that are independent in the row space ``basis``: the
    usual base parameters (each one's own value plus the unseen ones it absorbs)."""
    kept: list[np.ndarray] = []
    out = []
    for k in range(basis.shape[1]):
        v = basis[:, k].copy()
        for e in kept:
            v -= (e @ v) * e
        norm = np.linalg.norm(v)
        if norm > 1e-8:
            kept.append(v / norm)
            out.append(k)
        if len(out) == basis.shape[0]:
            break
    return tuple(out)
