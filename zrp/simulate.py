"""Simulation (paper section 4): integrate qdd = f(q, qd, t) from eq 39.

In state form (q, qd) eq 39 is a system of 2n first-order equations. The paper integrates it
with "an efficient predictor-corrector scheme" started by a one-step method; zrp offers that
scheme, the fourth-order Adams-Bashforth-Moulton predictor-corrector in PECE mode started by
three RK4 steps (``method="abm4"``, two evaluations of the dynamics per step), and the classic
fourth-order Runge-Kutta method (``method="rk4"``, four evaluations per step, the same scheme
as MuJoCo's ``mjINT_RK4``).

Each evaluation is one call of the compiled forward dynamics
(:func:`zrp.forward_dynamics`, ``method="auto"``: the O(n) articulated-body recursion of
:mod:`zrp.articulated` or the paper's H and LDL^T, whichever is faster for the arm) on the
whole batch of initial states.

``zrp simulate ARM --t-end T --dt DT [--torque ...] --out FILE.csv`` runs it from the command
line.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .arguments import broadcast, joint_array, kernel_array, vector_array
from .arm import Arm
from .direct_dynamics import forward_dynamics_rows
from .errors import StateError
from .robot import Robot

METHODS = ("abm4", "rk4")
# t_end / dt may exceed a whole number of steps by this much (round-off of e.g. 2.0 / 1e-3)
# before one more, shorter, step is needed.
_STEP_RTOL = 1e-9
# More steps than this would not fit in memory as samples (q, qd, qdd at every step).
_MAX_STEPS = 100_000_000
# Adams-Bashforth (predictor) and Adams-Moulton (corrector) coefficients of order 4, over 24
_AB4 = (55.0, -59.0, 37.0, -9.0)
_AM4 = (9.0, 19.0, -5.0, 1.0)

Torque = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class SimulationResult:
    """A simulated motion, sampled at every step.

    Attributes:
        t: times 0, h, 2h, ..., t_end, shape ``(steps + 1,)``, s.
        q, qd, qdd: joint values, rates and accelerations at those times, shape
            ``(steps + 1, ..., n)`` (time first, then the batch shape of the initial state).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


def _positive(value, name: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise StateError(f"{name}: not a number: {value!r}") from None
    if not (math.isfinite(x) and x > 0.0):
        raise StateError(f"{name} must be a positive finite number of seconds, got {value!r}")
    return x


def gravity_row(gravity) -> np.ndarray:
    """One gravity ``(3,)`` for the whole simulation as the kernels' row ``(1, 3)``."""
    g = np.asarray(vector_array(gravity, "gravity"), float)
    if g.ndim != 1:
        raise StateError(f"gravity has shape {g.shape}; expected (3,)")
    return kernel_array(g.reshape(1, 3))


def step_count(t_end: float, dt: float) -> int:
    """Number of equal steps of at most ``dt`` that reach ``t_end`` (at least one).

    When t_end is a whole number of steps dt (to round-off) the step is dt itself; otherwise
    it is shortened to t_end / steps so that the samples end exactly at t_end.
    """
    t_end = _positive(t_end, "t_end")
    dt = _positive(dt, "dt")
    ratio = t_end / dt
    if ratio > _MAX_STEPS:
        raise StateError(
            f"t_end / dt = {ratio:.3g} steps; at most {_MAX_STEPS:.0e} are sampled, use a "
            "larger dt or a shorter t_end"
        )
    return max(1, math.ceil(ratio * (1.0 - _STEP_RTOL)))


def sampled_torque(t: np.ndarray, tau: np.ndarray) -> Torque:
    """A torque function ``(t, q, qd) -> tau(t)`` interpolating torques sampled in time.

    Piecewise cubic through the four samples nearest each time (Lagrange form), so the error
    is O(h^4) in the sampling interval h: a linear interpolation would be O(h^2), which an
    open-loop simulation of an arm under gravity amplifies visibly within a second.

    Args:
        t: sample times, strictly increasing, shape ``(m,)`` with m >= 4.
        tau: torques at those times, shape ``(m, ..., n)``.

    Returns:
        A callable usable as ``torque`` in :func:`simulate`; it ignores q and qd and raises
        :class:`zrp.StateError` outside [t[0], t[-1]].
    """
    try:
        t = np.asarray(t, dtype=float)
        tau = np.asarray(tau, dtype=float)
    except (TypeError, ValueError):
        raise StateError("t and tau must be numeric arrays") from None
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        raise StateError(f"t: expected finite sample times of shape (m,), got shape {t.shape}")
    if t.shape[0] < 4:
        raise StateError(f"t: cubic interpolation needs at least 4 samples, got {t.shape[0]}")
    if not np.all(np.diff(t) > 0):
        raise StateError("t: sample times must be strictly increasing")
    if tau.ndim < 2 or tau.shape[0] != t.shape[0] or not np.all(np.isfinite(tau)):
        raise StateError(
            f"tau: expected finite values of shape ({t.shape[0]}, ..., n), got {tau.shape}"
        )
    span = t[-1] - t[0]

    def torque(time: float, q=None, qd=None) -> np.ndarray:
        if not (t[0] - 1e-12 * span <= time <= t[-1] + 1e-12 * span):
            raise StateError(f"sampled torque: t = {time!r} is outside [{t[0]!r}, {t[-1]!r}]")
        i = int(np.clip(np.searchsorted(t, time) - 2, 0, t.shape[0] - 4))
        x = t[i:i + 4]
        out = 0.0
        for a in range(4):
            # Lagrange basis l_a(time) on the four nodes x
            w = 1.0
            for b in range(4):
                if b != a:
                    w *= (time - x[b]) / (x[a] - x[b])
            out = out + w * tau[i + a]
        return out

    return torque


def _torque_function(arm: Arm, torque, batch: tuple[int, ...], size: int | None = None,
                     check: Callable | None = None) -> Callable:
    """(t, q, qd) -> tau as a C-contiguous (N, size) array, checked by ``check(value, name)``
    (default: the arm's n joint values, :func:`zrp.arguments.joint_array`)."""
    size = arm.n if size is None else size
    if check is None:
        def check(value, name):
            return joint_array(arm, value, name)
    shape = batch + (size,)
    if torque is None:
        zeros = np.zeros((int(np.prod(batch, dtype=int)), size))
        return lambda t, q, qd: zeros
    if not callable(torque):
        tau = check(torque, "torque")
        try:
            tau = kernel_array(np.broadcast_to(tau, shape).reshape(-1, size))
        except ValueError:
            raise StateError(
                f"torque has shape {np.shape(torque)}; it does not broadcast to the initial "
                f"state's {shape}"
            ) from None
        return lambda t, q, qd: tau

    def evaluate(t, q, qd):
        value = torque(t, q.reshape(batch + q.shape[-1:]), qd.reshape(shape))
        tau = check(value, f"torque({t!r}, q, qd)")
        try:
            return kernel_array(np.broadcast_to(tau, shape).reshape(-1, size))
        except ValueError:
            raise StateError(
                f"torque({t!r}, q, qd) returned shape {tau.shape}; expected {shape}"
            ) from None

    return evaluate


def simulate(
    arm: Arm,
    q0: np.ndarray,
    qd0: np.ndarray,
    torque: np.ndarray | Torque | None,
    t_end: float,
    dt: float,
    method: str = "abm4",
    *,
    gravity: np.ndarray | None = None,
    progress: bool = False,
) -> SimulationResult:
    """Integrate the equations of motion H qdd + C + g = f (eq 39) from (q0, qd0).

    Args:
        arm: the arm.
        q0, qd0: initial joint values and rates, shape ``(..., n)``; a batch of initial
            states is simulated at once.
        torque: actuator forces or torques f: a constant array ``(..., n)``, ``None`` for
            zero, or a callable ``(t, q, qd) -> tau`` given the current time (s) and state
            (shapes ``(..., n)``), e.g. :func:`sampled_torque`.
        t_end: end time, s (> 0).
        dt: time step, s (> 0); shortened to ``t_end / ceil(t_end / dt)`` when t_end is not
            a whole number of steps, so that the samples end at t_end.
        method: ``"abm4"`` (Adams-Bashforth-Moulton predictor-corrector, PECE, fourth order,
            started by RK4: the paper's scheme) or ``"rk4"`` (classic Runge-Kutta).
        gravity: acceleration of gravity, base axes, ``(3,)``; default ``arm.gravity``.
        progress: show a progress bar (tqdm, on stderr if it is a terminal) when the run lasts over
            half a second.

    Returns:
        The samples at every step, t = 0 to t_end inclusive (:class:`SimulationResult`).

    Raises:
        StateError: bad dt, t_end, method or shapes, NaN or inf in the initial state or in
            the torques, a motion that diverges, or a mass matrix that is not positive
            definite.

    References:
        Kazerounian and Gupta, section 4 (eqs 39, 44 and the predictor-corrector scheme).

    >>> import zrp
    >>> arm = zrp.examples.puma_type()
    >>> res = zrp.simulate(arm, [0.0] * 6, [0.0] * 6, zrp.bias_forces(arm, [0.0] * 6, [0.0] * 6),
    ...                    t_end=0.1, dt=0.01)
    >>> res.q.shape, float(abs(res.q).max()) < 1e-12  # held in static equilibrium
    ((11, 6), True)

    A :class:`zrp.Robot` goes to :func:`zrp.tree_simulate.simulate_tree`: q0 ``(..., nq)``,
    qd0 and the forces ``(..., nv)``, a floating base's quaternion integrated on the unit
    sphere.
    """
    if isinstance(arm, Robot):
        from .tree_simulate import simulate_tree

        return simulate_tree(arm, q0, qd0, torque, t_end, dt, method, gravity=gravity,
                             progress=progress)
    if method not in METHODS:
        raise StateError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    steps = step_count(t_end, dt)
    t_end = float(t_end)
    q0 = joint_array(arm, q0, "q0")
    qd0 = joint_array(arm, qd0, "qd0")
    batch, (q_start, qd_start) = broadcast(q0, qd0)
    count, n = q_start.shape
    g = gravity_row(arm.gravity if gravity is None else gravity)
    tau_of = _torque_function(arm, torque, batch)
    no_wrench = np.zeros((0, 6))
    t = np.linspace(0.0, t_end, steps + 1)

    def accel(time: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        if not (np.isfinite(q).all() and np.isfinite(qd).all()):
            raise StateError(
                f"{arm.source}: the simulation diverged near t = {time:.6g} s (q or qd is not "
                "finite); try a smaller dt"
            )
        return forward_dynamics_rows(arm, q, qd, tau_of(time, q, qd), g, no_wrench, batch,
                                     method="auto")

    Q, QD, QDD = integrate(accel, q_start, qd_start, t, method, EUCLIDEAN, progress)
    shape = (steps + 1,) + batch + (n,)
    return SimulationResult(t=t, q=Q.reshape(shape), qd=QD.reshape(shape),
                            qdd=QDD.reshape(shape))


class Geometry:
    """How positions move with velocities: Euclidean for an arm (q + h qd); a floating
    base's orientation lives on the unit sphere (see :mod:`zrp.tree_simulate`)."""

    @staticmethod
    def retract(q: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """q moved by the tangent vector xi (q + xi)."""
        return q + xi

    @staticmethod
    def tangent(q: np.ndarray, v: np.ndarray, xi: np.ndarray | None) -> np.ndarray:
        """The rate of the chart coordinates xi (q = q0 moved by xi) of velocity v: v."""
        return v

    @staticmethod
    def difference(q0: np.ndarray, q1: np.ndarray) -> np.ndarray | None:
        """xi with q1 = q0 moved by xi (None: not needed, :meth:`tangent` ignores it)."""
        return None


EUCLIDEAN = Geometry()


def integrate(accel, q_start: np.ndarray, qd_start: np.ndarray, t: np.ndarray, method: str,
              geometry: Geometry, progress: bool):
    """Q, QD, QDD ``(steps + 1, N, ...)`` from the initial state, RK4 or ABM4 steps of the
    equal length t[1] - t[0] (the samples t), positions moved as ``geometry`` says."""
    steps = t.shape[0] - 1
    h = t[1] - t[0]
    Q = np.empty((steps + 1,) + q_start.shape)
    QD = np.empty((steps + 1,) + qd_start.shape)
    QDD = np.empty((steps + 1,) + qd_start.shape)
    Q[0] = q_start
    QD[0] = qd_start
    QDD[0] = accel(0.0, Q[0], QD[0])

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=steps, desc=f"zrp simulate ({method})", unit="step", file=sys.stderr,
                   delay=0.5, leave=False, disable=None)  # on a terminal only
    every = max(1, steps // 200)
    try:
        for k in range(steps):
            if method == "rk4" or k < 3:
                _rk4_step(accel, t[k], t[k + 1], h, Q, QD, QDD, k, geometry)
            else:
                _abm4_step(accel, t[k + 1], h, Q, QD, QDD, k, geometry)
            if bar is not None and (k + 1) % every == 0:
                bar.update(every)
    finally:
        if bar is not None:
            bar.close()
    return Q, QD, QDD


def _rk4_step(accel, t, t_next, h, Q, QD, QDD, k, geometry=EUCLIDEAN) -> None:
    """Classic RK4 from sample k (time t) to k+1 (time t_next = t + h); QDD[k] = f(t, y_k)
    is the first stage. Positions are stepped in the chart around Q[k] (Munthe-Kaas: each
    stage's velocity turned into the rate of the chart coordinates by ``geometry``), which
    for an arm is q + h qd itself."""
    q, qd, a1 = Q[k], QD[k], QDD[k]
    half = 0.5 * h
    move, rate = geometry.retract, geometry.tangent
    # stages of y' = (qd, qdd(t, q, qd))
    f1 = rate(q, qd, None)
    x2 = half * f1
    q2, qd2 = move(q, x2), qd + half * a1
    a2 = accel(t + half, q2, qd2)
    f2 = rate(q, qd2, x2)
    x3 = half * f2
    q3, qd3 = move(q, x3), qd + half * a2
    a3 = accel(t + half, q3, qd3)
    f3 = rate(q, qd3, x3)
    x4 = h * f3
    q4, qd4 = move(q, x4), qd + h * a3
    a4 = accel(t_next, q4, qd4)
    f4 = rate(q, qd4, x4)
    sixth = h / 6.0
    Q[k + 1] = move(q, sixth * (f1 + 2.0 * (f2 + f3) + f4))
    QD[k + 1] = qd + sixth * (a1 + 2.0 * (a2 + a3) + a4)
    QDD[k + 1] = accel(t_next, Q[k + 1], QD[k + 1])


def _abm4_step(accel, t_next, h, Q, QD, QDD, k, geometry=EUCLIDEAN) -> None:
    """One Adams-Bashforth-Moulton PECE step from sample k (k >= 3) to k+1, positions in the
    chart around Q[k] (the past velocities as rates of its coordinates)."""
    w = h / 24.0
    b0, b1, b2, b3 = _AB4
    c0, c1, c2, c3 = _AM4
    move, rate, diff = geometry.retract, geometry.tangent, geometry.difference
    q = Q[k]
    f0, f1, f2, f3 = (rate(q, QD[k - i], None if i == 0 else diff(q, Q[k - i]))
                      for i in range(4))
    # predict: y_{k+1} = y_k + h/24 (55 f_k - 59 f_{k-1} + 37 f_{k-2} - 9 f_{k-3})
    xp = w * (b0 * f0 + b1 * f1 + b2 * f2 + b3 * f3)
    qp = move(q, xp)
    qdp = QD[k] + w * (b0 * QDD[k] + b1 * QDD[k - 1] + b2 * QDD[k - 2] + b3 * QDD[k - 3])
    # evaluate
    ap = accel(t_next, qp, qdp)
    # correct: y_{k+1} = y_k + h/24 (9 f*_{k+1} + 19 f_k - 5 f_{k-1} + f_{k-2})
    Q[k + 1] = move(q, w * (c0 * rate(q, qdp, xp) + c1 * f0 + c2 * f1 + c3 * f2))
    QD[k + 1] = QD[k] + w * (c0 * ap + c1 * QDD[k] + c2 * QDD[k - 1] + c3 * QDD[k - 2])
    # evaluate
    QDD[k + 1] = accel(t_next, Q[k + 1], QD[k + 1])


# -- command line ----------------------------------------------------------------------------------


def _vector_option(text: str | None, option: str, arm: Arm) -> np.ndarray:
    from .cli import BadInput

    if text is None:
        return np.zeros(arm.n)
    parts = [p.strip() for p in text.split(",")]
    values = []
    for p in parts:
        try:
            x = float(p)
        except ValueError:
            raise BadInput(f"{option}: not a number: {p!r} (in {text!r})") from None
        if not math.isfinite(x):
            raise BadInput(f"{option}: not finite: {p!r}")
        values.append(x)
    if len(values) != arm.n:
        raise BadInput(f"{option} has {len(values)} values; {arm.source} has {arm.n} joints "
                       f"({', '.join(arm.joint_names)})")
    return np.array(values)


def csv_text(arm: Arm, result: SimulationResult) -> str:
    """The samples as CSV: header t,q1..qn,qd1..qdn,qdd1..qddn, one row per time."""
    n = arm.n
    if result.q.ndim != 2:
        raise StateError(f"CSV output takes one simulated motion, got batch {result.q.shape[1:-1]}")
    header = ",".join(["t"] + [f"{x}{k + 1}" for x in ("q", "qd", "qdd") for k in range(n)])
    table = np.column_stack([result.t, result.q, result.qd, result.qdd])
    lines = [header] + [",".join(repr(float(x)) for x in row) for row in table]
    return "\n".join(lines) + "\n"


def simulate_command(args) -> int:
    """``zrp simulate ARM --t-end T --dt DT [--torque ...] [--q0 ...] [--qd0 ...] --out F``."""
    from .cli import BadInput
    from .files import check_output_file, write_atomically

    out = Path(args.out)
    if out.suffix.lower() != ".csv":
        raise BadInput(f"--out {args.out}: expected a .csv file name")
    if not out.parent.is_dir() and str(out.parent):
        raise BadInput(f"--out {args.out}: directory {out.parent} does not exist")
    check_output_file(out, [args.arm])
    from .show import load_any

    arm, notes = load_any(args.arm, base_link=args.base_link, tip_link=args.tip_link)
    for note in notes:  # e.g. the paper's link 4 inertia: said once, then simulated as given
        print(f"zrp simulate: note: {note}", file=sys.stderr)
    try:
        steps = step_count(args.t_end, args.dt)
    except StateError as exc:
        raise BadInput(str(exc)) from None
    h = args.t_end / steps
    if abs(h - args.dt) > _STEP_RTOL * args.dt:  # said, not done silently
        why = (f"longer than --t-end {args.t_end:g} s" if args.dt > args.t_end
               else f"does not divide --t-end {args.t_end:g} s")
        print(f"zrp simulate: note: step changed: --dt {args.dt:g} s {why}; {steps} equal "
              f"step{'s' * (steps > 1)} of {h:.6g} s, ending exactly at --t-end",
              file=sys.stderr)
    torque = _vector_option(args.torque, "--torque", arm)
    q0 = _vector_option(args.q0, "--q0", arm)
    qd0 = _vector_option(args.qd0, "--qd0", arm)
    try:
        result = simulate(arm, q0, qd0, torque, args.t_end, args.dt, args.method,
                          progress=not args.no_progress)
    except StateError as exc:
        raise BadInput(str(exc)) from None
    write_atomically(out, csv_text(arm, result))
    print(f"wrote {out}: {result.t.shape[0]} samples of {arm.n} joints, t = 0 to "
          f"{result.t[-1]:g} s ({args.method}, step {result.t[1] - result.t[0]:g} s; "
          f"{arm.units.length} and {arm.units.force}, rad for revolute joints)")
    return 0
