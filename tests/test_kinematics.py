"""Forward kinematics (eqs 1a, 1b, 3) against Pinocchio, the paper's arm, batch shapes."""

from __future__ import annotations

import doctest

import numpy as np
import pin_direct
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st
from zrp.validation.states import random_states
from zrp.validation.strategies import arms

import zrp
import zrp.kinematics
from zrp.kinematics import forward_kinematics, joint_frames, link_poses, tool_pose

# The requirement for agreement with Pinocchio, relative to the largest entry; the
# round-off of an 8-joint product of rotations is ~1e-15 relative, so this has wide margin.
KIN_RTOL = 1e-9
# States drawn per hypothesis arm: 50 arms x 20 states = 1000 states in the default profile.
STATES_PER_ARM = 20
# Exact data of the paper's arm (integers): the zero position is reproduced to round-off.
PAPER_ATOL = 1e-12


def _rel(a, b) -> float:
    """Largest difference relative to the largest entry of the reference b."""
    return float(np.abs(np.asarray(a) - b).max() / max(np.abs(b).max(), 1e-300))


def _pin_frames(arm, q):
    """Pinocchio's joint placements oMi (joints 1..n) and hand frame oMf at q."""
    model, data, fid = pin_direct.build(arm)
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    return [data.oMi[i].copy() for i in range(1, arm.n + 1)], data.oMf[fid].copy()


@given(arm=arms(), seed=st.integers(0, 2**32 - 1))
def test_forward_kinematics_matches_pinocchio(arm, seed):
    q, _, _ = random_states(arm, STATES_PER_ARM, seed)
    R, p = forward_kinematics(arm, q)
    R_tool, p_tool = tool_pose(arm, q)
    np.testing.assert_array_equal(p_tool, p)
    for i in range(len(q)):
        _, oMf = _pin_frames(arm, q[i])
        assert _rel(R_tool[i], oMf.rotation) < KIN_RTOL
        assert _rel(R[i], oMf.rotation @ arm.hand_rotation.T) < KIN_RTOL
        scale = max(np.abs(oMf.translation).max(), np.abs(arm.joint_centres).max(), 1.0)
        assert np.abs(p[i] - oMf.translation).max() < KIN_RTOL * scale


@given(arm=arms(), seed=st.integers(0, 2**32 - 1))
def test_joint_frames_and_link_poses_match_pinocchio(arm, seed):
    """Pinocchio's joint k frame sits at the centre fixed in link k+1 (it moves with the slide)."""
    q, _, _ = random_states(arm, STATES_PER_ARM, seed)
    centres, axes = joint_frames(arm, q)
    R_links, G = link_poses(arm, q)
    scale = max(np.abs(arm.joint_centres).max(), 1.0) + np.abs(q).max()
    for i in range(len(q)):
        oMi, _ = _pin_frames(arm, q[i])
        for j in range(arm.n):
            u = oMi[j].rotation @ arm.axes[j]
            slide = q[i, j] * u if arm.prismatic[j] and not arm.distal[j] else 0.0
            assert np.abs(axes[i, j] - u).max() < KIN_RTOL
            assert np.abs(centres[i, j] - (oMi[j].translation - slide)).max() < KIN_RTOL * scale
            assert np.abs(R_links[i, j] - oMi[j].rotation).max() < KIN_RTOL
            g = oMi[j].act(np.asarray(arm.c[j], float))
            assert np.abs(G[i, j] - g).max() < KIN_RTOL * scale


def test_paper_arm_zero_position(puma):
    R, p = forward_kinematics(puma, np.zeros(6))
    np.testing.assert_allclose(p, [17.0, 10.0, -22.0], rtol=0, atol=PAPER_ATOL)
    np.testing.assert_allclose(R, np.eye(3), rtol=0, atol=PAPER_ATOL)
    centres, axes = joint_frames(puma, np.zeros(6))
    np.testing.assert_allclose(centres, puma.joint_centres, rtol=0, atol=PAPER_ATOL)
    np.testing.assert_allclose(axes, puma.axes, rtol=0, atol=PAPER_ATOL)
    R_links, G = link_poses(puma, np.zeros(6))
    np.testing.assert_allclose(G, puma.mass_centres, rtol=0, atol=PAPER_ATOL)
    np.testing.assert_allclose(R_links, np.broadcast_to(np.eye(3), (6, 3, 3)), atol=PAPER_ATOL)


def test_paper_arm_waist_quarter_turn(puma):
    """Joint 1 about z through the origin turns h = (17, 10, -22) into (-10, 17, -22)."""
    R, p = forward_kinematics(puma, [np.pi / 2, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(p, [-10.0, 17.0, -22.0], rtol=0, atol=PAPER_ATOL)
    np.testing.assert_allclose(R, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], rtol=0, atol=PAPER_ATOL)


def test_prismatic_collar_moves_the_reported_centre_only():
    """A distal collar's centre moves with link k+1; FK and the mass centres do not change."""
    base = dict(axes=[[1.0, 0, 0], [0, 0, 1.0]], c=[[0.1, 0, 0], [0, 0.2, 0]],
                d=[[0.2, 0, 0], [0, 0.1, 0]], mass=[1.0, 1.0],
                inertia=[np.eye(3) * 0.01] * 2, prismatic=[True, False])
    proximal = zrp.Arm(**base, distal=[False, False])
    distal = zrp.Arm(**base, distal=[True, False])
    q = np.array([0.25, 0.5])
    for f in (forward_kinematics, link_poses):
        for a, b in zip(f(proximal, q), f(distal, q), strict=True):
            np.testing.assert_array_equal(a, b)
    c_prox, _ = joint_frames(proximal, q)
    c_dist, _ = joint_frames(distal, q)
    np.testing.assert_allclose(c_dist[0] - c_prox[0], [0.25, 0, 0], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(c_dist[1], c_prox[1])


@pytest.mark.parametrize("shape", [(), (4,), (2, 3)])
def test_batch_shapes_equal_a_loop(puma, shape):
    rng = np.random.default_rng(1)
    q = rng.uniform(-np.pi, np.pi, shape + (6,))
    R, p = forward_kinematics(puma, q)
    centres, axes = joint_frames(puma, q)
    R_links, G = link_poses(puma, q)
    assert R.shape == shape + (3, 3) and p.shape == shape + (3,)
    assert centres.shape == axes.shape == G.shape == shape + (6, 3)
    assert R_links.shape == shape + (6, 3, 3)
    for idx in np.ndindex(*shape):
        R1, p1 = forward_kinematics(puma, q[idx])
        np.testing.assert_array_equal(R[idx], R1)
        np.testing.assert_array_equal(p[idx], p1)
        c1, a1 = joint_frames(puma, q[idx])
        np.testing.assert_array_equal(centres[idx], c1)
        np.testing.assert_array_equal(axes[idx], a1)
        Rl1, G1 = link_poses(puma, q[idx])
        np.testing.assert_array_equal(R_links[idx], Rl1)
        np.testing.assert_array_equal(G[idx], G1)


@pytest.mark.parametrize(
    "q, message",
    [
        ([0.0] * 5, "trailing size 5; this arm has 6 joints"),
        ([0.0, np.nan, 0, 0, 0, 0], "q: NaN or inf at index (1,)"),
        ([[0.0] * 6, [0, 0, np.inf, 0, 0, 0]], "q: NaN or inf at index (1, 2)"),
        (0.0, "this arm has 6 joints"),
        ("abc", "q: not numeric"),
    ],
)
def test_bad_joint_values_raise_state_error(puma, q, message):
    for f in (forward_kinematics, joint_frames, link_poses):
        with pytest.raises(zrp.StateError) as info:
            f(puma, q)
        assert message in str(info.value)


def test_public_names_and_docstring_examples():
    assert zrp.forward_kinematics is forward_kinematics
    assert zrp.joint_frames is joint_frames and zrp.link_poses is link_poses
    result = doctest.testmod(zrp.kinematics)
    assert result.attempted >= 4 and result.failed == 0
