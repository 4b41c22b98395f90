"""The paper's hand trajectory (eqs 30-38): the cam law, internal consistency, and agreement
with Pinocchio's hand motion along the inverse-kinematics solution."""

from __future__ import annotations

import doctest
import importlib

import numpy as np
import pin_direct
import pinocchio as pin
import pytest

import zrp
from zrp.ik import (
    follow_path,
    inverse_kinematics_branches,
    joint_accelerations,
    joint_rates,
    rotation_vector,
)
from zrp.trajectory import hand_trajectory, path_angle

# psi and psi_dot are continuous at the segment joints: the jump over [t - EPS, t] is at most
# |psi_dot| EPS (~1e-9) plus round-off.
EPS = 1e-9
CONTINUITY_TOL = 1e-8
# Central differences with step H: truncation ~ H^2 |f'''| / 6 ~ 1e-10 (|f'''| <= ~10 in/s^3),
# round-off ~ 1e-16 * 34 / H ~ 3e-10; this tolerance is well above both.
H = 1e-5
FD_TOL = 1e-7
# Pinocchio's hand motion at zrp's (q, qd, qdd) against the trajectory: IK to 1e-10 in
# position, then rates and accelerations from well-conditioned solves (cond(J) ~ 1e2).
PATH_POSE_TOL = 1e-9
PATH_MOTION_TOL = 1e-9


def test_cam_law_is_continuous_at_the_segment_joints():
    for t in (3.0, 6.0):
        before = np.array(path_angle(t - EPS))
        after = np.array(path_angle(t))
        assert np.abs(after - before).max() < CONTINUITY_TOL
    psi, psi_dot, psi_ddot = path_angle(np.array([0.0, 3.0, 6.0, 9.0]))
    np.testing.assert_allclose(psi, [0.0, np.pi / 2, 3 * np.pi / 2, 2 * np.pi], rtol=0,
                               atol=1e-15)
    np.testing.assert_allclose(psi_dot, [0.0, np.pi / 3, np.pi / 3, 0.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(psi_ddot, 0.0, rtol=0, atol=1e-15)


def test_cam_law_derivatives_are_consistent():
    t = np.concatenate([np.linspace(0.01, 2.99, 30), np.linspace(3.01, 5.99, 30),
                        np.linspace(6.01, 8.99, 30)])
    psi, psi_dot, psi_ddot = path_angle(t)
    fd = (np.array(path_angle(t + H)) - np.array(path_angle(t - H))) / (2 * H)
    np.testing.assert_allclose(fd[0], psi_dot, rtol=0, atol=FD_TOL)
    np.testing.assert_allclose(fd[1], psi_ddot, rtol=0, atol=FD_TOL)
    assert np.all(psi_dot >= 0) and np.all(np.diff(psi) > 0)


def test_geometry_of_eqs_30_31():
    path = hand_trajectory(np.linspace(0, 9, 91))
    np.testing.assert_allclose(path.p[:, 0], 34.0, rtol=0, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(path.p[:, 1:], axis=1), 6.0, rtol=0, atol=1e-14)
    # u_a makes pi/3 with the X axis; u_t is tangent to the circle
    np.testing.assert_allclose(path.axial[:, 0], 0.5, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.sum(path.transverse * path.p[:, :] * [0, 1, 1], axis=1), 0.0,
                               atol=1e-13)
    # R maps the zero-position hand vectors onto u_a, u_t and is a rotation
    np.testing.assert_allclose(path.R @ [0.0, 0.0, -1.0], path.axial, rtol=0, atol=1e-15)
    np.testing.assert_allclose(path.R @ [0.0, -1.0, 0.0], path.transverse, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.swapaxes(path.R, 1, 2) @ path.R, np.broadcast_to(np.eye(3),
                               (91, 3, 3)), rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.det(path.R), 1.0, rtol=0, atol=1e-14)


def test_velocities_and_accelerations_are_the_derivatives_of_the_pose():
    """Eqs 35-38 (with the reading-notes fixes) against central differences of eqs 30-31."""
    t = np.concatenate([np.linspace(0.01, 2.99, 20), np.linspace(3.01, 5.99, 20),
                        np.linspace(6.01, 8.99, 20)])
    now, ahead, back = hand_trajectory(t), hand_trajectory(t + H), hand_trajectory(t - H)
    np.testing.assert_allclose((ahead.p - back.p) / (2 * H), now.v, rtol=0, atol=FD_TOL)
    np.testing.assert_allclose((ahead.v - back.v) / (2 * H), now.a, rtol=0, atol=FD_TOL)
    omega = rotation_vector(ahead.R @ np.swapaxes(back.R, 1, 2)) / (2 * H)
    np.testing.assert_allclose(omega, now.omega, rtol=0, atol=FD_TOL)
    np.testing.assert_allclose((ahead.omega - back.omega) / (2 * H), now.alpha, rtol=0,
                               atol=FD_TOL)


def test_batch_shapes():
    t = np.linspace(0, 9, 6).reshape(2, 3)
    path = hand_trajectory(t)
    assert path.R.shape == (2, 3, 3, 3) and path.p.shape == path.alpha.shape == (2, 3, 3)
    single = hand_trajectory(t[1, 2])
    assert single.R.shape == (3, 3) and single.p.shape == (3,)
    np.testing.assert_array_equal(single.R, path.R[1, 2])
    np.testing.assert_array_equal(single.a, path.a[1, 2])


@pytest.mark.parametrize("t, message", [
    (-0.1, "defined for 0 <= t <= 9 s"), (9.5, "defined for 0 <= t <= 9 s"),
    (np.nan, "t: NaN or inf"), ("x", "t: not numeric"),
])
def test_bad_times_raise_state_error(t, message):
    with pytest.raises(zrp.StateError) as info:
        hand_trajectory(t)
    assert message in str(info.value)


@pytest.fixture(scope="module")
def solved_path(puma):
    """The trajectory every 0.05 s and zrp's q, qd, qdd along it (branch nearest zero)."""
    path = hand_trajectory(np.linspace(0.0, 9.0, 181))
    start = inverse_kinematics_branches(puma, path.R[0], path.p[0])[0]
    q = follow_path(puma, path, start)
    qd = joint_rates(puma, q, path.v, path.omega)
    qdd = joint_accelerations(puma, q, qd, path.a, path.alpha)
    return path, q, qd, qdd


def test_path_is_reachable_and_pinocchio_hand_motion_matches(puma, solved_path):
    """Pinocchio's hand frame at zrp's (q, qd, qdd) moves exactly as eqs 30-38 say."""
    path, q, qd, qdd = solved_path
    model, data, fid = pin_direct.build(puma)
    for i in range(len(q)):
        pin.forwardKinematics(model, data, q[i], qd[i], qdd[i])
        pin.updateFramePlacements(model, data)
        M = data.oMf[fid]
        np.testing.assert_allclose(M.translation, path.p[i], rtol=0, atol=PATH_POSE_TOL)
        np.testing.assert_allclose(M.rotation[:, 2], path.axial[i], rtol=0, atol=PATH_POSE_TOL)
        np.testing.assert_allclose(M.rotation[:, 0], path.transverse[i], rtol=0,
                                   atol=PATH_POSE_TOL)
        v = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        a = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(v.linear, path.v[i], rtol=0, atol=PATH_MOTION_TOL)
        np.testing.assert_allclose(v.angular, path.omega[i], rtol=0, atol=PATH_MOTION_TOL)
        np.testing.assert_allclose(a.linear, path.a[i], rtol=0, atol=PATH_MOTION_TOL)
        np.testing.assert_allclose(a.angular, path.alpha[i], rtol=0, atol=PATH_MOTION_TOL)


def test_docstring_examples():
    result = doctest.testmod(importlib.import_module("zrp.trajectory"))
    assert result.attempted >= 3 and result.failed == 0
