"""Inverse dynamics (section 3): zrp.inverse_dynamics and the hand-driven recursion.

Checked against Pinocchio's ``rnea`` on hypothesis arms, the Pinocchio model built from the
arm's numbers by ``pin_direct.build`` (no converter involved). Relative error, everywhere in
this file: for each state, max_j |tau_zrp,j - tau_pin,j| / max_j |tau_pin,j| (the largest
error over the joints, relative to the largest torque of that state).
"""

from __future__ import annotations

import numpy as np
import pin_direct
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st
from zrp.validation.states import random_states
from zrp.validation.strategies import arms

import zrp
from zrp.inverse_dynamics import hand_driven_inverse_dynamics, inverse_dynamics, joint_reactions

FUNCTIONS = {"inverse_dynamics": inverse_dynamics, "joint_reactions": joint_reactions}

# zrp and Pinocchio evaluate equivalent recursions in double precision; on the hypothesis arms
# (masses over three decades, nearly parallel axes) the worst seen is ~4e-14, so the issue's
# 1e-9 leaves orders of margin and still catches any wrong or missing term.
RTOL_ENGINE = 1e-9
# Two zrp recursions of the same equations (outward star form vs the paper's inward one, in
# different orders of operations): only round-off separates them, ~4e-14 at worst seen; the
# engines' bar is kept.
RTOL_SAME_EQUATIONS = 1e-9
# Batched and single-state calls run the same compiled code on the same numbers.
EXACT = 0.0
# 50 arms (the hypothesis profile's max_examples) x 24 states = 1200 states per test.
STATES_PER_ARM = 24
seeds = st.integers(0, 2**32 - 1)


def rel_error(ours: np.ndarray, ref: np.ndarray) -> float:
    """Worst over states of max_j |ours - ref| / max_j |ref| (last axis: joints)."""
    scale = np.abs(ref).max(axis=-1)
    return float((np.abs(ours - ref).max(axis=-1) / scale).max())


def random_wrenches(arm, count: int, seed: int) -> np.ndarray:
    """Hand wrenches of the size of the arm's own loads (weight of the whole arm, its reach)."""
    rng = np.random.default_rng(seed + 1)
    force = 9.81 * arm.mass.sum()
    reach = max(np.linalg.norm(arm.b, axis=1).sum(), 0.1)
    return rng.standard_normal((count, 6)) * np.r_[[force] * 3, [force * reach] * 3]


def pin_rnea(arm, q, qd, qdd, wrench=None) -> np.ndarray:
    model, data, _ = pin_direct.build(arm)
    out = np.empty_like(q)
    for i in range(len(q)):
        if wrench is None:
            out[i] = pin.rnea(model, data, q[i], qd[i], qdd[i])
        else:
            fext = pin_direct.hand_fext(model, data, q[i], wrench[i])
            out[i] = pin.rnea(model, data, q[i], qd[i], qdd[i], fext)
    return out


# -- agreement with Pinocchio ---------------------------------------------------------------------


@given(arms(), seeds, st.booleans())
def test_inverse_dynamics_matches_pinocchio_rnea(arm, seed, loaded):
    """Mixed R/P arms, random collars, gravity on or off, with or without a hand wrench."""
    q, qd, qdd = random_states(arm, STATES_PER_ARM, seed)
    wrench = random_wrenches(arm, STATES_PER_ARM, seed) if loaded else None
    tau = inverse_dynamics(arm, q, qd, qdd, hand_wrench=wrench)
    assert rel_error(tau, pin_rnea(arm, q, qd, qdd, wrench)) < RTOL_ENGINE


@given(arms(joint_types="R", gravity=True), seeds)
def test_revolute_arms_match_pinocchio_under_gravity(arm, seed):
    q, qd, qdd = random_states(arm, STATES_PER_ARM, seed)
    tau = inverse_dynamics(arm, q, qd, qdd)
    assert rel_error(tau, pin_rnea(arm, q, qd, qdd)) < RTOL_ENGINE


@given(arms(joint_types="P", max_joints=5), seeds, st.booleans())
def test_prismatic_arms_match_pinocchio(arm, seed, loaded):
    """All-prismatic chains (both collars): no rotation at all, Coriolis-free."""
    q, qd, qdd = random_states(arm, STATES_PER_ARM, seed)
    wrench = random_wrenches(arm, STATES_PER_ARM, seed) if loaded else None
    tau = inverse_dynamics(arm, q, qd, qdd, hand_wrench=wrench)
    assert rel_error(tau, pin_rnea(arm, q, qd, qdd, wrench)) < RTOL_ENGINE


@given(arms(max_joints=4), seeds)
def test_gravity_argument_overrides_the_arms(arm, seed):
    q, qd, qdd = random_states(arm, 8, seed)
    g = np.array([1.5, -2.0, 3.0])
    tau = inverse_dynamics(arm, q, qd, qdd, gravity=g)
    assert rel_error(tau, pin_rnea(arm.replace(gravity=g), q, qd, qdd)) < RTOL_ENGINE
    # one gravity per state, broadcast like the states
    rows = np.array([g, -g, 2 * g, np.zeros(3)] * 2)
    batched = inverse_dynamics(arm, q, qd, qdd, gravity=rows)
    for s in range(len(q)):
        np.testing.assert_allclose(batched[s], inverse_dynamics(arm, q[s], qd[s], qdd[s],
                                                                gravity=rows[s]),
                                   rtol=EXACT, atol=EXACT)


def test_paper_arm_matches_pinocchio(puma):
    q, qd, qdd = random_states(puma, 200, seed=3)
    wrench = random_wrenches(puma, 200, seed=3)
    assert rel_error(inverse_dynamics(puma, q, qd, qdd), pin_rnea(puma, q, qd, qdd)) \
        < RTOL_ENGINE
    assert rel_error(inverse_dynamics(puma, q, qd, qdd, hand_wrench=wrench),
                     pin_rnea(puma, q, qd, qdd, wrench)) < RTOL_ENGINE


def test_paper_arm_static_torques_at_zero(puma):
    """At q = 0 the links beyond joint 2 hang in +x of it: 16 lbf at 8 in, 20 lbf at 17 in."""
    zero = np.zeros(6)
    tau = inverse_dynamics(puma, zero, zero, zero)
    np.testing.assert_allclose(tau, [0.0, -(16 * 8 + 20 * 17), 0.0, 0.0, 0.0, 0.0],
                               atol=1e-12 * 468)


# -- the paper's hand-driven recursion -------------------------------------------------------------


def pin_hand_motion(arm, q, qd, qdd):
    """(omega_h, alpha_h, a_h) of the hand frame from Pinocchio, base axes."""
    model, data, fid = pin_direct.build(arm)
    out = np.empty((3, len(q), 3))
    for i in range(len(q)):
        pin.forwardKinematics(model, data, q[i], qd[i], qdd[i])
        pin.updateFramePlacements(model, data)
        v = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        a = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        out[0, i], out[1, i], out[2, i] = v.angular, a.angular, a.linear
    return out


@given(arms(), seeds, st.booleans())
def test_hand_driven_recursion_equals_inverse_dynamics(arm, seed, loaded):
    """With the hand motion (q, qd, qdd) produce, the paper's inward recursion gives the same
    torques as the outward star form, and both Pinocchio's."""
    q, qd, qdd = random_states(arm, STATES_PER_ARM, seed)
    wrench = random_wrenches(arm, STATES_PER_ARM, seed) if loaded else None
    omega_h, alpha_h, a_h = pin_hand_motion(arm, q, qd, qdd)
    tau_hand = hand_driven_inverse_dynamics(arm, q, qd, qdd, omega_h, alpha_h, a_h,
                                                hand_wrench=wrench)
    tau = inverse_dynamics(arm, q, qd, qdd, hand_wrench=wrench)
    assert rel_error(tau_hand, tau) < RTOL_SAME_EQUATIONS
    assert rel_error(tau_hand, pin_rnea(arm, q, qd, qdd, wrench)) < RTOL_ENGINE


def test_hand_driven_recursion_uses_the_given_hand_motion(puma):
    """A hand motion inconsistent with (q, qd, qdd) changes the result: the recursion starts
    from the hand, not from the joints."""
    q, qd, qdd = random_states(puma, 4, seed=5)
    omega_h, alpha_h, a_h = pin_hand_motion(puma, q, qd, qdd)
    tau = hand_driven_inverse_dynamics(puma, q, qd, qdd, omega_h, alpha_h, a_h)
    tau_off = hand_driven_inverse_dynamics(puma, q, qd, qdd, omega_h, alpha_h, a_h + 10.0)
    assert rel_error(tau_off, tau) > 1e-3


# -- batch shapes ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def states(puma):
    q, qd, qdd = random_states(puma, 6, seed=11)
    return puma, q, qd, qdd, random_wrenches(puma, 6, seed=11)


def _loop(fn, arm, q, qd, qdd, w):
    return np.array([fn(arm, q[i], qd[i], qdd[i], hand_wrench=w[i]) for i in range(len(q))])


@pytest.mark.parametrize("name", ["inverse_dynamics", "joint_reactions"])
def test_batches_equal_a_loop_of_single_states(states, name):
    arm, q, qd, qdd, w = states
    fn = FUNCTIONS[name]
    single = fn(arm, q[0], qd[0], qdd[0], hand_wrench=w[0])
    flat = fn(arm, q, qd, qdd, hand_wrench=w)
    grid = fn(arm, q.reshape(2, 3, 6), qd.reshape(2, 3, 6), qdd.reshape(2, 3, 6),
              hand_wrench=w.reshape(2, 3, 6))
    loop = _loop(fn, arm, q, qd, qdd, w)
    if name == "joint_reactions":
        assert single[0].shape == (6, 3) and flat[0].shape == (6, 6, 3)
        assert grid[1].shape == (2, 3, 6, 3)
        loop = np.moveaxis(loop, 1, 0)  # (2, N, n, 3): N then T
        for k in range(2):
            np.testing.assert_allclose(flat[k], loop[k], rtol=EXACT, atol=EXACT)
            np.testing.assert_allclose(grid[k].reshape(6, 6, 3), loop[k], rtol=EXACT, atol=EXACT)
            np.testing.assert_allclose(single[k], loop[k][0], rtol=EXACT, atol=EXACT)
    else:
        assert single.shape == (6,) and flat.shape == (6, 6) and grid.shape == (2, 3, 6)
        np.testing.assert_allclose(flat, loop, rtol=EXACT, atol=EXACT)
        np.testing.assert_allclose(grid.reshape(6, 6), loop, rtol=EXACT, atol=EXACT)
        np.testing.assert_allclose(single, loop[0], rtol=EXACT, atol=EXACT)


def test_hand_driven_batches_equal_a_loop(states):
    arm, q, qd, qdd, w = states
    motion = pin_hand_motion(arm, q, qd, qdd)
    flat = hand_driven_inverse_dynamics(arm, q, qd, qdd, *motion, hand_wrench=w)
    grid = hand_driven_inverse_dynamics(
        arm, *(x.reshape(2, 3, 6) for x in (q, qd, qdd)),
        *(m.reshape(2, 3, 3) for m in motion), hand_wrench=w.reshape(2, 3, 6))
    loop = np.array([hand_driven_inverse_dynamics(arm, q[i], qd[i], qdd[i],
                                                      *(m[i] for m in motion),
                                                      hand_wrench=w[i]) for i in range(6)])
    assert grid.shape == (2, 3, 6) and loop.shape == (6, 6)
    # numpy's batched einsum and its single-state path may round differently in the last bit
    np.testing.assert_allclose(flat, loop, rtol=0, atol=RTOL_SAME_EQUATIONS * np.abs(loop).max())
    np.testing.assert_allclose(grid.reshape(6, 6), flat, rtol=EXACT, atol=EXACT)


def test_arguments_broadcast_against_each_other(states):
    arm, q, qd, qdd, w = states
    tau = inverse_dynamics(arm, q, qd[0], qdd[0], hand_wrench=w[0])
    ref = inverse_dynamics(arm, q, np.tile(qd[0], (6, 1)), np.tile(qdd[0], (6, 1)),
                               hand_wrench=np.tile(w[0], (6, 1)))
    np.testing.assert_allclose(tau, ref, rtol=EXACT, atol=EXACT)
    # (2, 1, n) against (3, n) -> (2, 3, n)
    tau = inverse_dynamics(arm, q[:2, None], qd[:3], qdd[0])
    assert tau.shape == (2, 3, 6)
    np.testing.assert_allclose(tau[1, 2], inverse_dynamics(arm, q[1], qd[2], qdd[0]),
                               rtol=EXACT, atol=EXACT)


def test_lists_and_empty_batches(puma):
    assert inverse_dynamics(puma, [0.0] * 6, [0.0] * 6, [0.0] * 6).shape == (6,)
    assert inverse_dynamics(puma, np.zeros((0, 6)), np.zeros(6), np.zeros(6)).shape == (0, 6)


# -- bad input ------------------------------------------------------------------------------------


@pytest.mark.parametrize("bad, name", [
    (dict(q=np.zeros(5)), "q"),
    (dict(qd=np.zeros((3, 7))), "qd"),
    (dict(qdd=5.0), "qdd"),
    (dict(q=[0, 0, np.nan, 0, 0, 0]), "q"),
    (dict(qd=[0, 0, 0, np.inf, 0, 0]), "qd"),
    (dict(qdd=["a"] * 6), "qdd"),
    (dict(gravity=[0.0, -9.81]), "gravity"),
    (dict(gravity=[0.0, np.nan, -9.81]), "gravity"),
    (dict(hand_wrench=np.zeros(3)), "hand_wrench"),
    (dict(hand_wrench=[0, 0, 0, 0, np.nan, 0]), "hand_wrench"),
])
@pytest.mark.parametrize("name_fn", ["inverse_dynamics", "joint_reactions"])
def test_bad_input_names_the_argument(puma, bad, name, name_fn):
    args = dict(q=np.zeros(6), qd=np.zeros(6), qdd=np.zeros(6))
    kwargs = {}
    for k, v in bad.items():
        (args if k in args else kwargs)[k] = v
    with pytest.raises(zrp.StateError, match=name):
        FUNCTIONS[name_fn](puma, args["q"], args["qd"], args["qdd"], **kwargs)


def test_batches_that_do_not_broadcast(puma):
    with pytest.raises(zrp.StateError, match="broadcast"):
        inverse_dynamics(puma, np.zeros((2, 6)), np.zeros((3, 6)), np.zeros(6))


@pytest.mark.parametrize("arg", ["omega_h", "alpha_h", "a_h"])
def test_hand_driven_bad_hand_motion(puma, arg):
    motion = dict(omega_h=np.zeros(3), alpha_h=np.zeros(3), a_h=np.zeros(3))
    motion[arg] = np.array([0.0, np.nan, 0.0])
    zero = np.zeros(6)
    with pytest.raises(zrp.StateError, match=arg):
        hand_driven_inverse_dynamics(puma, zero, zero, zero, **motion)
    motion[arg] = np.zeros(2)
    with pytest.raises(zrp.StateError, match=arg):
        hand_driven_inverse_dynamics(puma, zero, zero, zero, **motion)
