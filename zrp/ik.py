"""Inverse kinematics: joint values, rates and accelerations for a given hand motion.

The paper takes the inverse kinematics as given (section 3) and uses the Jacobian relations

    J(q) qd = (v_h, omega_h)                          (eq 4a)
    J(q) qdd = (a_h, alpha_h) - Jdot(q, qd) qd        (eq 4b)

for rates and accelerations. Joint values come from a general numerical solution, as in the
zero-position method of its reference [16]: Newton iterations on the ZRP Jacobian of
:mod:`zrp.jacobian`, damped near singularities (Levenberg-Marquardt with adaptive damping).

Pose error. For a target (R*, p*) and the current (R_n, h), the error is the position error
p* - h and the rotation vector of R* R_n^T (base axes), the angular displacement still to go;
J's rows 3-5 map joint increments to such small rotations to first order, so Newton's step
solves J dq = (p* - h, log(R* R_n^T)) (convergence is quadratic in position and superlinear in
orientation, where log's own derivative differs from the identity by O(|error|)). The step is
taken from the SVD of the scaled Jacobian, dropping exactly singular directions, so the same
iteration serves regular, singular and rank-deficient arms. Where it stalls in a local minimum
of the error, it is repeated by continuation (the target approached in 8 steps along a
straight pose path from the start's own pose), and then from 12 random starts about the
start (fixed seed), keeping the solution nearest the start.

Scaling. Position errors are divided by a length L (the arm's reach) and prismatic joint values
by the same L, so that the damped normal equations (J_s^T J_s + lambda I) dx = J_s^T e_s are
dimensionless and the damping means the same for every arm and unit system.

>>> import numpy as np, zrp
>>> arm = zrp.examples.puma_type()
>>> q_true = np.array([0.3, -0.4, 0.5, 0.6, -0.7, 0.8])
>>> R, p = zrp.forward_kinematics(arm, q_true)
>>> q = zrp.inverse_kinematics(arm, R, p, q_true + 0.2)
>>> bool(np.allclose(q, q_true, atol=1e-9))
True
"""

from __future__ import annotations

import numpy as np

from .arguments import broadcast, joint_array, vector_array
from .arm import Arm
from .errors import IKError, StateError
from .jacobian import jacobian, jacobian_dot, jacobian_from_frames
from .kinematics import chain_frames
from .rotation import rotation_matrix

#: default convergence tolerance: position error in the arm's length unit and orientation
#: error in rad, each separately; Newton reaches it with margin above round-off (~1e-14 L)
TOL = 1e-10
#: default iteration limit per pose; Newton from a nearby start needs about 5 to 10
MAX_ITER = 200
# Levenberg-Marquardt damping of the scaled problem (|J_s| ~ 1): start; floor, negligible
# next to s^2 for every kept singular value s >= _RCOND (so that near a solution the step is
# Gauss-Newton's, quadratically convergent even on nearly parallel axes, s ~ 1e-7); the
# smallest damping after a rejected step (a step shortened by ~s^2 / lambda along directions
# of s below ~1e-4); ceiling (no step changes the cost any more: the iteration has stalled);
# and the factors applied after accepted and rejected steps.
_LAMBDA_START = 1e-3
_LAMBDA_MIN = 1e-30
_LAMBDA_REJECT = 1e-8
_LAMBDA_MAX = 1e10
_LAMBDA_DOWN = 0.1
_LAMBDA_UP = 10.0
# Singular values of the scaled Jacobian below this fraction of the largest are exactly
# singular directions (round-off of a rank-deficient J is ~1e-16): no step along them.
_RCOND = 1e-12
# A rotation matrix given as input must be orthonormal with det +1 to this tolerance.
_ROTATION_TOL = 1e-9
# Smallest singular value of the scaled Jacobian, relative to the largest, for which joint
# rates and accelerations are solved (below it the configuration is singular: no unique rates).
_SINGULAR_RCOND = 1e-12
# Hand velocities/accelerations an arm of fewer than 6 joints must reproduce, relative to
# their size (round-off of the least-squares solution is ~1e-15).
_CONSISTENCY_RTOL = 1e-9
# Number of intermediate poses of the continuation used where damped Newton stalls.
_HOMOTOPY_STEPS = 8
# Radii (rad; prismatic joints times the reach L) of the random restarts about q0 tried
# where damped Newton and the continuation both stall, and their generator's seed.
_RESTART_RADII = (0.3, 0.3, 0.3, 0.3, 1.0, 1.0, 1.0, 1.0, np.pi, np.pi, np.pi, np.pi)
_RESTART_SEED = 0
# Within joint limits, this many more starts drawn uniformly over the joints' ranges.
_BOX_STARTS = 24
# Default largest change of a scaled joint value (rad, or length / L) between two samples of a
# path before follow_path reports a jump to another branch.
MAX_JUMP = 0.5


# -- helpers ---------------------------------------------------------------------------------


def _rotations(value, name: str) -> np.ndarray:
    """``value`` as rotation matrices ``(..., 3, 3)`` or a StateError naming ``name``."""
    try:
        R = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise StateError(f"{name}: not numeric: {value!r}") from None
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise StateError(f"{name} has shape {R.shape}; expected (..., 3, 3)")
    if not np.all(np.isfinite(R)):
        raise StateError(f"{name}: NaN or inf")
    err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(initial=0.0)
    if err > _ROTATION_TOL or np.any(np.linalg.det(R) < 0):
        raise StateError(f"{name}: not a rotation matrix (|R^T R - I| = {err:.3g} or det < 0)")
    return R


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """The rotation vector theta u of rotation matrices ``(..., 3, 3)`` (inverse of eq 1b).

    Accurate at every angle: theta = atan2(|w|, cos theta) with w = vee(R - R^T) / 2 =
    u sin theta; for theta > pi/2 the axis comes from the symmetric part
    (R + R^T) / 2 = cos theta I + (1 - cos theta) u u^T instead of w.
    """
    R = np.asarray(R, dtype=float)
    w = 0.5 * np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        axis=-1,
    )
    sin = np.linalg.norm(w, axis=-1)
    cos = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    theta = np.arctan2(sin, cos)
    # theta / sin theta -> 1 as theta -> 0
    small = np.where(sin > 0, theta / np.where(sin > 0, sin, 1.0), 1.0)
    out = w * small[..., None]
    obtuse = cos < 0
    if np.any(obtuse):
        S = 0.5 * (R[obtuse] + np.swapaxes(R[obtuse], -1, -2))
        uu = (S - cos[obtuse][:, None, None] * np.eye(3)) / (1.0 - cos[obtuse])[:, None, None]
        # the column of u u^T with the largest diagonal entry is u_i u, |u_i| >= 1/sqrt(3)
        i = np.argmax(np.diagonal(uu, axis1=-2, axis2=-1), axis=-1)
        u = uu[np.arange(len(i)), :, i]
        u /= np.linalg.norm(u, axis=-1, keepdims=True)
        # orient u with w = u sin theta (either sign is right at theta = pi exactly)
        u *= np.where(np.sum(u * w[obtuse], axis=-1) < 0, -1.0, 1.0)[:, None]
        out[obtuse] = theta[obtuse][:, None] * u
    return out


def length_scale(arm: Arm) -> float:
    """Characteristic length L of an arm: its reach from joint 1 (sum of |b_0,k+1|), > 0."""
    reach = float(np.linalg.norm(arm.b, axis=1).sum())
    return reach if reach > 0 else 1.0


def _pose_error(arm, R_t, p_t, q):
    """Position and orientation errors ``(N, 3)`` each, plus the chain frames at q."""
    f = chain_frames(arm, q)
    e_p = p_t - f.hand
    e_o = rotation_vector(R_t @ np.swapaxes(f.R[:, -1], -1, -2))
    return e_p, e_o, f


def _newton(arm: Arm, R_t, p_t, q, tol: float, max_iter: int, bounds=None):
    """Damped Newton (Levenberg-Marquardt) on flat batches; returns q, e_p, e_o, converged.

    With ``bounds`` (lower, upper joint values, each (n,), infinite where a joint has no
    limit), q starts and stays inside: each step is projected onto the box (the projected
    Newton method), and a step is accepted only if the projected point lowers the cost.

    Per state, with the scaled Jacobian J_s = U diag(s) V^T (SVD), the step is the damped
    least-squares solution of J_s dx = e_s, i.e. of (J_s^T J_s + lambda I) dx = J_s^T e_s:

        dx = V diag(s_i / (s_i^2 + lambda)) U^T e_s,

    with the directions of singular values below ``_RCOND`` s_1 dropped (exactly singular
    directions, where e_s holds round-off only). The step is accepted if it lowers the cost
    |e_s|^2 (then lambda *= 0.1, down to a floor far below every kept s_i^2, so that near a
    solution the step is Gauss-Newton's even where the Jacobian is nearly singular), else it
    is rejected (lambda is raised). States stop when both errors are below ``tol`` or lambda
    exceeds its ceiling (stalled: a local minimum of the error, e.g. an unreachable pose).
    """
    N, n = q.shape
    L = length_scale(arm)
    scale = np.where(arm.prismatic, L, 1.0)  # q = scale * x
    row = np.array([1 / L] * 3 + [1.0] * 3)  # e_s = row * (e_p, e_o)

    def evaluate(R_t, p_t, q):
        """Scaled error e_s, scaled Jacobian J_s, cost |e_s|^2 and both raw errors at q."""
        e_p, e_o, f = _pose_error(arm, R_t, p_t, q)
        e_s = np.concatenate([e_p, e_o], axis=-1) * row
        J_s = jacobian_from_frames(arm, f) * row[:, None] * scale
        return e_s, J_s, np.einsum("ni,ni->n", e_s, e_s), e_p, e_o

    def converged(e_p, e_o):
        return (np.linalg.norm(e_p, axis=-1) <= tol) & (np.linalg.norm(e_o, axis=-1) <= tol)

    if bounds is not None:
        q = np.clip(q, *bounds)
    e_s, J_s, cost, e_p, e_o = evaluate(R_t, p_t, q)
    lam = np.full(N, _LAMBDA_START)
    stalled = np.zeros(N, bool)
    for _ in range(max_iter):
        active = np.flatnonzero(~converged(e_p, e_o) & ~stalled)
        if active.size == 0:
            break
        U, s, Vt = np.linalg.svd(J_s[active], full_matrices=False)
        kept = s > _RCOND * s[:, :1]
        # dx = V diag(s / (s^2 + lambda)) U^T e_s   (damped Newton step)
        gain = np.where(kept, s / (s * s + lam[active, None]), 0.0)
        Ute = np.einsum("nik,ni->nk", U, e_s[active])
        dx = np.einsum("nkj,nk->nj", Vt, gain * Ute)
        q_try = q[active] + dx * scale
        if bounds is not None:
            q_try = np.clip(q_try, *bounds)
        es_t, Js_t, cost_t, ep_t, eo_t = evaluate(R_t[active], p_t[active], q_try)
        ok = cost_t < cost[active]
        acc = active[ok]
        q[acc], e_p[acc], e_o[acc] = q_try[ok], ep_t[ok], eo_t[ok]
        e_s[acc], J_s[acc], cost[acc] = es_t[ok], Js_t[ok], cost_t[ok]
        lam[acc] = np.maximum(lam[acc] * _LAMBDA_DOWN, _LAMBDA_MIN)
        rej = active[~ok]
        # a rejected Gauss-Newton step: damp at once to a size that shortens the step
        lam[rej] = np.maximum(lam[rej], _LAMBDA_REJECT) * _LAMBDA_UP
        stalled[rej] = lam[rej] > _LAMBDA_MAX
    return q, e_p, e_o, converged(e_p, e_o)


def _homotopy(arm: Arm, R_t, p_t, q, tol: float, max_iter: int, bounds=None):
    """Newton along a straight pose path from the start's own pose to the target.

    The start pose (R_0, h_0) = FK(q0) moves to the target in ``_HOMOTOPY_STEPS`` equal steps
    (h linearly, R about the fixed axis of R* R_0^T), each solved by :func:`_newton` from the
    previous solution, so the iteration follows the branch of q0 instead of falling into a
    local minimum of the pose error between q0 and the target. States whose intermediate
    pose cannot be reached stop there (returned as not converged).
    """
    f = chain_frames(arm, q)
    R_0, h_0 = f.R[:, -1], f.hand
    w = rotation_vector(R_t @ np.swapaxes(R_0, -1, -2))
    angle = np.linalg.norm(w, axis=-1)
    axis = w / np.where(angle > 0, angle, 1.0)[:, None]
    live = np.arange(len(q))
    e_p = np.full_like(p_t, np.inf)
    e_o = np.full_like(p_t, np.inf)
    ok = np.zeros(len(q), bool)
    for step in range(1, _HOMOTOPY_STEPS + 1):
        s = step / _HOMOTOPY_STEPS
        if step < _HOMOTOPY_STEPS:
            R_s = rotation_matrix(s * angle[live], axis[live]) @ R_0[live]
            p_s = h_0[live] + s * (p_t[live] - h_0[live])
        else:
            R_s, p_s = R_t[live], p_t[live]
        q_s, ep_s, eo_s, ok_s = _newton(arm, R_s, p_s, q[live], tol, max_iter, bounds)
        q[live] = q_s
        if step == _HOMOTOPY_STEPS:
            e_p[live], e_o[live], ok[live] = ep_s, eo_s, ok_s
        live = live[ok_s]
    return q, e_p, e_o, ok


def _restarts(arm: Arm, R_t, p_t, q0, tol: float, max_iter: int, bounds=None):
    """Damped Newton from ``_RESTART_RADII`` random starts about each q0, nearest solution kept.

    The last resort where Newton from q0 and the continuation both stall: a local minimum of
    the pose error lies between q0 and every solution it leads to (possible where joints are
    nearly dependent, e.g. three or four parallel axes). Starts are q0 + r z, z uniform in
    [-1, 1]^n (prismatic joints times the reach L), for each radius r in rad; the generator's
    seed is fixed, so the result is reproducible. Of the converged starts, the one whose
    solution is nearest q0 (scaled joint values) is returned.
    """
    N, n = q0.shape
    K = len(_RESTART_RADII)
    scale = np.where(arm.prismatic, length_scale(arm), 1.0)
    rng = np.random.default_rng(_RESTART_SEED)
    # the same K offsets for every state: a pose's result does not depend on its batch
    z = rng.uniform(-1.0, 1.0, (K, 1, n)) * np.asarray(_RESTART_RADII)[:, None, None]
    starts = q0[None] + z * scale
    if bounds is not None:
        # within joint limits, also starts spread over the whole range: the solutions near
        # q0 may all lie outside it
        lo, hi = (np.where(np.isfinite(b), b, q0 + side * np.pi * scale)
                  for b, side in zip(bounds, (-1, 1), strict=True))
        starts = np.concatenate([starts, lo + (hi - lo) * rng.random((_BOX_STARTS, 1, n))])
        K += _BOX_STARTS
    starts = starts.reshape(K * N, n)
    q, e_p, e_o, ok = _newton(
        arm, np.tile(R_t, (K, 1, 1)), np.tile(p_t, (K, 1)), starts, tol, max_iter, bounds
    )
    q, e_p, e_o, ok = (a.reshape((K, N) + a.shape[1:]) for a in (q, e_p, e_o, ok))
    distance = np.where(ok, np.linalg.norm((q - q0[None]) / scale, axis=-1), np.inf)
    # the nearest converged start per state, else the one with the smallest cost
    cost = np.linalg.norm(e_p, axis=-1) / length_scale(arm) + np.linalg.norm(e_o, axis=-1)
    best = np.where(ok.any(axis=0), np.argmin(distance, axis=0), np.argmin(cost, axis=0))
    i = np.arange(N)
    return q[best, i], e_p[best, i], e_o[best, i], ok[best, i]


def _solve(arm: Arm, R_t, p_t, q0, tol: float, max_iter: int, bounds=None):
    """Damped Newton from q0; where it stalls, continuation from q0's pose, then restarts
    (all within ``bounds``, if given: see :func:`_newton`)."""
    q, e_p, e_o, ok = _newton(arm, R_t, p_t, q0.copy(), tol, max_iter, bounds)
    for fallback in (_homotopy, _restarts):
        if ok.all():
            break
        bad = np.flatnonzero(~ok)
        q_f, ep_f, eo_f, ok_f = fallback(arm, R_t[bad], p_t[bad], q0[bad].copy(), tol, max_iter,
                                         bounds)
        better = bad[ok_f]
        q[better], e_p[better], e_o[better], ok[better] = (
            q_f[ok_f], ep_f[ok_f], eo_f[ok_f], True)
    return q, e_p, e_o, ok


def _check_settings(tol: float, max_iter: int) -> None:
    if not (isinstance(tol, (int, float)) and np.isfinite(tol) and tol > 0):
        raise StateError(f"tol: must be a positive number, got {tol!r}")
    if not (isinstance(max_iter, (int, np.integer)) and max_iter >= 1):
        raise StateError(f"max_iter: must be a positive integer, got {max_iter!r}")


def _check_pose(arm: Arm, R, p, q0):
    R = _rotations(R, "R")
    p = vector_array(p, "p")
    q0 = joint_array(arm, q0, "q0")
    batch, (R9, p, q) = broadcast(R.reshape(R.shape[:-2] + (9,)), p, q0)
    return batch, R9.reshape(-1, 3, 3), p, q.copy()


# -- joint values ------------------------------------------------------------------------------


def joint_bounds(arm: Arm) -> tuple[np.ndarray, np.ndarray]:
    """The arm's joint limits as (lower, upper), each (n,): infinite where unknown."""
    lo = np.where(np.isfinite(arm.limits[:, 0]), arm.limits[:, 0], -np.inf)
    hi = np.where(np.isfinite(arm.limits[:, 1]), arm.limits[:, 1], np.inf)
    return lo, hi


def _into_limits(arm: Arm, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Revolute joint values moved by whole turns into their range where a turn brings them
    in (the same rotation), so that a start or a wrapped solution is not clipped needlessly."""
    turn = 2 * np.pi
    k = np.ceil((lo - q) / turn)  # fewest turns up to reach lo (0 where already above)
    k = np.where(np.isfinite(k) & (k > 0), k, 0.0)
    down = np.floor((hi - q) / turn)
    k = np.where(np.isfinite(down) & (down < 0), down, k)
    moved = q + k * turn
    inside = (moved >= lo) & (moved <= hi)
    return np.where(~arm.prismatic & inside, moved, q)


def inverse_kinematics(
    arm: Arm, R, p, q0, *, tol: float = TOL, max_iter: int = MAX_ITER, limits: bool = False
) -> np.ndarray:
    """Joint values that put the hand at rotation ``R`` and point ``p`` (inverse of eq 1a).

    Newton iterations on the ZRP Jacobian (eq 4a) from ``q0``, damped near singularities
    (Levenberg-Marquardt with adaptive damping); where they stall in a local minimum of the
    pose error, they are repeated by continuation (the target approached in 8 steps on a
    straight pose path from q0's own pose), and then from 12 random starts about q0 (fixed
    seed: reproducible, and the same for a pose alone or in a batch), of which the solution
    nearest q0 is kept. The result is the solution branch the start leads to, usually the
    nearest one. Joint values are not wrapped: a
    revolute joint may end outside (-pi, pi] if the start is. Arms with fewer than 6 joints are
    solved in the least-squares sense and must reach the pose exactly; arms with more than 6
    get a solution near ``q0`` (the damped step is the smallest change in scaled joint values).

    Batches are solved together (vectorised over states): ``R`` ``(..., 3, 3)``, ``p``
    ``(..., 3)`` and ``q0`` ``(..., n)`` broadcast against each other.

    Args:
        arm: the arm.
        R: hand rotation from its zero position (as returned by :func:`forward_kinematics`;
            the tool frame is ``R @ arm.hand_rotation``).
        p: hand point h, base coordinates, the arm's length unit.
        q0: starting joint values.
        tol: required accuracy, in the arm's length unit for the position of h and in rad for
            the orientation (each error separately).
        max_iter: iteration limit.
        limits: keep every joint within ``arm.limits`` where the arm has them: revolute
            joints are first moved by whole turns into their range, then each Newton step is
            projected onto the range (a joint may end on its limit); a pose that no solution
            within the limits reaches from q0 raises IKError.

    Returns:
        q, shape ``(batch..., n)``.

    Raises:
        StateError: wrong shapes, NaN or inf, ``R`` not a rotation.
        IKError: a pose was not reached (unreachable, or the iteration stalled at a local
            minimum or ran out of iterations); ``residual`` is the largest of its position and
            orientation errors and ``q`` the last iterate (shape ``(n,)`` for a single pose,
            ``(batch..., n)`` for a batch).
    """
    _check_settings(tol, max_iter)
    batch, R_t, p_t, q = _check_pose(arm, R, p, q0)
    bounds = None
    if limits:
        bounds = joint_bounds(arm)
        q = _into_limits(arm, q, *bounds)
    q, e_p, e_o, ok = _solve(arm, R_t, p_t, q, tol, max_iter, bounds)
    if not ok.all():
        bad = np.flatnonzero(~ok)
        i = int(bad[0])
        pos = float(np.linalg.norm(e_p[i]))
        ang = float(np.linalg.norm(e_o[i]))
        where = f"pose {tuple(int(k) for k in np.unravel_index(i, batch))}: " if batch else ""
        many = f" for {bad.size} of {ok.size} poses" if batch else ""
        raise IKError(
            f"inverse kinematics did not converge{many}; {where}position error {pos:.3g} "
            f"{arm.units.length}, orientation error {ang:.3g} rad (tolerance {tol:g}); "
            f"unreachable pose{' within the joint limits' if limits else ''} or a start too "
            "far away",
            residual=max(pos, ang),
            q=q.reshape(batch + (arm.n,)),
        )
    return q.reshape(batch + (arm.n,))


def wrap_angles(arm: Arm, q) -> np.ndarray:
    """Revolute joint values wrapped into (-pi, pi]; prismatic values unchanged."""
    q = joint_array(arm, q, "q")
    wrapped = np.pi - np.mod(np.pi - q, 2 * np.pi)
    return np.where(arm.prismatic, q, wrapped)


def inverse_kinematics_branches(
    arm: Arm,
    R,
    p,
    *,
    starts: int = 256,
    seed: int = 0,
    tol: float = TOL,
    max_iter: int = MAX_ITER,
) -> np.ndarray:
    """All solution branches of one pose that Newton finds from many random starts.

    Starts are uniform in [-pi, pi] for revolute joints (within the arm's limits where
    given) and in [-L, L] for prismatic ones; converged solutions are wrapped into (-pi, pi]
    and merged when they agree to 1e-6. For the paper's arm at the trajectory's start this
    finds the eight branches (shoulder left/right, elbow up/down, wrist flipped or not).

    Args:
        arm: the arm.
        R: hand rotation ``(3, 3)``; p: hand point ``(3,)``.
        starts: number of random starts; seed: their seed.

    Returns:
        The distinct solutions, shape ``(m, n)``, sorted by distance from the zero position
        (``[0]`` is the branch nearest q = 0).

    Raises:
        IKError: no start converged (the pose is probably unreachable).
    """
    _check_settings(tol, max_iter)
    if not (isinstance(starts, (int, np.integer)) and starts >= 1):
        raise StateError(f"starts: must be a positive integer, got {starts!r}")
    R = _rotations(R, "R")
    p = vector_array(p, "p")
    if R.shape != (3, 3) or p.shape != (3,):
        raise StateError(f"R and p must be one pose, got shapes {R.shape} and {p.shape}")
    rng = np.random.default_rng(seed)
    L = length_scale(arm)
    half = np.where(arm.prismatic, L, np.pi)
    lo, hi = joint_bounds(arm)
    lo, hi = np.where(np.isfinite(lo), lo, -half), np.where(np.isfinite(hi), hi, half)
    q = lo + (hi - lo) * rng.random((starts, arm.n))
    R_t = np.broadcast_to(R, (starts, 3, 3)).copy()
    p_t = np.broadcast_to(p, (starts, 3)).copy()
    q, _, _, ok = _newton(arm, R_t, p_t, q, tol, max_iter)
    if not ok.any():
        raise IKError(f"no branch found from {starts} starts: the pose is probably unreachable")
    found = wrap_angles(arm, q[ok])
    scale = np.where(arm.prismatic, L, 1.0)
    distinct: list[np.ndarray] = []
    for x in found[np.argsort(np.linalg.norm(found / scale, axis=1))]:
        diff = [np.abs(wrap_angles(arm, x - y) / scale).max() for y in distinct]
        if not distinct or min(diff) > 1e-6:
            distinct.append(x)
    return np.array(distinct)


# -- rates and accelerations ---------------------------------------------------------------


def _solve_jacobian(arm: Arm, J: np.ndarray, rhs: np.ndarray, what: str) -> np.ndarray:
    """Solve J x = rhs on flat batches ``(N, 6, n)``, ``(N, 6)``, scaled as in the module doc.

    n = 6: a linear solve, refused at singular configurations. n < 6: least squares, refused
    when the hand motion is not one the arm can make. n > 6: the smallest scaled solution.
    """
    L = length_scale(arm)
    scale = np.where(arm.prismatic, L, 1.0)
    row = np.array([1 / L] * 3 + [1.0] * 3)
    J_s = J * row[:, None] * scale
    b_s = rhs * row
    sv = np.linalg.svd(J_s, compute_uv=False)
    n = arm.n
    if n == 6:
        rcond = sv[:, -1] / np.maximum(sv[:, 0], 1e-300)
        if np.any(rcond < _SINGULAR_RCOND):
            i = int(np.argmin(rcond))
            raise IKError(
                f"{what}: the Jacobian is singular at state {i} (smallest/largest singular "
                f"value {rcond[i]:.3g}); joint {what} are not unique there",
                residual=float("nan"),
            )
        x = np.linalg.solve(J_s, b_s[..., None])[..., 0]
    else:
        x = (np.linalg.pinv(J_s, rcond=_SINGULAR_RCOND) @ b_s[..., None])[..., 0]
        if n < 6:
            res = np.linalg.norm(J_s @ x[..., None] - b_s[..., None], axis=(-2, -1))
            size = np.linalg.norm(b_s, axis=-1) + sv[:, 0] * np.linalg.norm(x, axis=-1)
            bad = res > _CONSISTENCY_RTOL * np.maximum(size, 1e-300)
            if np.any(bad):
                i = int(np.flatnonzero(bad)[0])
                raise IKError(
                    f"{what}: this {n}-joint arm cannot produce the given hand motion at "
                    f"state {i} (least-squares residual {res[i]:.3g})",
                    residual=float(res[i]),
                )
    return x * scale


def joint_rates(arm: Arm, q, v_h, omega_h) -> np.ndarray:
    """Joint rates from the hand's velocity: solve J(q) qd = (v_h, omega_h)  (eq 4a).

    Args:
        arm: the arm.
        q: joint values ``(..., n)``.
        v_h: velocity of the hand point h ``(..., 3)``, base axes.
        omega_h: angular velocity of the hand ``(..., 3)``, base axes.

    Returns:
        qd, shape ``(batch..., n)``.

    Raises:
        StateError: wrong shapes, NaN or inf.
        IKError: a singular configuration (6 joints), or a hand velocity an arm of fewer
            joints cannot produce.
    """
    q = joint_array(arm, q, "q")
    v_h = vector_array(v_h, "v_h")
    omega_h = vector_array(omega_h, "omega_h")
    batch, (q, v_h, omega_h) = broadcast(q, v_h, omega_h)
    J = jacobian(arm, q)
    qd = _solve_jacobian(arm, J, np.concatenate([v_h, omega_h], axis=-1), "rates")
    return qd.reshape(batch + (arm.n,))


def joint_accelerations(arm: Arm, q, qd, a_h, alpha_h) -> np.ndarray:
    """Joint accelerations: solve J(q) qdd = (a_h, alpha_h) - Jdot(q, qd) qd  (eq 4b).

    Args:
        arm: the arm.
        q, qd: joint values and rates ``(..., n)``.
        a_h: acceleration of the hand point h ``(..., 3)``, base axes.
        alpha_h: angular acceleration of the hand ``(..., 3)``, base axes.

    Returns:
        qdd, shape ``(batch..., n)``.

    Raises:
        StateError: wrong shapes, NaN or inf.
        IKError: a singular configuration (6 joints), or a hand acceleration an arm of fewer
            joints cannot produce.
    """
    q = joint_array(arm, q, "q")
    qd = joint_array(arm, qd, "qd")
    a_h = vector_array(a_h, "a_h")
    alpha_h = vector_array(alpha_h, "alpha_h")
    batch, (q, qd, a_h, alpha_h) = broadcast(q, qd, a_h, alpha_h)
    J = jacobian(arm, q)
    Jd = jacobian_dot(arm, q, qd)
    # J qdd = (a_h, alpha_h) - Jdot qd   (eq 4b)
    rhs = np.concatenate([a_h, alpha_h], axis=-1) - (Jd @ qd[..., None])[..., 0]
    qdd = _solve_jacobian(arm, J, rhs, "accelerations")
    return qdd.reshape(batch + (arm.n,))


# -- paths ------------------------------------------------------------------------------------


def follow_path(
    arm: Arm,
    poses,
    q0,
    *,
    tol: float = TOL,
    max_iter: int = MAX_ITER,
    max_jump: float | None = MAX_JUMP,
) -> np.ndarray:
    """Joint values along a sampled hand path, by continuation.

    Each pose is solved by :func:`inverse_kinematics` starting from a linear extrapolation of
    the two previous solutions (from ``q0`` for the first pose, from the first solution for
    the second), so the solution stays on one branch and revolute joints are never wrapped:
    a joint that turns a full revolution goes continuously from q to q + 2 pi. The path is
    inherently sequential; poses are solved one after the other.

    Args:
        arm: the arm.
        poses: a :class:`zrp.trajectory.HandTrajectory` (or any object with ``R`` and ``p``),
            or a tuple ``(R, p)`` of shapes ``(T, 3, 3)`` and ``(T, 3)``.
        q0: start for the first pose ``(n,)``; the first solution is the branch it leads to.
        tol, max_iter: as for :func:`inverse_kinematics`.
        max_jump: largest change of a joint value between two samples (rad; for prismatic
            joints in units of the arm's reach L) before the path counts as having jumped to
            another branch or through a singularity; None for no check.

    Returns:
        q, shape ``(T, n)``.

    Raises:
        StateError: wrong shapes, NaN or inf.
        IKError: a pose was not reached, or the solution jumped; the message names the sample.
    """
    _check_settings(tol, max_iter)
    if max_jump is not None and not (np.isfinite(max_jump) and max_jump > 0):
        raise StateError(f"max_jump: must be a positive number or None, got {max_jump!r}")
    try:
        R, p = (poses.R, poses.p) if hasattr(poses, "R") else poses
    except (TypeError, ValueError):
        raise StateError("poses: expected a HandTrajectory or a tuple (R, p)") from None
    R = _rotations(R, "poses.R")
    p = vector_array(p, "poses.p")
    if R.ndim != 3 or p.ndim != 2 or R.shape[0] != p.shape[0]:
        raise StateError(
            f"poses: expected R (T, 3, 3) and p (T, 3), got {R.shape} and {p.shape}"
        )
    q0 = joint_array(arm, q0, "q0")
    if q0.shape != (arm.n,):
        raise StateError(f"q0 has shape {q0.shape}; expected ({arm.n},)")
    T = R.shape[0]
    scale = np.where(arm.prismatic, length_scale(arm), 1.0)
    out = np.empty((T, arm.n))
    guess = q0  # (unused for the first sample, solved from q0 itself)
    for i in range(T):
        R_i, p_i = R[i : i + 1], p[i : i + 1]
        if i == 0:
            q, e_p, e_o, ok = _solve(arm, R_i, p_i, q0[None], tol, max_iter)
        else:
            q, e_p, e_o, ok = _newton(arm, R_i, p_i, guess[None].copy(), tol, max_iter)
            if not ok[0]:  # the extrapolation overshot: restart from the last solution
                q, e_p, e_o, ok = _solve(arm, R_i, p_i, out[i - 1][None], tol, max_iter)
        if not ok[0]:
            pos, ang = float(np.linalg.norm(e_p)), float(np.linalg.norm(e_o))
            raise IKError(
                f"path sample {i}: inverse kinematics did not converge (position error "
                f"{pos:.3g} {arm.units.length}, orientation error {ang:.3g} rad)",
                residual=max(pos, ang),
                q=q[0],
            )
        out[i] = q[0]
        if i > 0 and max_jump is not None:
            jump = np.abs((out[i] - out[i - 1]) / scale)
            if jump.max() > max_jump:
                k = int(np.argmax(jump))
                raise IKError(
                    f"path sample {i}: joint {k + 1} jumped by {jump[k]:.3g} (limit "
                    f"{max_jump:g}): the path leaves the branch or passes a singularity; "
                    f"sample the path more finely",
                    residual=0.0,
                    q=out[i],
                )
        # secant predictor for the next sample
        guess = out[i] if i == 0 else 2 * out[i] - out[i - 1]
    return out
