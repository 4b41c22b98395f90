"""zrp.converters.from_dh / to_dh, and the conditioning argument for the ZRP description."""

from __future__ import annotations

import warnings

import numpy as np
import pin_direct
import pinocchio as pin
import pytest
import zrp.converters
from hypothesis import assume, given
from hypothesis import strategies as st
from zrp.converters.dh import DHConditioningWarning, DHRow, DHTable, dh_transform, from_dh, to_dh
from zrp.validation.states import random_states
from zrp.validation.strategies import arms

import zrp

# Kinematics and dynamics of from_dh(to_dh(arm)) against the arm, through Pinocchio: the DH
# parameters of a well-conditioned arm are computed to round-off, ~1e-14 seen.
ROUND_TRIP_RTOL = 1e-9
# FK of from_dh against the DH product itself (numpy, same formulas): round-off only.
POSE_ATOL = 1e-12


def hand_pose(arm: zrp.Arm, q: np.ndarray) -> np.ndarray:
    """Tool frames (4x4) from Pinocchio's model built from the arm's numbers."""
    model, data, hand = pin_direct.build(arm)
    out = []
    for qi in np.atleast_2d(q):
        pin.framesForwardKinematics(model, data, qi)
        out.append(data.oMf[hand].homogeneous.copy())
    return np.array(out)


def dynamics(arm: zrp.Arm, q, qd, qdd):
    model, data, _ = pin_direct.build(arm)
    tau = np.array([pin.rnea(model, data, q[i], qd[i], qdd[i]).copy() for i in range(len(q))])
    H = np.array([pin.crba(model, data, q[i]).copy() for i in range(len(q))])
    return tau, np.triu(H)


def rel(a, b) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


# -- from_dh --------------------------------------------------------------------------------

# The PUMA 560 in standard DH parameters (Corke's Robotics Toolbox, m and rad).
PUMA560 = [(0.0, np.pi / 2, 0.0, 0.0), (0.4318, 0.0, 0.0, 0.0), (0.0203, -np.pi / 2, 0.15005, 0.0),
           (0.0, np.pi / 2, 0.4318, 0.0), (0.0, -np.pi / 2, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0)]


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_from_dh_follows_the_dh_product(convention):
    rows = [DHRow(*r) for r in PUMA560]
    rows[2] = DHRow(0.0203, -np.pi / 2, 0.15005, 0.0, type="P", limits=(-0.1, 0.1))
    arm = from_dh(rows, convention)
    assert arm.joint_types == ("R", "R", "P", "R", "R", "R")
    np.testing.assert_array_equal(arm.limits[2], [-0.1, 0.1])
    q = random_states(arm, 20, seed=1)[0]
    for qi, T in zip(q, hand_pose(arm, q), strict=True):
        expected = np.eye(4)
        for row, x in zip(rows, qi, strict=True):
            expected = expected @ dh_transform(row, convention, x)
        np.testing.assert_allclose(T, expected, atol=POSE_ATOL)


def test_from_dh_uses_the_given_mass_properties():
    inertia = np.array([[0.02, 0.001, 0.0], [0.001, 0.03, 0.0], [0.0, 0.0, 0.025]])
    rows = [DHRow(0.3, 0.5, 0.1, 0.2, mass=2.0, com=(0.1, 0.0, 0.05), inertia=inertia),
            (0.2, 0.0, 0.0, 0.0, "R")]
    arm = from_dh(rows)
    T1 = dh_transform(DHRow(0.3, 0.5, 0.1, 0.2))
    np.testing.assert_allclose(arm.mass_centres[0], T1[:3, :3] @ [0.1, 0, 0.05] + T1[:3, 3])
    np.testing.assert_allclose(arm.inertia[0], T1[:3, :3] @ inertia @ T1[:3, :3].T)
    assert arm.mass.tolist() == [2.0, zrp.converters.dh.DEFAULT_MASS]


@pytest.mark.parametrize("table, message", [
    ([], "no rows"),
    ([(1.0, 2.0)], "row 1: expected \\(a, alpha, d, theta\\[, type\\]\\)"),
    ([(1.0, 0.0, 0.0, "x")], "row 1: not numeric"),
    ([(1.0, 0.0, 0.0, 0.0, "S")], "row 1: type must be 'R' or 'P'"),
    ([(np.nan, 0.0, 0.0, 0.0)], "row 1: NaN or inf"),
])
def test_bad_dh_tables(table, message):
    with pytest.raises(zrp.ModelError, match=message):
        from_dh(table)


def test_unknown_convention():
    with pytest.raises(zrp.ModelError, match="unknown convention 'craig'"):
        from_dh(PUMA560, "craig")
    with pytest.raises(zrp.ModelError, match="unknown convention"):
        to_dh(zrp.examples.puma_type(), "craig")


# -- to_dh and the round trip ---------------------------------------------------------------


@given(arm=arms(), convention=st.sampled_from(["standard", "modified"]),
       seed=st.integers(0, 2**32 - 1))
def test_round_trip_reproduces_kinematics_and_dynamics(arm, convention, seed):
    """For arms whose neighbouring axes are parallel or clearly not (no warning)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DHConditioningWarning)
        table = to_dh(arm, convention)
    assume(not caught)
    back = from_dh(table)
    assert back.joint_names == arm.joint_names and back.name == arm.name
    np.testing.assert_array_equal(back.limits, arm.limits)
    q, qd, qdd = random_states(arm, 10, seed)
    T, T_back = hand_pose(arm, q), hand_pose(back, q)
    assert np.abs(T - T_back).max() < ROUND_TRIP_RTOL * max(1.0, np.abs(T).max())
    tau, H = dynamics(arm, q, qd, qdd)
    tau_b, H_b = dynamics(back, q, qd, qdd)
    for i in range(len(q)):
        assert rel(tau_b[i], tau[i]) < ROUND_TRIP_RTOL
        assert rel(H_b[i], H[i]) < ROUND_TRIP_RTOL


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_round_trip_keeps_the_passive_terms(puma, convention):
    arm = puma.replace(damping=np.arange(6.0), friction=np.full(6, 0.5),
                       armature=np.r_[0.1, np.zeros(5)])
    table = to_dh(arm, convention)
    assert table.rows[1].damping == arm.to_si().damping[1] and table.rows[0].armature > 0
    back = from_dh(table)
    for f in ("damping", "friction", "armature"):
        np.testing.assert_allclose(getattr(back, f), getattr(arm.to_si(), f), rtol=1e-15)


def test_paper_arm_dh_parameters(puma):
    """The paper's arm: shoulder and elbow axes parallel (exactly: no warning); a_2 = 17 in."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", DHConditioningWarning)
        table = to_dh(puma)
    assert isinstance(table, DHTable) and len(table.rows) == 6
    assert abs(table.rows[1].a) == pytest.approx(17 * 0.0254, rel=1e-12)
    q = random_states(puma, 10, seed=0)[0]
    si = puma.to_si()
    np.testing.assert_allclose(hand_pose(from_dh(table), q), hand_pose(si, q), atol=1e-12)


# -- the paper's argument: DH is ill-conditioned near parallel axes, ZRP is not ---------------


def elbow_arm(tilt: float) -> zrp.Arm:
    """A 3R arm whose axes 2 and 3 are parallel up to a tilt in their common plane."""
    axes = [[0, 0, 1.0], [0, 1.0, 0], [np.sin(tilt), np.cos(tilt), 0]]
    c = [[0, 0, 0.2], [0.2, 0, 0], [0.15, 0, 0]]
    d = [[0, 0, 0.2], [0.2, 0, 0], [0.15, 0, 0]]
    inertia = [0.01 * np.eye(3)] * 3
    return zrp.Arm(axes=axes, c=c, d=d, mass=[2.0, 1.5, 1.0], inertia=inertia,
                   prismatic=[False] * 3, name=f"elbow-{tilt:g}")


def dh_vector(table: DHTable) -> np.ndarray:
    return np.array([[r.a, r.alpha, r.d, r.theta] for r in table.rows]).ravel()


def test_near_parallel_axes_make_dh_ill_conditioned_but_not_zrp():
    eps, deps = 1e-6, 1e-8  # a tilt of a micro-radian, changed by one percent
    with pytest.warns(DHConditioningWarning, match="joints 2 .* and 3 .*1e-06 rad from parallel"):
        dh1 = to_dh(elbow_arm(eps))
    with pytest.warns(DHConditioningWarning):
        dh2 = to_dh(elbow_arm(eps + deps))
    change_dh = np.abs(dh_vector(dh1) - dh_vector(dh2)).max()
    # the common normal of axes 2 and 3 meets them ~0.4 m / eps away: d ~ 4e5 m, and moves by
    # ~0.4 deps / eps^2 = 4e3 m
    assert change_dh > 1e3
    assert change_dh / deps > 1e10
    # the ZRP numbers move by the size of the tilt change, no more
    a1, a2 = elbow_arm(eps), elbow_arm(eps + deps)
    change_zrp = max(np.abs(a1.axes - a2.axes).max(), np.abs(a1.b - a2.b).max())
    assert change_zrp <= 1.01 * deps
    q = random_states(a1, 50, seed=7)[0]
    change_fk = np.abs(hand_pose(a1, q) - hand_pose(a2, q)).max()
    # turning axis 3 by deps moves the hand by at most 2 deps (rotation entries) or 2 deps times
    # the reach (position)
    reach = np.linalg.norm(a1.b, axis=1).sum()
    assert change_fk <= 2 * max(1.0, reach) * deps


def test_exactly_parallel_axes_are_fine_and_a_tiny_tilt_jumps():
    """At eps = 0 DH takes the normal through the previous origin (d = 0); an arbitrarily small
    tilt sends the normal's feet to ~0.4/eps: DH is discontinuous there, ZRP is not."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", DHConditioningWarning)
        parallel = to_dh(elbow_arm(0.0))
    with pytest.warns(DHConditioningWarning):
        tilted = to_dh(elbow_arm(1e-9))
    def lengths(table):
        return np.array([[r.a, r.d] for r in table.rows])

    assert np.abs(lengths(parallel)).max() < 1.0  # the arm is about a metre across
    assert np.abs(lengths(tilted)).max() > 1e8
    assert np.abs(elbow_arm(0.0).axes - elbow_arm(1e-9).axes).max() <= 1e-9
