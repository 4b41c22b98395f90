"""The hand Jacobian (eq 4a) and its time derivative (eq 4b) against Pinocchio.

Pinocchio 4's ``getFrameJacobianTimeVariation(..., LOCAL_WORLD_ALIGNED)`` is the plain time
derivative of the ``LOCAL_WORLD_ALIGNED`` frame Jacobian (checked here against a derivative
rebuilt from Pinocchio's own WORLD quantities, which is exact by construction), and with
qdd = 0 it gives the hand's classical acceleration, J qdd + Jdot qd = (a_h, alpha_h).
"""

from __future__ import annotations

import doctest
import importlib

import numpy as np
import pin_direct
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st
from zrp.validation.states import random_states
from zrp.validation.strategies import arms

import zrp
from zrp.jacobian import jacobian, jacobian_dot
from zrp.rotation import skew

# The requirement, relative to the largest entry of the reference matrix; the
# round-off of J and Jdot over 8 joints is ~1e-14 relative, so the margin is wide.
JAC_RTOL = 1e-9
# 50 hypothesis arms x 20 states = 1000 states in the default profile.
STATES_PER_ARM = 20


def _rel(a, b) -> float:
    return float(np.abs(np.asarray(a) - b).max() / max(np.abs(b).max(), 1e-300))


def _pin_jacobians(arm, q, qd):
    """Pinocchio's hand-frame J and Jdot (LOCAL_WORLD_ALIGNED), Jdot rebuilt from WORLD
    quantities, and the hand's classical acceleration with qdd = 0."""
    model, data, fid = pin_direct.build(arm)
    n = arm.n
    J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED).reshape(6, n)
    pin.computeJointJacobiansTimeVariation(model, data, q, qd)
    pin.updateFramePlacements(model, data)
    dJ = pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    dJ = dJ.reshape(6, n)
    # WORLD (spatial, about the base origin) J_w and its derivative dJ_w; LWA = X(h) J_w with
    # X(h) = [[I, -[h]], [0, I]], so d/dt LWA = [[0, -[v_h]], [0, 0]] J_w + X(h) dJ_w.
    J_w = pin.getFrameJacobian(model, data, fid, pin.WORLD).reshape(6, n)
    dJ_w = pin.getFrameJacobianTimeVariation(model, data, fid, pin.WORLD).reshape(6, n)
    h = data.oMf[fid].translation
    v_h = (J @ qd)[:3]
    rebuilt = dJ_w.copy()
    rebuilt[:3] += -skew(h) @ dJ_w[3:] - skew(v_h) @ J_w[3:]
    pin.forwardKinematics(model, data, q, qd, np.zeros(n))
    acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector
    return J, dJ, rebuilt, acc


@given(arm=arms(), seed=st.integers(0, 2**32 - 1))
def test_jacobian_and_derivative_match_pinocchio(arm, seed):
    q, qd, _ = random_states(arm, STATES_PER_ARM, seed)
    J = jacobian(arm, q)
    Jd = jacobian_dot(arm, q, qd)
    assert J.shape == Jd.shape == (STATES_PER_ARM, 6, arm.n)
    for i in range(len(q)):
        J_pin, dJ_pin, dJ_rebuilt, acc = _pin_jacobians(arm, q[i], qd[i])
        assert _rel(J[i], J_pin) < JAC_RTOL
        assert _rel(Jd[i], dJ_pin) < JAC_RTOL
        assert _rel(Jd[i], dJ_rebuilt) < JAC_RTOL
        # eq 4b with qdd = 0: Jdot qd is the hand's acceleration
        assert _rel(Jd[i] @ qd[i], acc) < JAC_RTOL


def test_paper_arm_columns_at_zero(puma):
    """At q = 0 every column is (u_0k x (h - Q_0k), u_0k) from Table 1's numbers."""
    J = jacobian(puma, np.zeros(6))
    h = np.array([17.0, 10.0, -22.0])
    expected_top = np.cross(puma.axes, h - puma.joint_centres)
    np.testing.assert_allclose(J[:3].T, expected_top, rtol=0, atol=1e-12)
    np.testing.assert_allclose(J[3:].T, puma.axes, rtol=0, atol=0)


def test_jacobian_dot_vanishes_at_rest(puma):
    rng = np.random.default_rng(3)
    q = rng.uniform(-3, 3, (5, 6))
    np.testing.assert_array_equal(jacobian_dot(puma, q, np.zeros(6)), np.zeros((5, 6, 6)))


@pytest.mark.parametrize("shape", [(), (4,), (2, 3)])
def test_batch_shapes_equal_a_loop(puma, shape):
    rng = np.random.default_rng(2)
    q = rng.uniform(-np.pi, np.pi, shape + (6,))
    qd = rng.normal(size=shape + (6,))
    J, Jd = jacobian(puma, q), jacobian_dot(puma, q, qd)
    assert J.shape == Jd.shape == shape + (6, 6)
    for idx in np.ndindex(*shape):
        np.testing.assert_array_equal(J[idx], jacobian(puma, q[idx]))
        np.testing.assert_array_equal(Jd[idx], jacobian_dot(puma, q[idx], qd[idx]))


def test_rates_broadcast_against_one_configuration(puma):
    q = np.full(6, 0.3)
    qd = np.random.default_rng(4).normal(size=(3, 6))
    Jd = jacobian_dot(puma, q, qd)
    assert Jd.shape == (3, 6, 6)
    for i in range(3):
        np.testing.assert_array_equal(Jd[i], jacobian_dot(puma, q, qd[i]))


@pytest.mark.parametrize(
    "q, qd, message",
    [
        ([0.0] * 6, [0.0] * 5, "qd has shape (5,), trailing size 5; this arm has 6 joints"),
        ([0.0] * 6, [np.nan] + [0.0] * 5, "qd: NaN or inf at index (0,)"),
        ([np.inf] + [0.0] * 5, [0.0] * 6, "q: NaN or inf at index (0,)"),
        (np.zeros((2, 6)), np.zeros((3, 6)), "batch shapes do not broadcast"),
    ],
)
def test_bad_input_raises_state_error(puma, q, qd, message):
    with pytest.raises(zrp.StateError) as info:
        jacobian_dot(puma, q, qd)
    assert message in str(info.value)
    if len(np.asarray(q).shape) == 1 and np.isinf(q).any():
        with pytest.raises(zrp.StateError, match="NaN or inf"):
            jacobian(puma, q)


def test_docstring_examples():
    # the module, not the function zrp.jacobian of the same name
    result = doctest.testmod(importlib.import_module("zrp.jacobian"))
    assert result.attempted >= 4 and result.failed == 0
