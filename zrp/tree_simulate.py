"""Simulation of whole robots: eq 39 integrated on a tree, a floating base's quaternion on the
unit sphere.

:func:`zrp.simulate` takes a :class:`zrp.Robot` as well as a :class:`zrp.Arm`; for a robot it
comes here. The accelerations are the articulated-body recursion's
(:func:`zrp.trees.forward_dynamics`); the steps are those of :mod:`zrp.simulate` (RK4, or
the paper's fourth-order Adams-Bashforth-Moulton predictor-corrector started by RK4).

Joint coordinates and the base position (world axes, its rate pdot) are Euclidean. The base
orientation is a unit quaternion moved as MuJoCo's ``mj_integratePos`` moves it,
quat (x) exp(xi / 2) with xi in base axes, never added to and renormalised. Each step works
in the chart xi around the step's first state (Munthe-Kaas): the base-axes angular velocity
omega of a stage at chart point xi is turned into the rate of xi,

    d xi / dt = dexp^-1(xi) omega = omega + xi x omega / 2 + xi x (xi x omega) / 12 + O(xi^4),

which keeps both methods of fourth order: moving each stage by its omega as it is (the first
term only) makes the orientation of second order once omega turns (measured on a tumbling
tree: errors 2.8e-4, 7.1e-5, 1.8e-5 for h = 0.04, 0.02, 0.01 s, against 1.1e-6, 6.7e-8,
4.1e-9 with it). MuJoCo's RK4 is of fourth order too, and agrees with this one to round-off
level (1e-11 after 1 s with h = 0.02 s).

>>> import numpy as np, zrp
>>> from zrp.robot import Robot
>>> arm = zrp.examples.puma_type()
>>> free = Robot.from_arm(arm).replace(floating=True, base_mass=10.0,
...                                    base_inertia=np.eye(3), gravity=np.zeros(3))
>>> v0 = np.r_[1.0, 0.0, 0.0, 0.0, 0.0, 2.0, np.zeros(6)]
>>> res = zrp.simulate(free, free.neutral(), v0, None, t_end=0.1, dt=0.01, method="rk4")
>>> res.q.shape, bool(np.allclose(np.linalg.norm(res.q[:, 3:7], axis=1), 1.0, atol=1e-15))
((11, 13), True)
"""

from __future__ import annotations

import numpy as np

from ._jit import run_batch
from .arguments import broadcast, kernel_array
from .errors import StateError
from .kernels.tree_dynamics import aba_batch
from .kernels.tree_model import packed
from .robot import Robot
from .simulate import (
    EUCLIDEAN,
    METHODS,
    Geometry,
    SimulationResult,
    _torque_function,
    gravity_row,
    integrate,
    step_count,
)
from .trees import coordinates


def quaternion_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a (x) b for quaternions (w, x, y, z) ``(..., 4)``."""
    aw, av = a[..., :1], a[..., 1:]
    bw, bv = b[..., :1], b[..., 1:]
    return np.concatenate([aw * bw - np.sum(av * bv, axis=-1, keepdims=True),
                           aw * bv + bw * av + np.cross(av, bv)], axis=-1)


def quaternion_exp(xi: np.ndarray) -> np.ndarray:
    """exp(xi / 2): the unit quaternion of the rotation by |xi| about xi, ``(..., 4)``."""
    angle = np.linalg.norm(xi, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(half) / angle, its series below 1e-4 rad (error < 1e-18)
    small = angle < 1e-4
    safe = np.where(small, 1.0, angle)
    s = np.where(small, 0.5 - angle**2 / 48.0, np.sin(half) / safe)
    return np.concatenate([np.cos(half), s * xi], axis=-1)


def quaternion_log(quat: np.ndarray) -> np.ndarray:
    """xi with quat = exp(xi / 2), |xi| <= pi (the shorter way round), ``(..., 3)``."""
    quat = np.where(quat[..., :1] < 0.0, -quat, quat)
    w = np.clip(quat[..., :1], -1.0, 1.0)
    vec = quat[..., 1:]
    s = np.linalg.norm(vec, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, w)
    small = s < 1e-8
    return vec * np.where(small, 2.0 / np.maximum(w, 1e-300), angle / np.where(small, 1.0, s))


class FreeBase(Geometry):
    """A floating base: q = [p, quat, joints], v = [pdot, omega (base axes), qd] (MuJoCo's
    free joint), states as rows ``(N, nq)``, ``(N, nv)``."""

    @staticmethod
    def retract(q: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """mj_integratePos: p + xi_p, quat (x) exp(xi_omega / 2), joints + xi_joints."""
        quat = quaternion_product(q[..., 3:7], quaternion_exp(xi[..., 3:6]))
        quat /= np.linalg.norm(quat, axis=-1, keepdims=True)  # round-off only
        return np.concatenate([q[..., :3] + xi[..., :3], quat, q[..., 7:] + xi[..., 6:]],
                              axis=-1)

    @staticmethod
    def tangent(q: np.ndarray, v: np.ndarray, xi: np.ndarray | None) -> np.ndarray:
        """The rate of the chart coordinates: omega's dexp^-1 at xi (to the order that keeps
        a fourth-order method fourth order), the rest v itself."""
        if xi is None:
            return v
        x = xi[..., 3:6]
        w = v[..., 3:6]
        c = np.cross(x, w)
        out = v.copy()
        out[..., 3:6] = w + 0.5 * c + np.cross(x, c) / 12.0
        return out

    @staticmethod
    def difference(q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """xi with q1 = retract(q0, xi)."""
        inv = q0[..., 3:7] * np.array([1.0, -1.0, -1.0, -1.0])
        rot = quaternion_log(quaternion_product(inv, q1[..., 3:7]))
        return np.concatenate([q1[..., :3] - q0[..., :3], rot, q1[..., 7:] - q0[..., 7:]],
                              axis=-1)


FREE_BASE = FreeBase()


def simulate_tree(robot: Robot, q0, v0, torque, t_end: float, dt: float, method: str = "abm4",
                  *, gravity=None, progress: bool = False) -> SimulationResult:
    """Integrate H(q) a + C + g = tau (eq 39) on the tree from (q0, v0).

    Args:
        robot: the tree.
        q0: ``(..., nq)`` (a floating base's quaternion is normalised first); v0 ``(..., nv)``.
        torque: generalized forces ``(..., nv)``, ``None`` for zero, or a callable
            ``(t, q, v) -> tau``.
        t_end, dt, method, progress: as for :func:`zrp.simulate`.
        gravity: ``(3,)`` in world axes, default ``robot.gravity``.

    Returns:
        :class:`zrp.simulate.SimulationResult` with q ``(steps + 1, ..., nq)`` and qd, qdd
        ``(steps + 1, ..., nv)``.
    """
    if method not in METHODS:
        raise StateError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    steps = step_count(t_end, dt)
    q0 = coordinates(robot, q0, "q", robot.nq)
    v0 = coordinates(robot, v0, "v", robot.nv)
    if robot.floating:
        q0 = q0.copy()
        q0[..., 3:7] /= np.linalg.norm(q0[..., 3:7], axis=-1, keepdims=True)
    batch, (q_start, v_start) = broadcast(q0, v0)
    g = gravity_row(robot.gravity if gravity is None else gravity)
    tau_of = _torque_function(robot, torque, batch, size=robot.nv,
                              check=lambda value, name: coordinates(robot, value, name,
                                                                    robot.nv))
    floats, ints = packed(robot)

    def accel(time: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        if not (np.isfinite(q).all() and np.isfinite(v).all()):
            raise StateError(f"{robot.source}: the simulation diverged near t = {time:.6g} s "
                             "(q or v is not finite); try a smaller dt")
        qdd = np.empty_like(v)
        run_batch(aba_batch, (floats, ints, kernel_array(q), kernel_array(v),
                              tau_of(time, q, v), g, qdd), len(q))
        return qdd

    t = np.linspace(0.0, float(t_end), steps + 1)
    Q, V, A = integrate(accel, q_start, v_start, t, method,
                        FREE_BASE if robot.floating else EUCLIDEAN, progress)
    return SimulationResult(t=t, q=Q.reshape((steps + 1,) + batch + (robot.nq,)),
                            qd=V.reshape((steps + 1,) + batch + (robot.nv,)),
                            qdd=A.reshape((steps + 1,) + batch + (robot.nv,)))
