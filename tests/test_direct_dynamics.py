"""Direct dynamics (section 4): H, C + g and qdd against Pinocchio, and their properties.

Pinocchio's model comes from ``pin_direct.build(arm)`` (the arm's numbers, no converter).
"""

from __future__ import annotations

import numba
import numpy as np
import pin_direct
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st
from zrp.validation.states import random_states
from zrp.validation.strategies import arms

import zrp
from zrp import _jit
from zrp.inverse_dynamics import inverse_dynamics

# Agreement with Pinocchio, relative. Both evaluate the same equations in double precision;
# on the hypothesis arms (condition numbers of H up to ~1e4) the worst seen is ~1e-13, so
# 1e-9 (the required bar) leaves four digits of margin and still catches any wrong term.
RTOL_ENGINE = 1e-9
# forward_dynamics(inverse_dynamics(qdd)) = qdd: two round trips through the same equations.
RTOL_ROUND_TRIP = 1e-9
# Batched and single-state calls run the same compiled code: results are bit-identical.
EXACT = 0.0
# States per drawn arm: 50 arms (the profile's max_examples) x 20 states = 1000 states.
STATES_PER_ARM = 20
seeds = st.integers(0, 2**32 - 1)


def _pin_mass_matrix(model, data, q):
    M = pin.crba(model, data, q)
    return np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle only


def _bias_scale(Hp, hp, qd):
    """Size of the terms that make up C + g (they can cancel): |C + g| + |H| |qd|^2."""
    return np.abs(hp).max() + np.abs(Hp).max() * max(1.0, np.abs(qd).max()) ** 2


@pytest.mark.parametrize("joint_types", ["R", "P", "RP"])
@given(data=st.data())
def test_mass_matrix_bias_and_forward_dynamics_match_pinocchio(joint_types, data):
    """H vs crba, C + g vs nonLinearEffects, qdd vs aba, without and with a hand wrench, on
    revolute, prismatic and mixed arms (50 arms x 20 states each)."""
    arm = data.draw(arms(joint_types=joint_types), label="arm")
    seed = data.draw(seeds, label="seed")
    model, pin_data, fid = pin_direct.build(arm)
    q, qd, _ = random_states(arm, STATES_PER_ARM, seed)
    rng = np.random.default_rng(seed)
    tau = rng.standard_normal(q.shape)
    wrench = rng.standard_normal((STATES_PER_ARM, 6))
    H, h = zrp.mass_matrix_and_bias(arm, q, qd)
    H_only = zrp.mass_matrix(arm, q)
    h_only = zrp.bias_forces(arm, q, qd)
    h_loaded = zrp.bias_forces(arm, q, qd, hand_wrench=wrench)
    qdd = zrp.forward_dynamics(arm, q, qd, tau)
    qdd_loaded = zrp.forward_dynamics(arm, q, qd, tau, hand_wrench=wrench)
    for i in range(STATES_PER_ARM):
        Hp = _pin_mass_matrix(model, pin_data, q[i])
        hp = pin.nonLinearEffects(model, pin_data, q[i], qd[i])
        scale = _bias_scale(Hp, hp, qd[i])
        assert np.abs(H[i] - Hp).max() <= RTOL_ENGINE * np.abs(Hp).max()
        assert np.abs(H_only[i] - Hp).max() <= RTOL_ENGINE * np.abs(Hp).max()
        assert np.abs(h[i] - hp).max() <= RTOL_ENGINE * scale
        assert np.abs(h_only[i] - hp).max() <= RTOL_ENGINE * scale

        qdd_p = pin.aba(model, pin_data, q[i], qd[i], tau[i])
        assert np.abs(qdd[i] - qdd_p).max() <= RTOL_ENGINE * np.abs(qdd_p).max()

        fext = pin_direct.hand_fext(model, pin_data, q[i], wrench[i])
        hw_p = pin.rnea(model, pin_data, q[i], qd[i], np.zeros(arm.n), fext)
        assert np.abs(h_loaded[i] - hw_p).max() <= RTOL_ENGINE * (scale + np.abs(hw_p).max())
        qddw_p = pin.aba(model, pin_data, q[i], qd[i], tau[i], fext)
        assert np.abs(qdd_loaded[i] - qddw_p).max() <= RTOL_ENGINE * np.abs(qddw_p).max()


def test_paper_arm_matches_pinocchio(puma):
    """The paper's arm (inches, lbf; link 4's non-physical inertia is accepted as printed)."""
    model, data, _ = pin_direct.build(puma)
    q, qd, _ = random_states(puma, 200, seed=4)
    tau = 100.0 * np.random.default_rng(4).standard_normal(q.shape)
    H, h = zrp.mass_matrix_and_bias(puma, q, qd)
    qdd = zrp.forward_dynamics(puma, q, qd, tau)
    for i in range(len(q)):
        Hp = _pin_mass_matrix(model, data, q[i])
        hp = pin.nonLinearEffects(model, data, q[i], qd[i])
        qdd_p = pin.aba(model, data, q[i], qd[i], tau[i])
        assert np.abs(H[i] - Hp).max() <= RTOL_ENGINE * np.abs(Hp).max()
        assert np.abs(h[i] - hp).max() <= RTOL_ENGINE * _bias_scale(Hp, hp, qd[i])
        assert np.abs(qdd[i] - qdd_p).max() <= RTOL_ENGINE * np.abs(qdd_p).max()


@given(arms(), seeds)
def test_forward_and_inverse_dynamics_invert_each_other(arm, seed):
    q, qd, qdd = random_states(arm, STATES_PER_ARM, seed)
    wrench = np.random.default_rng(seed).standard_normal((STATES_PER_ARM, 6))
    tau = inverse_dynamics(arm, q, qd, qdd, hand_wrench=wrench)
    back = zrp.forward_dynamics(arm, q, qd, tau, hand_wrench=wrench)
    assert np.abs(back - qdd).max() <= RTOL_ROUND_TRIP * np.abs(qdd).max()
    tau_back = inverse_dynamics(arm, q, qd, back, hand_wrench=wrench)
    H = zrp.mass_matrix(arm, q)
    # tau is known to |H| |qdd| (its terms can cancel)
    scale = np.abs(tau).max() + np.abs(H).max() * np.abs(qdd).max()
    assert np.abs(tau_back - tau).max() <= RTOL_ROUND_TRIP * scale


@given(arms(), seeds)
def test_mass_matrix_is_symmetric_positive_definite(arm, seed):
    q, _, _ = random_states(arm, 10, seed)
    H = zrp.mass_matrix(arm, q)
    assert np.array_equal(H, np.swapaxes(H, -1, -2))  # mirrored from the lower triangle
    assert np.all(np.linalg.eigvalsh(H) > 0.0)


@given(arms(max_joints=4), seeds)
def test_bias_is_inverse_dynamics_at_zero_acceleration_and_H_its_slope(arm, seed):
    """Eq 39 itself: H qdd + (C + g) against Pinocchio's rnea, no Pinocchio H involved."""
    model, data, _ = pin_direct.build(arm)
    q, qd, qdd = random_states(arm, 5, seed)
    H, h = zrp.mass_matrix_and_bias(arm, q, qd)
    for i in range(5):
        tau_p = pin.rnea(model, data, q[i], qd[i], qdd[i])
        scale = np.abs(tau_p).max() + np.abs(H[i]).max() * (1 + np.abs(qd[i]).max() ** 2
                                                             + np.abs(qdd[i]).max())
        assert np.abs(H[i] @ qdd[i] + h[i] - tau_p).max() <= RTOL_ENGINE * scale


def test_gravity_argument_overrides_the_arm(puma):
    q, qd, _ = random_states(puma, 5, seed=1)
    g = np.array([3.0, -2.0, 1.0])
    model, data, _ = pin_direct.build(puma.replace(gravity=g))
    h = zrp.bias_forces(puma, q, qd, gravity=g)
    for i in range(5):
        hp = pin.nonLinearEffects(model, data, q[i], qd[i])
        assert np.abs(h[i] - hp).max() <= RTOL_ENGINE * np.abs(hp).max()


# -- batch shapes ---------------------------------------------------------------------------------


@pytest.mark.parametrize("batch", [(), (7,), (2, 3)])
def test_batch_shapes_equal_single_states(puma, batch):
    count = int(np.prod(batch, dtype=int))
    q, qd, _ = random_states(puma, max(count, 1), seed=2)
    tau = np.random.default_rng(2).standard_normal(q.shape)
    w = np.random.default_rng(3).standard_normal((len(q), 6))
    shape = batch + (6,)
    Q, QD, TAU, W = (x[:max(count, 1)].reshape(batch + x.shape[-1:]) for x in (q, qd, tau, w))
    H, h = zrp.mass_matrix_and_bias(puma, Q, QD, hand_wrench=W)
    assert H.shape == batch + (6, 6) and h.shape == shape
    assert zrp.mass_matrix(puma, Q).shape == batch + (6, 6)
    assert zrp.bias_forces(puma, Q, QD).shape == shape
    qdd = zrp.forward_dynamics(puma, Q, QD, TAU, hand_wrench=W)
    assert qdd.shape == shape
    flat_H, flat_h, flat_qdd = H.reshape(-1, 6, 6), h.reshape(-1, 6), qdd.reshape(-1, 6)
    for i in range(max(count, 1)):
        Hi, hi = zrp.mass_matrix_and_bias(puma, q[i], qd[i], hand_wrench=w[i])
        assert np.abs(Hi - flat_H[i]).max() <= EXACT
        assert np.abs(hi - flat_h[i]).max() <= EXACT
        qddi = zrp.forward_dynamics(puma, q[i], qd[i], tau[i], hand_wrench=w[i])
        assert np.abs(qddi - flat_qdd[i]).max() <= EXACT


def test_arguments_broadcast_over_the_batch(puma):
    q, qd, _ = random_states(puma, 4, seed=5)
    tau = np.arange(6.0)
    g = np.array([[0.0, 0.0, -386.0], [0.0, 0.0, -100.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    qdd = zrp.forward_dynamics(puma, q, qd[0], tau, gravity=g)
    for i in range(4):
        one = zrp.forward_dynamics(puma, q[i], qd[0], tau, gravity=g[i])
        assert np.abs(qdd[i] - one).max() <= EXACT
    # a batch of wrenches against one state
    w = np.random.default_rng(0).standard_normal((3, 6))
    h = zrp.bias_forces(puma, q[0], qd[0], hand_wrench=w)
    assert h.shape == (3, 6)
    assert np.abs(h[2] - zrp.bias_forces(puma, q[0], qd[0], hand_wrench=w[2])).max() <= EXACT


def test_large_batches_split_over_cores_give_the_same_numbers(puma, monkeypatch):
    q, qd, _ = random_states(puma, 3 * _jit.PARALLEL_MIN, seed=6)
    tau = np.random.default_rng(6).standard_normal(q.shape)
    H, h = zrp.mass_matrix_and_bias(puma, q, qd)
    qdd = zrp.forward_dynamics(puma, q, qd, tau)
    monkeypatch.setattr(_jit, "PARALLEL_MIN", 10**12)
    H1, h1 = zrp.mass_matrix_and_bias(puma, q, qd)
    assert np.abs(H - H1).max() <= EXACT and np.abs(h - h1).max() <= EXACT
    assert np.abs(qdd - zrp.forward_dynamics(puma, q, qd, tau)).max() <= EXACT


@numba.njit(nogil=True)
def _first_negative(values, out, start, stop):
    """A batch kernel of run_batch's form: copies its rows, returns its first failing one."""
    for i in range(start, stop):
        out[i] = values[i]
        if values[i] < 0.0:
            return i
    return -1


def test_run_batch_covers_every_state_and_reports_the_first_failure(monkeypatch):
    """Many chunks over the pool: every row written once, the smallest failing state returned
    whichever chunk finishes first, and -1 when none fails."""
    count = 10 * _jit.PARALLEL_MIN + 7
    values = np.arange(count, dtype=float)
    out = np.full(count, np.nan)
    assert _jit.run_batch(_first_negative, (values, out), count) == -1
    assert np.array_equal(out, values)
    values[[count - 3, 2 * _jit.PARALLEL_MIN + 1, 3 * _jit.PARALLEL_MIN]] = -1.0
    assert _jit.run_batch(_first_negative, (values, out), count) == 2 * _jit.PARALLEL_MIN + 1
    monkeypatch.setattr(_jit, "workers", lambda: 1)  # one core: one call, same answer
    assert _jit.run_batch(_first_negative, (values, out), count) == 2 * _jit.PARALLEL_MIN + 1


def test_run_batch_does_not_wait_for_helpers_that_never_run(monkeypatch):
    """On a loaded machine a helper thread may start late: the caller takes every chunk."""

    class Idle:
        def submit(self, fn):
            pass

    monkeypatch.setattr(_jit, "_pool", lambda size: Idle())
    count = 3 * _jit.PARALLEL_MIN
    values = np.arange(count, dtype=float)
    out = np.full(count, np.nan)
    values[count - 5] = -1.0
    assert _jit.run_batch(_first_negative, (values, out), count) == count - 5
    assert np.array_equal(out[:count - 5], values[:count - 5])


def test_empty_batch(puma):
    assert zrp.forward_dynamics(puma, np.zeros((0, 6)), np.zeros((0, 6)),
                                np.zeros((0, 6))).shape == (0, 6)
    assert zrp.mass_matrix(puma, np.zeros((0, 6))).shape == (0, 6, 6)


# -- bad input ------------------------------------------------------------------------------------


@pytest.mark.parametrize("call, name", [
    (lambda a: zrp.mass_matrix(a, np.zeros(5)), "q"),
    (lambda a: zrp.bias_forces(a, np.zeros(6), np.zeros(7)), "qd"),
    (lambda a: zrp.bias_forces(a, np.zeros(6), [0, 0, 0, np.nan, 0, 0]), "qd"),
    (lambda a: zrp.mass_matrix_and_bias(a, [np.inf] + [0] * 5, np.zeros(6)), "q"),
    (lambda a: zrp.forward_dynamics(a, np.zeros(6), np.zeros(6), np.zeros(5)), "tau"),
    (lambda a: zrp.forward_dynamics(a, np.zeros(6), np.zeros(6), "abc"), "tau"),
    (lambda a: zrp.bias_forces(a, np.zeros(6), np.zeros(6), gravity=[0, 0]), "gravity"),
    (lambda a: zrp.bias_forces(a, np.zeros(6), np.zeros(6), hand_wrench=np.ones(5)),
     "hand_wrench"),
    (lambda a: zrp.forward_dynamics(a, np.zeros((2, 6)), np.zeros((3, 6)), np.zeros(6)),
     "broadcast"),
])
def test_bad_arguments_are_named(puma, call, name):
    with pytest.raises(zrp.StateError, match=name):
        call(puma)


def test_massless_chain_is_refused(massless_hand):
    """A massless hand link cannot be accelerated: H is singular, eq 39 has no solution."""
    arm = massless_hand
    with pytest.raises(zrp.StateError, match="massless.toml.*not positive definite"):
        zrp.forward_dynamics(arm, np.zeros(6), np.zeros(6), np.zeros(6))
    # H itself is still available (and singular)
    H = zrp.mass_matrix(arm, np.zeros(6))
    assert np.abs(H[-1]).max() == 0.0
