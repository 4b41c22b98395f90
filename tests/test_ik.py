"""Inverse kinematics, joint rates and accelerations (eqs 4a, 4b), path continuation.

Targets and checks come from Pinocchio (pose, velocity and classical acceleration of the
"hand" frame of the model built in ``pin_direct`` from the arm's numbers).
"""

from __future__ import annotations

import doctest
import importlib

import numpy as np
import pin_direct
import pinocchio as pin
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from zrp.validation.states import random_states
from zrp.validation.strategies import arms

import zrp
from zrp.ik import (
    follow_path,
    inverse_kinematics,
    inverse_kinematics_branches,
    joint_accelerations,
    joint_rates,
    length_scale,
    rotation_vector,
)
from zrp.jacobian import jacobian
from zrp.rotation import rotation_matrix

# The required IK accuracy (issue 2): position in length units, orientation in rad.
IK_TOL = 1e-10
# Pinocchio's and zrp's FK differ by round-off, ~1e-15 of the arm's size; allowance on top
# of IK_TOL when the solution's pose is checked with Pinocchio.
FK_ROUNDOFF = 1e-12
# Targets at which IK is asserted from every 0.1-0.3 rad start: those whose scaled Jacobian
# (rows 0-2 over the reach L, prismatic columns times L) has no singular value between
# EXACTLY_SINGULAR and NEARLY_SINGULAR times the largest. Exactly singular directions (axes
# exactly parallel: the reachable poses form a lower-dimensional set) are fine, Gauss-Newton
# converges on that set. A nearly singular direction (s / s_1 < 1e-4: nearly parallel axes,
# 1e-6 to 1e-3 rad apart in the strategy, or the paper's elbow within ~1e-3 rad of
# stretched) is not: the pose then moves by only ~s dq along a joint-space curve, the error
# is a long curved valley (the solution 0.1-0.5 rad along it, the error at its floor ~1e-9)
# and every step that is straight in q leaves the valley, so damped Newton and its restarts
# crawl and do not reach 1e-10 in MAX_ITER iterations. Measured on 1000 random 6-joint arms
# x 20 states: every miss had s / s_1 below 1.2e-5, none above; about 1 target in 4 is
# excluded (the strategy draws nearly parallel neighbours often), 8 in 500 on the paper's arm.
NEARLY_SINGULAR = 1e-4
EXACTLY_SINGULAR = 1e-12
# Joint rates and accelerations solve J x = b: error ~ cond(J) * 1e-16, cond(J) <= 1e3 here.
RATE_RTOL = 1e-9
# Start perturbation of the recovered joint values (rad; prismatic: times the arm's reach).
PERTURB = (0.1, 0.3)
STATES_PER_ARM = 20


def _pin_pose(model, data, fid, arm, q):
    """(R, p) of the hand from Pinocchio: R from the zero position (tool frame R_0^T)."""
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    M = data.oMf[fid]
    return M.rotation @ arm.hand_rotation.T, M.translation.copy()


def _relative_singular_values(arm, q) -> np.ndarray:
    """Singular values of the scaled Jacobian at q ``(..., n)`` over the largest, descending."""
    L = length_scale(arm)
    J = jacobian(arm, q) * np.where(arm.prismatic, L, 1.0)
    J[..., :3, :] /= L
    sv = np.linalg.svd(J, compute_uv=False)
    return sv / sv[..., :1]


def _not_nearly_singular(arm, q) -> np.ndarray:
    """Per state: no relative singular value in [EXACTLY_SINGULAR, NEARLY_SINGULAR)."""
    rel = _relative_singular_values(arm, q)
    return ~((rel >= EXACTLY_SINGULAR) & (rel < NEARLY_SINGULAR)).any(axis=-1)


def _reached(arm, q, R_t, p_t) -> np.ndarray:
    """Per state: does Pinocchio put the hand at (R_t, p_t) at q, to the IK tolerance?"""
    model, data, fid = pin_direct.build(arm)
    size = max(np.abs(arm.joint_centres).max(), np.abs(p_t).max(), 1.0)
    out = np.empty(len(q), bool)
    for i in range(len(q)):
        R, p = _pin_pose(model, data, fid, arm, q[i])
        out[i] = (np.linalg.norm(p - p_t[i]) <= IK_TOL + FK_ROUNDOFF * size
                  and np.linalg.norm(rotation_vector(R_t[i] @ R.T)) <= IK_TOL + FK_ROUNDOFF)
    return out


def _assert_pose_reached(arm, q, R_t, p_t):
    assert _reached(arm, q, R_t, p_t).all()


def _assert_recovered(arm, R_t, p_t, q0):
    """inverse_kinematics reaches every pose (Pinocchio's FK at the result)."""
    try:
        q = inverse_kinematics(arm, R_t, p_t, q0, tol=IK_TOL)
    except zrp.IKError as err:
        raise AssertionError(f"{arm.name}: {err}") from None
    _assert_pose_reached(arm, q, R_t, p_t)


def _perturbed(arm, q, seed, size=PERTURB):
    rng = np.random.default_rng(seed + 1)
    step = rng.uniform(*size, q.shape) * rng.choice([-1.0, 1.0], q.shape)
    return q + step * np.where(arm.prismatic, length_scale(arm), 1.0)


def _targets(arm, q):
    model, data, fid = pin_direct.build(arm)
    poses = [_pin_pose(model, data, fid, arm, qi) for qi in q]
    return np.array([r for r, _ in poses]), np.array([p for _, p in poses])


def _assert_random_targets_recovered(arm, seed) -> None:
    """Random targets of ``arm``, each reached from its own 0.1-0.3 rad perturbed start."""
    q, _, _ = random_states(arm, STATES_PER_ARM, seed)
    q0 = _perturbed(arm, q, seed)
    kept = _not_nearly_singular(arm, q)
    assume(kept.any())
    R_t, p_t = _targets(arm, q[kept])
    _assert_recovered(arm, R_t, p_t, q0[kept])


@given(arm=arms(min_joints=6, max_joints=6), seed=st.integers(0, 2**32 - 1))
def test_recovers_reachable_poses_of_random_six_joint_arms(arm, seed):
    """Every target from a 0.1-0.3 rad start, except nearly singular ones (NEARLY_SINGULAR)."""
    _assert_random_targets_recovered(arm, seed)


def test_recovers_reachable_poses_of_the_paper_arm(puma):
    q, _, _ = random_states(puma, 500, seed=7)
    q0 = _perturbed(puma, q, 7)
    kept = _not_nearly_singular(puma, q)
    assert kept.sum() >= 490  # only targets within ~1e-3 rad of a singularity are left out
    q, q0 = q[kept], q0[kept]
    R_t, p_t = _targets(puma, q)
    q_ik = inverse_kinematics(puma, R_t, p_t, q0)
    _assert_pose_reached(puma, q_ik, R_t, p_t)
    # from 0.1-0.3 rad away Newton nearly always returns to the same branch (a few starts
    # lead to a neighbouring one, which is as valid)
    same = np.abs(q_ik - q).max(axis=1) < 1e-8
    assert same.mean() > 0.95


@given(arm=arms(min_joints=2, max_joints=5), seed=st.integers(0, 2**32 - 1))
def test_fewer_than_six_joints_solved_in_least_squares(arm, seed):
    """As for six joints: the poses of a 2-5 joint arm are reached exactly, not nearly."""
    _assert_random_targets_recovered(arm, seed)


def test_redundant_arm_reaches_the_pose():
    arm = importlib.import_module("zrp.examples").puma_type()
    arm7 = arm.replace(
        axes=np.vstack([arm.axes, [[1.0, 0.0, 0.0]]]), c=np.vstack([arm.c, [[0, 0, -1.0]]]),
        d=np.vstack([arm.d, [[0, 0, -1.0]]]), mass=np.append(arm.mass, 0.01),
        inertia=np.vstack([arm.inertia, [np.eye(3) * 1e-3]]), prismatic=np.append(arm.prismatic,
                                                                                   False),
        distal=None, limits=None, joint_names=None,
    )
    q, _, _ = random_states(arm7, 50, seed=3)
    R_t, p_t = _targets(arm7, q)
    q_ik = inverse_kinematics(arm7, R_t, p_t, q + 0.2)
    _assert_pose_reached(arm7, q_ik, R_t, p_t)


def test_unreachable_pose_raises_ik_error_with_residual(puma):
    with pytest.raises(zrp.IKError) as info:
        inverse_kinematics(puma, np.eye(3), [100.0, 0.0, 0.0], np.zeros(6))
    err = info.value
    assert "did not converge" in str(err) and "position error" in str(err)
    # the arm reaches at most 10 + 17 + 17 + 5 in from the base: at least ~50 in short
    assert err.residual > 40
    assert err.q.shape == (6,) and np.all(np.isfinite(err.q))


def test_batch_with_one_unreachable_pose_names_it(puma):
    R, p = zrp.forward_kinematics(puma, np.full((3, 6), 0.4))
    p = p.copy()
    p[1] = [0.0, 0.0, 200.0]
    with pytest.raises(zrp.IKError) as info:
        inverse_kinematics(puma, R, p, np.full(6, 0.3))
    assert "1 of 3 poses" in str(info.value) and "pose (1,)" in str(info.value)
    assert info.value.q.shape == (3, 6)


def test_underactuated_arm_with_unreachable_orientation_raises():
    arm = zrp.Arm(axes=[[0, 0, 1.0], [0, 1.0, 0]], c=[[0.5, 0, 0], [0.5, 0, 0]],
                  d=[[0.5, 0, 0], [0.5, 0, 0]], mass=[1.0, 1.0],
                  inertia=[np.eye(3) * 0.1] * 2, prismatic=[False, False])
    R, p = zrp.forward_kinematics(arm, [0.3, 0.4])
    tilt = rotation_matrix(0.2, np.array([1.0, 0.0, 0.0]))  # a roll the 2-dof arm cannot make
    with pytest.raises(zrp.IKError) as info:
        inverse_kinematics(arm, tilt @ R, p, [0.3, 0.4])
    assert info.value.residual > 0.01


@pytest.mark.parametrize("shape", [(), (4,), (2, 3)])
def test_batch_shapes_equal_a_loop(puma, shape):
    rng = np.random.default_rng(5)
    q = rng.uniform(-2.5, 2.5, shape + (6,))
    R, p = zrp.forward_kinematics(puma, q)
    q0 = q + 0.1
    q_ik = inverse_kinematics(puma, R, p, q0)
    assert q_ik.shape == shape + (6,)
    for idx in np.ndindex(*shape):
        np.testing.assert_allclose(inverse_kinematics(puma, R[idx], p[idx], q0[idx]), q_ik[idx],
                                   rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    "R, p, q0, message",
    [
        (np.eye(3), [np.nan, 0, 0], np.zeros(6), "p: NaN or inf"),
        (np.full((3, 3), np.nan), [0, 0, 0], np.zeros(6), "R: NaN or inf"),
        (np.eye(3), [0, 0, 0], [0.0, np.nan, 0, 0, 0, 0], "q0: NaN or inf at index (1,)"),
        (2 * np.eye(3), [0, 0, 0], np.zeros(6), "R: not a rotation matrix"),
        (-np.eye(3), [0, 0, 0], np.zeros(6), "R: not a rotation matrix"),
        (np.eye(2), [0, 0, 0], np.zeros(6), "R has shape (2, 2)"),
        (np.eye(3), [0, 0], np.zeros(6), "p has shape (2,)"),
        (np.eye(3), [0, 0, 0], np.zeros(5), "q0 has shape (5,)"),
    ],
)
def test_bad_input_raises_state_error(puma, R, p, q0, message):
    with pytest.raises(zrp.StateError) as info:
        inverse_kinematics(puma, R, p, q0)
    assert message in str(info.value)


@pytest.mark.parametrize("kwargs, message", [
    ({"tol": 0.0}, "tol: must be a positive number"),
    ({"tol": float("nan")}, "tol: must be a positive number"),
    ({"max_iter": 0}, "max_iter: must be a positive integer"),
    ({"max_iter": 2.5}, "max_iter: must be a positive integer"),
])
def test_bad_settings_raise_state_error(puma, kwargs, message):
    with pytest.raises(zrp.StateError) as info:
        inverse_kinematics(puma, np.eye(3), puma.hand_point, np.zeros(6), **kwargs)
    assert message in str(info.value)


# -- joint rates and accelerations --------------------------------------------------------


def _pin_hand_motion(arm, q, qd, qdd):
    """Hand velocity and classical acceleration (v_h, omega_h), (a_h, alpha_h), base axes."""
    model, data, fid = pin_direct.build(arm)
    pin.forwardKinematics(model, data, q, qd, qdd)
    v = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector
    a = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector
    return v, a


@given(arm=arms(min_joints=6, max_joints=6), seed=st.integers(0, 2**32 - 1))
def test_rates_and_accelerations_invert_pinocchio_hand_motion(arm, seed):
    q, qd, qdd = random_states(arm, STATES_PER_ARM, seed)
    # error ~ cond(J) * 1e-16: well within RATE_RTOL where cond <= 1e3
    good = _relative_singular_values(arm, q)[:, -1] >= 1e-3
    assume(good.any())
    q, qd, qdd = q[good], qd[good], qdd[good]
    motion = [_pin_hand_motion(arm, *s) for s in zip(q, qd, qdd, strict=True)]
    v = np.array([m[0] for m in motion])
    a = np.array([m[1] for m in motion])
    qd_zrp = joint_rates(arm, q, v[:, :3], v[:, 3:])
    qdd_zrp = joint_accelerations(arm, q, qd, a[:, :3], a[:, 3:])
    assert np.abs(qd_zrp - qd).max() < RATE_RTOL * np.abs(qd).max()
    assert np.abs(qdd_zrp - qdd).max() < RATE_RTOL * np.abs(qdd).max()


def test_rates_of_the_paper_arm_with_batch_shape(puma):
    q, qd, qdd = random_states(puma, 6, seed=11)
    motion = [_pin_hand_motion(puma, *s) for s in zip(q, qd, qdd, strict=True)]
    v = np.array([m[0] for m in motion]).reshape(2, 3, 6)
    a = np.array([m[1] for m in motion]).reshape(2, 3, 6)
    q, qd, qdd = (x.reshape(2, 3, 6) for x in (q, qd, qdd))
    qd_zrp = joint_rates(puma, q, v[..., :3], v[..., 3:])
    qdd_zrp = joint_accelerations(puma, q, qd, a[..., :3], a[..., 3:])
    assert qd_zrp.shape == qdd_zrp.shape == (2, 3, 6)
    np.testing.assert_allclose(qd_zrp, qd, rtol=0, atol=RATE_RTOL * np.abs(qd).max())
    np.testing.assert_allclose(qdd_zrp, qdd, rtol=0, atol=RATE_RTOL * np.abs(qdd).max())


def test_rates_at_a_singular_configuration_raise(puma):
    """q5 = 0 aligns joints 4 and 6 (both along z through the wrist centre)."""
    q = np.array([0.2, 0.3, 0.4, 0.5, 0.0, 0.6])
    with pytest.raises(zrp.IKError, match="singular"):
        joint_rates(puma, q, [1.0, 0, 0], [0, 0, 0])


def test_rates_of_an_underactuated_arm():
    arm = zrp.Arm(axes=[[0, 0, 1.0], [0, 1.0, 0]], c=[[0.5, 0, 0], [0.5, 0, 0]],
                  d=[[0.5, 0, 0], [0.5, 0, 0]], mass=[1.0, 1.0],
                  inertia=[np.eye(3) * 0.1] * 2, prismatic=[False, False])
    q, qd = np.array([0.3, 0.4]), np.array([0.7, -0.2])
    v, _ = _pin_hand_motion(arm, q, qd, np.zeros(2))
    np.testing.assert_allclose(joint_rates(arm, q, v[:3], v[3:]), qd, rtol=0, atol=1e-12)
    with pytest.raises(zrp.IKError, match="cannot produce"):
        joint_rates(arm, q, v[:3], v[3:] + [1.0, 0, 0])


def test_rates_bad_input(puma):
    with pytest.raises(zrp.StateError, match="v_h has shape"):
        joint_rates(puma, np.zeros(6), [0, 0], [0, 0, 0])
    with pytest.raises(zrp.StateError, match="alpha_h: NaN or inf"):
        joint_accelerations(puma, np.zeros(6), np.zeros(6), [0, 0, 0], [np.nan, 0, 0])


# -- branches and paths -----------------------------------------------------------------------


def test_paper_arm_has_eight_branches_at_the_trajectory_start(puma):
    path = zrp.hand_trajectory(0.0)
    branches = inverse_kinematics_branches(puma, path.R, path.p)
    assert branches.shape == (8, 6)
    R_t = np.broadcast_to(path.R, (8, 3, 3))
    p_t = np.broadcast_to(path.p, (8, 3))
    _assert_pose_reached(puma, branches, R_t, p_t)
    norms = np.linalg.norm(branches, axis=1)
    assert np.all(np.diff(norms) >= 0)  # sorted: [0] is nearest the zero position
    assert np.all(np.abs(branches) <= np.pi)


def test_follow_path_is_continuous_and_unwraps_a_full_turn(puma):
    """A path made from a known smooth q(t) in which joint 4 turns once round."""
    t = np.linspace(0.0, 1.0, 201)
    q_true = np.column_stack([
        0.3 + 0.2 * np.sin(np.pi * t), -0.5 + 0.1 * t, -0.8 + 0.0 * t,
        -0.2 + 2 * np.pi * t, -1.0 + 0.3 * np.sin(2 * np.pi * t), 0.5 + 0.0 * t,
    ])
    R, p = _targets(puma, q_true)
    q = follow_path(puma, (R, p), q_true[0] + 0.05)
    np.testing.assert_allclose(q, q_true, rtol=0, atol=1e-8)
    assert q[-1, 3] - q[0, 3] == pytest.approx(2 * np.pi, abs=1e-8)


def test_follow_path_reports_a_jump(puma):
    q_a = np.array([0.3, -0.5, -0.8, 0.2, -1.0, 0.5])
    q_b = q_a + [0.0, 0.0, 0.0, 0.0, 0.0, 1.2]  # too far for one sample
    R, p = _targets(puma, np.array([q_a, q_b]))
    with pytest.raises(zrp.IKError, match="path sample 1: joint 6 jumped"):
        follow_path(puma, (R, p), q_a)
    q = follow_path(puma, (R, p), q_a, max_jump=None)
    np.testing.assert_allclose(q, [q_a, q_b], rtol=0, atol=1e-8)


def test_follow_path_bad_input(puma):
    with pytest.raises(zrp.StateError, match="poses: expected R"):
        follow_path(puma, (np.eye(3), np.zeros(3)), np.zeros(6))
    with pytest.raises(zrp.StateError, match="poses: expected a HandTrajectory"):
        follow_path(puma, 3.0, np.zeros(6))
    with pytest.raises(zrp.StateError, match="max_jump"):
        follow_path(puma, (np.eye(3)[None], puma.hand_point[None]), np.zeros(6), max_jump=-1.0)
    with pytest.raises(zrp.IKError, match="path sample 0"):
        follow_path(puma, (np.eye(3)[None], np.array([[90.0, 0, 0]])), np.zeros(6))


def test_rotation_vector_inverts_eq_1b_at_every_angle():
    rng = np.random.default_rng(9)
    axes = rng.normal(size=(400, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([rng.uniform(0, np.pi, 100), np.pi - 10.0 ** -rng.uniform(1, 12, 100),
                             10.0 ** -rng.uniform(1, 12, 100), np.full(100, np.pi / 2)])
    w = rotation_vector(rotation_matrix(angles, axes))
    expected = angles[:, None] * axes
    # exactly pi: u and -u are the same rotation
    err = np.minimum(np.abs(w - expected).max(axis=1), np.abs(w + expected).max(axis=1))
    assert err.max() < 1e-12
    assert np.abs(w - expected)[angles < np.pi - 1e-6].max() < 1e-12


def test_docstring_examples():
    result = doctest.testmod(importlib.import_module("zrp.ik"))
    assert result.attempted >= 4 and result.failed == 0


# Poses of the Panda checked with limits=True (random configurations within its limits).
PANDA_POSES = 25


def test_limits_keep_panda_solutions_within_its_urdf_limits():
    # From the zero position (outside the Panda's range: joint 4 stops at -0.07 rad) most
    # solutions leave the URDF's limits; with limits=True every one is within them, as
    # Pinocchio reads them from the file, and reaches its pose.
    from zrp.converters import robots

    arm = robots.load_robot("panda")
    model = pin.buildModelFromUrdf(str(robots.robot_path("panda")))
    lower, upper = model.lowerPositionLimit[:7], model.upperPositionLimit[:7]
    q, _, _ = random_states(arm, PANDA_POSES, seed=21)
    R, p = zrp.forward_kinematics(arm, q)
    free = inverse_kinematics(arm, R, p, np.zeros(7))
    assert np.any((free < lower) | (free > upper))
    sol = inverse_kinematics(arm, R, p, np.zeros(7), limits=True)
    assert np.all((sol >= lower) & (sol <= upper))
    R_s, p_s = zrp.forward_kinematics(arm, sol)
    np.testing.assert_allclose(p_s, p, atol=IK_TOL + FK_ROUNDOFF)
    np.testing.assert_allclose(R_s, R, atol=IK_TOL + FK_ROUNDOFF)
    # a pose alone gets the solution it gets in the batch
    np.testing.assert_array_equal(
        inverse_kinematics(arm, R[3], p[3], np.zeros(7), limits=True), sol[3])
