"""Single-state calls: the compiled fast path gives the batch path's numbers and errors."""

from __future__ import annotations

import numpy as np
import pytest
from zrp.validation.states import random_states

import zrp

# The fast path runs the same compiled recursion as a batch: bit-identical results.
EXACT = 0.0


@pytest.fixture(scope="module")
def state(puma):
    q, qd, qdd = random_states(puma, 1, seed=9)
    return q[0], qd[0], qdd[0]


def test_fast_path_equals_the_batch(puma, state):
    q, qd, qdd = state
    tau = zrp.inverse_dynamics(puma, q, qd, qdd)
    batch = zrp.inverse_dynamics(puma, q[None], qd[None], qdd[None])[0]
    assert tau.shape == (6,) and np.abs(tau - batch).max() <= EXACT
    for method in ("auto", "paper", "articulated"):
        qdd_back = zrp.forward_dynamics(puma, q, qd, tau, method=method)
        batch = zrp.forward_dynamics(puma, q[None], qd[None], tau[None], method=method)[0]
        assert qdd_back.shape == (6,) and np.abs(qdd_back - batch).max() <= EXACT
        assert np.abs(qdd_back - qdd).max() <= 1e-9 * np.abs(qdd).max()


@pytest.mark.parametrize("convert", [
    lambda a: a.tolist(),                            # a list
    lambda a: np.repeat(a, 2)[::2],                  # a strided view
    lambda a: tuple(a),                              # a tuple
    lambda a: a.reshape(1, 6),                       # a batch of one
])
def test_other_inputs_take_the_general_path(puma, state, convert):
    q, qd, qdd = state
    tau = zrp.inverse_dynamics(puma, q, qd, qdd)
    other = zrp.inverse_dynamics(puma, convert(q), convert(qd), convert(qdd))
    assert np.abs(np.reshape(other, -1) - tau).max() <= EXACT
    qdd_back = zrp.forward_dynamics(puma, convert(q), convert(qd), convert(tau))
    assert np.abs(np.reshape(qdd_back, -1) - zrp.forward_dynamics(puma, q, qd, tau)).max() \
        <= EXACT


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_single_states_are_named(puma, state, bad):
    q, qd, qdd = state
    broken = qd.copy()
    broken[3] = bad
    with pytest.raises(zrp.StateError, match=r"qd: NaN or inf at index \(3,\)"):
        zrp.inverse_dynamics(puma, q, broken, qdd)
    with pytest.raises(zrp.StateError, match=r"qd: NaN or inf at index \(3,\)"):
        zrp.forward_dynamics(puma, q, broken, qdd)
    with pytest.raises(zrp.StateError, match=r"tau: NaN or inf at index \(3,\)"):
        zrp.forward_dynamics(puma, q, qd, broken)
    with pytest.raises(zrp.StateError, match=r"qd: NaN or inf at index \(3,\)"):
        zrp.inverse_dynamics_derivatives(puma, q, broken, qdd)
    with pytest.raises(zrp.StateError, match=r"tau: NaN or inf at index \(3,\)"):
        zrp.forward_dynamics_derivatives(puma, q, qd, broken)


def test_magnitudes_beyond_the_limit_are_named(puma, state):
    """The general path's rule (zrp.arm.MAX_MAGNITUDE) holds on the fast path too."""
    from zrp.arm import MAX_MAGNITUDE

    q, qd, qdd = state
    huge = q.copy()
    huge[2] = 10.0 * MAX_MAGNITUDE
    with pytest.raises(zrp.StateError, match=r"q: beyond .* in magnitude at index \(2,\)"):
        zrp.inverse_dynamics(puma, huge, qd, qdd)
    with pytest.raises(zrp.StateError, match=r"q: beyond .* in magnitude at index \(2,\)"):
        zrp.forward_dynamics(puma, huge, qd, qdd)


def test_wrong_sizes_are_named(puma, state):
    q, qd, qdd = state
    with pytest.raises(zrp.StateError, match="qdd has shape \\(5,\\).*6 joints"):
        zrp.inverse_dynamics(puma, q, qd, qdd[:5].copy())
    with pytest.raises(zrp.StateError, match="q has shape \\(7,\\).*6 joints"):
        zrp.forward_dynamics(puma, np.zeros(7), qd, qdd)


def test_loads_take_the_general_path(puma, state):
    """gravity and hand_wrench given: the general path, the same numbers as a batch."""
    q, qd, qdd = state
    w = np.arange(6.0)
    tau = zrp.inverse_dynamics(puma, q, qd, qdd, gravity=[0.0, 0.0, -100.0], hand_wrench=w)
    batch = zrp.inverse_dynamics(puma, q[None], qd[None], qdd[None],
                                 gravity=[0.0, 0.0, -100.0], hand_wrench=w[None])[0]
    assert np.abs(tau - batch).max() <= EXACT


def test_derivatives_fast_path_equals_the_batch_and_pinocchio(puma, state):
    """The single-state derivatives: bit-identical to a batch of one, and Pinocchio's
    computeRNEADerivatives / computeABADerivatives to 1e-9 relative, like the batch tests."""
    from test_derivatives import RTOL_ENGINE, pinocchio_derivatives, rel_error

    q, qd, qdd = state
    tau = zrp.inverse_dynamics(puma, q, qd, qdd)
    one = (*zrp.inverse_dynamics_derivatives(puma, q, qd, qdd),
           *zrp.forward_dynamics_derivatives(puma, q, qd, tau))
    batch = (*zrp.inverse_dynamics_derivatives(puma, q[None], qd[None], qdd[None]),
             *zrp.forward_dynamics_derivatives(puma, q[None], qd[None], tau[None]))
    ref = pinocchio_derivatives(puma, q[None], qd[None], qdd[None], tau[None])
    for a, b, r in zip(one, batch, ref, strict=True):
        assert a.shape == (6, 6) and np.abs(a - b[0]).max() <= EXACT
        assert rel_error(a, r[0]) < RTOL_ENGINE
    assert len({id(a) for a in one}) == 5 and all(a.base is None for a in one)  # no shared memory


def test_derivatives_fast_path_names_a_singular_H(massless_hand, state):
    q, qd, qdd = state
    with pytest.raises(zrp.StateError, match="not positive definite"):
        zrp.forward_dynamics_derivatives(massless_hand, q, qd, qdd)
