"""Derivatives of the dynamics, the regressor and inertial parameters of whole robots (trees).

``zrp.inverse_dynamics_derivatives``, ``zrp.forward_dynamics_derivatives``, ``zrp.regressor``
and ``zrp.inertial_parameters`` take a :class:`zrp.Robot` as well as a :class:`zrp.Arm`; for a
robot they come here. Coordinates are MuJoCo's (see :class:`zrp.Robot`), and derivatives
with respect to q are in the tangent space: nv columns, q perturbed as MuJoCo's
``mj_integratePos`` does (joints: q_j + dq_j; a floating base: position + dp in world axes,
quaternion (x) exp(d omega / 2) with d omega in base axes). So ``dtau_dq`` is MuJoCo's
``mjd_inverseFD`` DfDq transposed (MuJoCo stores the derivative of f_i with respect to q_j at
[j, i]).

Pinocchio's free flyer (q = [p, quaternion x y z w, joints], v = [R^T pdot, omega, qd]) has
another tangent: it perturbs q by q * exp6(dv_lin, d omega), which moves the base origin by
R dv_lin, so dq_pin = T dq with T = diag(R^T, 1, 1) (R the base's rotation); its v and a are
T(q) v and T(q) a - (omega x R^T pdot, 0), and its forces T tau. The derivatives of zrp's
functions are Pinocchio's composed with these maps, their own derivatives included (d(R^T x)
/ d omega = [R^T x]x: turning the base turns a world vector's base components).

>>> import numpy as np, zrp
>>> from zrp.robot import Robot
>>> robot = Robot.from_arm(zrp.examples.puma_type())
>>> dq, dv = zrp.inverse_dynamics_derivatives(robot, np.zeros(6), np.zeros(6), np.zeros(6))
>>> round(float(dq[1, 1]), 6)  # as for the arm: the slope of joint 2's gravity load
263.0
"""

from __future__ import annotations

import numpy as np

from ._jit import are_states, run_batch
from .arm import MAX_MAGNITUDE
from .errors import StateError
from .kernels.tree_derivatives import (
    derivatives_one,
    fd_derivatives_batch,
    id_derivatives_batch,
    regressor_batch,
)
from .kernels.tree_model import packed
from .robot import Robot
from .trees import _states

#: placeholder for the H^-1 output of a single-state inverse-dynamics call
_NO_SQUARE = np.empty((0, 0))


def inverse_dynamics_derivatives(robot: Robot, q, v, a, *, gravity=None
                                 ) -> tuple[np.ndarray, np.ndarray]:
    """d tau / d q and d tau / d v of :func:`zrp.trees.inverse_dynamics`, analytically.

    The star-form recursion (eqs 40-44 outward, 25-29 inward) differentiated on the tree in
    world axes, the joint screws' derivatives as Lie brackets (see
    :mod:`zrp.kernels.tree_derivatives`); d tau / d a is the mass matrix H (eq 39).

    Args:
        robot: the tree.
        q: ``(..., nq)``; v, a: ``(..., nv)``.
        gravity: ``(3,)`` or ``(..., 3)`` in world axes, default ``robot.gravity``.

    Returns:
        ``(dtau_dq, dtau_dv)``, each ``(..., nv, nv)``; entry ``[..., k, j]`` is d tau_k / d x_j,
        with q's columns in the tangent space (MuJoCo's: see the module docstring). A
        position's column is zero (the dynamics do not depend on where the robot is).

    Pinocchio's ``computeRNEADerivatives`` (free flyer) gives the same through the mapping of
    the module docstring: ``dtau_dq = Tf (dtau_dq_pin T + dtau_dv_pin dV + M_pin dA)`` and
    ``dtau_dv = Tf (dtau_dv_pin V + M_pin dA/dv)`` plus the rotation of the base force, with
    Tf = diag(R, 1) and V, A the velocity and acceleration maps.

    Single states: when q, v and a are each a C-contiguous float64 array ``(nq,)``, ``(nv,)``
    and gravity is left out, one compiled call checks and computes them (bad values take the
    checked path and give its errors).
    """
    floats, ints = packed(robot)
    nv = robot.nv
    if gravity is None and are_states(q, v, a):
        dq, dv = np.empty((nv, nv)), np.empty((nv, nv))
        if derivatives_one(floats, ints, q, v, a, MAX_MAGNITUDE, False, dq, dv, _NO_SQUARE):
            return dq, dv
    batch, (q, v, a), g = _states(robot, (q, "q", robot.nq), (v, "v", robot.nv),
                                  (a, "a", robot.nv), gravity=gravity)
    dq = np.empty((len(q), nv, nv))
    dv = np.empty((len(q), nv, nv))
    run_batch(id_derivatives_batch, (floats, ints, q, v, a, g, dq, dv), len(q))
    return dq.reshape(batch + (nv, nv)), dv.reshape(batch + (nv, nv))


def forward_dynamics_derivatives(robot: Robot, q, v, tau, *, gravity=None
                                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """d qdd / d q, d qdd / d v and d qdd / d tau of :func:`zrp.trees.forward_dynamics`.

    Eq 39 differentiated: H d qdd + d tau_ID = d tau, so d qdd / d x = -H^-1 d tau_ID / d x at
    qdd = H^-1 (tau - C - g) (the paper's method, section 4) and d qdd / d tau = H^-1, each
    column solved with the one factorisation H = L^T D L that keeps the tree's sparsity.

    Args:
        robot, q, v, tau, gravity: as for :func:`zrp.trees.forward_dynamics`.

    Returns:
        ``(dqdd_dq, dqdd_dv, dqdd_dtau)``, each ``(..., nv, nv)``, q's columns in MuJoCo's
        tangent space (see the module docstring); Pinocchio's ``computeABADerivatives``
        through the same mapping.

    Raises:
        StateError: wrong shapes, NaN or inf, or H not positive definite (a massless
            subtree that can move).

    Single states: as for :func:`inverse_dynamics_derivatives`, one compiled call.
    """
    floats, ints = packed(robot)
    nv = robot.nv
    if gravity is None and are_states(q, v, tau):
        one = np.empty((nv, nv)), np.empty((nv, nv)), np.empty((nv, nv))
        if derivatives_one(floats, ints, q, v, tau, MAX_MAGNITUDE, True, *one):
            return one
    batch, (q, v, tau), g = _states(robot, (q, "q", robot.nq), (v, "v", robot.nv),
                                    (tau, "tau", robot.nv), gravity=gravity)
    out = [np.empty((len(q), nv, nv)) for _ in range(3)]
    failed = run_batch(fd_derivatives_batch, (floats, ints, q, v, tau, g, *out), len(q))
    if failed >= 0:
        idx = np.unravel_index(failed, batch) if batch else ()
        raise StateError(f"the mass matrix is not positive definite at state "
                         f"{tuple(int(i) for i in idx) if batch else failed}")
    return tuple(x.reshape(batch + (nv, nv)) for x in out)


def inertial_parameters(robot: Robot) -> np.ndarray:
    """The inertial parameters, ``(n + 1, 10)`` for a floating base (the base link's row
    first), ``(n, 10)`` for a fixed one, in the order and conventions of
    :func:`zrp.regressor.inertial_parameters`: ``[m, m c, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]``
    with c from the link's reference point (its joint's centre; the base frame's origin for
    the base link) to its mass centre and the inertia about that point, base axes at the zero
    position (Pinocchio's ``Inertia.toDynamicParameters`` of a model whose joint frames are
    base-aligned at the joint centres)."""
    m = np.asarray(robot.mass, float)
    c = np.asarray(robot.com, float) - np.asarray(robot.centres, float)
    inertia = np.asarray(robot.inertia, float)
    if robot.floating:
        m = np.concatenate([[robot.base_mass], m])
        c = np.vstack([np.asarray(robot.base_com, float)[None], c])
        inertia = np.concatenate([np.asarray(robot.base_inertia, float)[None], inertia])
    h = m[:, None] * c
    # I_O = I_G + m (|c|^2 1 - c c^T)
    I = inertia + m[:, None, None] * (  # noqa: E741
        np.einsum("ni,ni->n", c, c)[:, None, None] * np.eye(3) - np.einsum("ni,nj->nij", c, c))
    return np.column_stack([m, h, I[:, 0, 0], I[:, 0, 1], I[:, 1, 1], I[:, 0, 2], I[:, 1, 2],
                            I[:, 2, 2]])


def regressor(robot: Robot, q, v, a, *, gravity=None) -> np.ndarray:
    """The joint-torque regressor Y with ``Y @ inertial_parameters(robot).ravel() =
    inverse_dynamics(robot, q, v, a)``.

    The star-form recursion (eqs 40-44 outward, 25-29 inward) with the inertial parameters
    left out, as :func:`zrp.regressor.regressor` does for an arm: column ``10 l + p`` is the
    generalized forces of a unit value of parameter p of link l (the base link first when it
    floats) and all others zero.

    Returns:
        ``(..., nv, 10 (n + 1))`` for a floating base, ``(..., nv, 10 n)`` for a fixed one.
        Pinocchio's ``computeJointTorqueRegressor`` with the base force's rows turned to world
        axes (Tf of the module docstring) and Pinocchio's q, v, a.
    """
    batch, (q, v, a), g = _states(robot, (q, "q", robot.nq), (v, "v", robot.nv),
                                  (a, "a", robot.nv), gravity=gravity)
    floats, ints = packed(robot)
    cols = 10 * (robot.n + robot.floating)
    out = np.empty((len(q), robot.nv, cols))
    run_batch(regressor_batch, (floats, ints, q, v, a, g, out), len(q))
    return out.reshape(batch + (robot.nv, cols))
