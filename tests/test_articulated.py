"""The O(n) articulated-body forward dynamics against Pinocchio's aba and the paper's method.

Accelerations are compared as the harness compares them (validation/compare.py): through the
mass matrix, ||H (qdd_a - qdd_b)|| / ||H qdd||, the relative difference of the joint efforts
that would produce them, which stays at round-off however ill-conditioned H is (the long
chains below have condition numbers up to ~1e9).
"""

from __future__ import annotations

import re

import numpy as np
import pin_direct
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st
from zrp.validation.compare import relative_errors
from zrp.validation.states import random_states
from zrp.validation.strategies import arms

import zrp
from zrp.examples import random_chain
from zrp.inverse_dynamics import inverse_dynamics

# Both methods and Pinocchio solve the same equations in double precision; the worst seen,
# H-weighted, is ~2e-13 (n = 96); 1e-9 is the bar the harness applies.
RTOL = 1e-9
# The same compiled code for a batch and for one state: bit-identical.
EXACT = 0.0
STATES_PER_ARM = 10
seeds = st.integers(0, 2**32 - 1)


def _weighted(H: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    rel, _, _ = relative_errors(a, b, weight=H)
    return float(rel.max())


def _pin_aba(arm, q, qd, tau, wrench=None) -> np.ndarray:
    model, data, _ = pin_direct.build(arm)
    out = []
    for i in range(len(q)):
        if wrench is None:
            out.append(pin.aba(model, data, q[i], qd[i], tau[i]))
        else:
            fext = pin_direct.hand_fext(model, data, q[i], wrench[i])
            out.append(pin.aba(model, data, q[i], qd[i], tau[i], fext))
    return np.array(out)


def _check(arm, q, qd, tau, wrench=None) -> None:
    """articulated == paper == pinocchio.aba, H-weighted, to RTOL."""
    kwargs = {} if wrench is None else {"hand_wrench": wrench}
    art = zrp.forward_dynamics(arm, q, qd, tau, method="articulated", **kwargs)
    paper = zrp.forward_dynamics(arm, q, qd, tau, method="paper", **kwargs)
    ref = _pin_aba(arm, q, qd, tau, wrench)
    H = zrp.mass_matrix(arm, q)
    assert _weighted(H, art, ref) <= RTOL
    assert _weighted(H, art, paper) <= RTOL
    assert _weighted(H, paper, ref) <= RTOL


@pytest.mark.parametrize("joint_types", ["R", "P", "RP"])
@given(data=st.data())
def test_articulated_matches_pinocchio_and_the_papers_method(joint_types, data):
    """Random arms (both collars, gravity in any direction), with and without a hand wrench."""
    arm = data.draw(arms(joint_types=joint_types), label="arm")
    seed = data.draw(seeds, label="seed")
    q, qd, _ = random_states(arm, STATES_PER_ARM, seed)
    rng = np.random.default_rng(seed)
    tau = rng.standard_normal(q.shape)
    _check(arm, q, qd, tau)
    _check(arm, q, qd, tau, rng.standard_normal((STATES_PER_ARM, 6)))


@pytest.mark.parametrize("n, joint_types", [(24, "RP"), (96, "R"), (192, "RP")])
def test_long_chains_agree(n, joint_types):
    """Long random chains, up to 192 joints, a few states each (revolute and prismatic, both
    collars, a hand wrench)."""
    arm = random_chain(n, seed=n, joint_types=joint_types)
    assert 0 < arm.prismatic.sum() < n or joint_types == "R"
    q, qd, qdd = random_states(arm, 3, seed=n)
    tau = inverse_dynamics(arm, q, qd, qdd)
    wrench = np.random.default_rng(n).standard_normal((3, 6))
    _check(arm, q, qd, tau, wrench)
    # and it inverts the inverse dynamics
    H = zrp.mass_matrix(arm, q)
    assert _weighted(H, zrp.forward_dynamics(arm, q, qd, tau, method="articulated"), qdd) <= RTOL


def test_paper_arm(puma):
    q, qd, _ = random_states(puma, 50, seed=4)
    tau = 100.0 * np.random.default_rng(4).standard_normal(q.shape)
    _check(puma, q, qd, tau)


def test_auto_picks_by_the_number_of_joints(puma, monkeypatch):
    from zrp import direct_dynamics

    q, qd, _ = random_states(puma, 3, seed=1)
    tau = np.ones_like(q)
    art = zrp.forward_dynamics(puma, q, qd, tau, method="articulated")
    paper = zrp.forward_dynamics(puma, q, qd, tau, method="paper")
    assert not np.array_equal(art, paper)  # two computations, equal to round-off only
    monkeypatch.setattr(direct_dynamics, "ARTICULATED_FROM", puma.n)
    assert np.array_equal(zrp.forward_dynamics(puma, q, qd, tau), art)
    monkeypatch.setattr(direct_dynamics, "ARTICULATED_FROM", puma.n + 1)
    assert np.array_equal(zrp.forward_dynamics(puma, q, qd, tau), paper)


def test_batches_equal_single_states(puma):
    q, qd, _ = random_states(puma, 6, seed=2)
    tau = np.random.default_rng(2).standard_normal(q.shape)
    w = np.random.default_rng(3).standard_normal((6, 6))
    batch = zrp.forward_dynamics(puma, q.reshape(2, 3, 6), qd.reshape(2, 3, 6),
                                 tau.reshape(2, 3, 6), hand_wrench=w.reshape(2, 3, 6),
                                 method="articulated").reshape(6, 6)
    for i in range(6):
        one = zrp.forward_dynamics(puma, q[i], qd[i], tau[i], hand_wrench=w[i],
                                   method="articulated")
        assert np.abs(one - batch[i]).max() <= EXACT


def test_unknown_method_is_named(puma):
    with pytest.raises(zrp.StateError, match="method must be one of auto, paper, articulated"):
        zrp.forward_dynamics(puma, np.zeros(6), np.zeros(6), np.zeros(6), method="aba")


def test_crb_is_the_deprecated_name_of_the_papers_method(puma):
    """"crb" named the paper's LDL^T path, while the composite-rigid-body recursion is
    mass_matrix's: it still works, with a DeprecationWarning pointing at the caller."""
    q, qd, _ = random_states(puma, 3, seed=1)
    tau = np.ones_like(q)
    paper = zrp.forward_dynamics(puma, q, qd, tau, method="paper")
    with pytest.warns(DeprecationWarning, match=re.escape(
            "forward_dynamics(..., method='crb') is deprecated; use method='paper'")) as said:
        old = zrp.forward_dynamics(puma, q, qd, tau, method="crb")
    assert np.array_equal(old, paper) and said[0].filename == __file__
    with pytest.warns(DeprecationWarning):
        one = zrp.forward_dynamics(puma, q[0], qd[0], tau[0], method="crb")
    assert np.array_equal(one, zrp.forward_dynamics(puma, q[0], qd[0], tau[0], method="paper"))


@pytest.mark.parametrize("method", ["paper", "articulated"])
@pytest.mark.parametrize("batch", [(), (2,)])
def test_massless_chain_is_refused(massless_hand, method, batch):
    zeros = np.zeros(batch + (6,))
    with pytest.raises(zrp.StateError, match="massless.toml.*not positive definite"):
        zrp.forward_dynamics(massless_hand, zeros, zeros, zeros, method=method)


def test_operation_count_grows_linearly():
    """O(n): every further revolute (prismatic) joint costs the same operations."""
    from zrp.opcount import count_operations

    def count(types):
        c = count_operations("forward_dynamics", random_chain(len(types), seed=3,
                                                              joint_types=types[0]),
                             method="articulated")
        return c.m, c.a, c.t

    for kind in "RP":
        counts = [count(kind * n) for n in (3, 4, 5, 6)]
        steps = {tuple(y - x for x, y in zip(a, b, strict=True))
                 for a, b in zip(counts[:-1], counts[1:], strict=True)}
        assert len(steps) == 1, steps
    paper = count_operations("forward_dynamics", random_chain(12, seed=3), method="paper")
    art = count_operations("forward_dynamics", random_chain(12, seed=3), method="articulated")
    assert art.m < paper.m  # at 12 joints the O(n^3) method already costs more


# -- the mass matrix by the composite-rigid-body recursion --------------------------------------


def _pin_crba(arm, q) -> np.ndarray:
    model, data, _ = pin_direct.build(arm)
    out = []
    for qi in q:
        M = pin.crba(model, data, qi)
        out.append(np.triu(M) + np.triu(M, 1).T)  # crba fills the upper triangle only
    return np.array(out)


@pytest.mark.parametrize("n, joint_types", [(1, "P"), (7, "RP"), (48, "RP"), (192, "RP")])
def test_mass_matrix_of_long_chains(n, joint_types):
    """H by the composite-rigid-body recursion against pinocchio.crba and against the paper's
    recursion (the qdd columns of mass_matrix_and_bias), up to 192 joints."""
    arm = random_chain(n, seed=n + 1, joint_types=joint_types)
    q, qd, _ = random_states(arm, 3, seed=n)
    H = zrp.mass_matrix(arm, q)
    paper, _ = zrp.mass_matrix_and_bias(arm, q, qd)
    ref = _pin_crba(arm, q)
    scale = np.abs(ref).max(axis=(1, 2))
    assert np.all(np.abs(H - ref).max(axis=(1, 2)) <= RTOL * scale)
    assert np.all(np.abs(H - paper).max(axis=(1, 2)) <= RTOL * scale)
    assert np.array_equal(H, np.swapaxes(H, 1, 2))


def test_simulate_uses_the_auto_method(puma, monkeypatch):
    """simulate integrates with forward_dynamics' "auto" choice (here the articulated one)."""
    from zrp import direct_dynamics

    calls = []
    kernel = direct_dynamics._articulated_batch

    def counted(*args):
        calls.append(args[-1] - args[-2])
        return kernel(*args)

    monkeypatch.setattr(direct_dynamics, "_articulated_batch", counted)
    res = zrp.simulate(puma, np.zeros(6), np.zeros(6), None, t_end=0.01, dt=0.005, method="rk4")
    assert len(calls) == 1 + 2 * 4  # the first sample, then four stages per RK4 step
    monkeypatch.setattr(direct_dynamics, "ARTICULATED_FROM", puma.n + 1)
    calls.clear()
    again = zrp.simulate(puma, np.zeros(6), np.zeros(6), None, t_end=0.01, dt=0.005,
                         method="rk4")
    assert not calls  # "auto" now takes the paper's method: the same motion to round-off
    assert np.abs(again.q - res.q).max() <= 1e-12 * max(1.0, np.abs(res.q).max())
