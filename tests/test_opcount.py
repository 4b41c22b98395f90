"""Operation counts (issue 8): counted on the kernels' own source, against the paper's figures.

The paper: inverse dynamics r(136m + 118a + 2t) + p(139m + 118a + 2t), i.e. 816m + 708a + 12t
for a 6R arm; direct dynamics 2468m + 1879a + 12t (6R).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

import zrp
from zrp.cli import main
from zrp.inverse_dynamics import inverse_dynamics, joint_reactions
from zrp.opcount import (
    PAPER_DIRECT_DYNAMICS_6R,
    OpCount,
    count_call,
    count_operations,
    paper_inverse_dynamics,
)

# The counted run is the kernels' Python source on Python floats: the same IEEE operations in
# the same order as the compiled code, so results agree to the last bits (the compiler may
# still contract a multiply and an add, one rounding less).
RTOL_COUNTED = 1e-13


def chain(types: str, seed: int = 0) -> zrp.Arm:
    """An SI arm of joint types ``types`` with generic numbers (no zero components)."""
    rng = np.random.default_rng(seed)
    n = len(types)
    axes = rng.standard_normal((n, 3))
    return zrp.Arm(
        axes=axes / np.linalg.norm(axes, axis=1, keepdims=True),
        c=rng.uniform(0.05, 0.3, (n, 3)),
        d=rng.uniform(0.05, 0.3, (n, 3)),
        mass=rng.uniform(0.5, 2.0, n),
        inertia=[np.diag(rng.uniform(0.01, 0.02, 3)) for _ in range(n)],
        prismatic=[t == "P" for t in types],
        distal=[t == "P" and k % 2 == 1 for k, t in enumerate(types)],
        gravity=[0.0, 0.0, -9.81],
    )


def _mat(c: OpCount) -> tuple[int, int, int]:
    return c.m, c.a, c.t


# -- the counter itself ------------------------------------------------------------------------


@numba.njit
def _scaled_difference(x, y):
    return x * y - y


@numba.njit
def _tiny_kernel(a, out):
    s = math.sin(a[0])
    out[0] = _scaled_difference(a[0], a[1]) / 2.0 + s
    out[1] = -a[1] + math.sqrt(a[0])


def test_counter_counts_each_kind_and_writes_results_back():
    a = np.array([0.5, 2.0])
    out = np.zeros(2)
    c = count_call(_tiny_kernel, a, out)
    assert (c.mul, c.add, c.div, c.trig, c.sqrt, c.neg) == (1, 3, 1, 1, 1, 1)
    assert (c.m, c.a, c.t) == (2, 3, 1)  # divisions count as multiplications, negation free
    compiled = np.zeros(2)
    _tiny_kernel(a, compiled)
    np.testing.assert_allclose(out, compiled, rtol=RTOL_COUNTED, atol=0)


# -- inverse dynamics ----------------------------------------------------------------------------


def test_counts_are_positive_and_deterministic(puma):
    first = count_operations("inverse_dynamics", puma, seed=1)
    again = count_operations("inverse_dynamics", puma, seed=2)
    assert _mat(first) == _mat(again)
    assert first.mul > 0 and first.add > 0 and first.trig > 0


def test_paper_arm_inverse_dynamics_at_or_below_the_papers_count(puma):
    ours = count_operations("inverse_dynamics", puma)
    paper = paper_inverse_dynamics(puma)
    assert _mat(paper) == (816, 708, 12)
    assert ours.m <= 816 and ours.a <= 708 and ours.t == 12


def _increments(counts: list[OpCount]) -> set[tuple[int, int, int]]:
    return {(b.m - a.m, b.a - a.a, b.t - a.t) for a, b in zip(counts[:-1], counts[1:], strict=True)}


def test_counts_scale_linearly_with_the_joints():
    """Each revolute and each prismatic joint costs a fixed amount, at or below the paper's
    136m + 118a + 2t and 139m + 118a + 2t; a mixed arm's count is predicted by them."""
    revolute = _increments([count_operations("inverse_dynamics", chain("R" * n))
                            for n in range(2, 8)])
    assert len(revolute) == 1
    ((rm, ra, rt),) = revolute
    assert rm <= 136 and ra <= 118 and rt == 2
    prismatic = _increments([count_operations("inverse_dynamics", chain("R" + "P" * k + "R"))
                             for k in range(0, 5)])
    assert len(prismatic) == 1
    ((pm, pa, pt),) = prismatic
    assert pm <= 139 and pa <= 118 and pt == 0
    base = count_operations("inverse_dynamics", chain("RR"))
    for middle in ("PRP", "RRPPR", "PPPR"):
        got = count_operations("inverse_dynamics", chain("R" + middle + "R", seed=3))
        r, p = middle.count("R"), middle.count("P")
        assert _mat(got) == (base.m + r * rm + p * pm, base.a + r * ra + p * pa, base.t + 2 * r)


def test_counting_follows_the_code():
    """One joint costs far less than six; a hand wrench costs more; no prismatic trig."""
    one = count_operations("inverse_dynamics", chain("R"))
    six = count_operations("inverse_dynamics", chain("RRRRRR"))
    assert one.m * 4 < six.m and one.a * 4 < six.a and one.t == 2
    loaded = count_operations("inverse_dynamics", chain("RRRRRR"), hand_wrench=np.ones(6))
    assert loaded.m > six.m and loaded.a > six.a
    assert count_operations("inverse_dynamics", chain("PPP")).t == 0


@pytest.mark.parametrize("types", ["RRRRRR", "RPRPR", "PP", "R"])
def test_counted_run_returns_the_compiled_torques(types):
    arm = chain(types, seed=7)
    rng = np.random.default_rng(7)
    state = {k: rng.standard_normal(arm.n) for k in ("q", "qd", "qdd")}
    wrench = rng.standard_normal(6)
    for kwargs in ({}, {"hand_wrench": wrench}):
        counted = count_operations("inverse_dynamics", arm, state=state, **kwargs)
        compiled = inverse_dynamics(arm, state["q"], state["qd"], state["qdd"], **kwargs)
        np.testing.assert_allclose(counted.result, compiled, rtol=RTOL_COUNTED,
                                   atol=RTOL_COUNTED * np.abs(compiled).max())
    N, T = count_operations("joint_reactions", arm, state=state).result
    N0, T0 = joint_reactions(arm, state["q"], state["qd"], state["qdd"])
    np.testing.assert_allclose(N, N0, rtol=RTOL_COUNTED, atol=RTOL_COUNTED * np.abs(N0).max())
    np.testing.assert_allclose(T, T0, rtol=RTOL_COUNTED, atol=RTOL_COUNTED * np.abs(T0).max())


# -- direct dynamics (zrp/direct_dynamics.py kernels, counted the same way) ----------------------


def test_direct_dynamics_counts_and_results(puma):
    rng = np.random.default_rng(4)
    state = {k: rng.standard_normal(6) for k in ("q", "qd", "tau")}
    hc = count_operations("mass_matrix_and_bias", puma, state=state)
    fd = count_operations("forward_dynamics", puma, state=state, method="paper")
    assert hc.t == 12 and fd.t == 12
    assert 0 < hc.m < fd.m and 0 < hc.a < fd.a  # forward dynamics also solves eq 39
    # the paper's direct dynamics before integration (H, C + g and the solution of eq 39)
    assert _mat(PAPER_DIRECT_DYNAMICS_6R) == (2468, 1879, 12)
    assert fd.m <= PAPER_DIRECT_DYNAMICS_6R.m and fd.a <= PAPER_DIRECT_DYNAMICS_6R.a
    H, h = zrp.mass_matrix_and_bias(puma, state["q"], state["qd"])
    np.testing.assert_allclose(hc.result[0], H, rtol=RTOL_COUNTED,
                               atol=RTOL_COUNTED * np.abs(H).max())
    np.testing.assert_allclose(hc.result[1], h, rtol=RTOL_COUNTED,
                               atol=RTOL_COUNTED * np.abs(h).max())
    for method in ("paper", "articulated"):
        counted = count_operations("forward_dynamics", puma, state=state, method=method)
        qdd = zrp.forward_dynamics(puma, state["q"], state["qd"], state["tau"], method=method)
        np.testing.assert_allclose(counted.result, qdd, rtol=RTOL_COUNTED,
                                   atol=RTOL_COUNTED * np.abs(qdd).max())


# -- derivatives (zrp/derivatives.py kernels) --------------------------------------------------


@pytest.mark.parametrize("types", ["RRRRRR", "RPRPR", "PP"])
def test_derivative_counts_and_results(types):
    """Counted on the compiled kernels' source; the counted run's numbers are the compiled
    ones. Cost: O(n) per link plus 6-vector dot products per pair of joints, so the ID
    derivatives stay within a few inverse dynamics (~4.4x for 6R), the FD ones add the
    factorisation and its substitutions (~1.3x more)."""
    arm = chain(types, seed=3)
    rng = np.random.default_rng(3)
    state = {k: rng.standard_normal(arm.n) for k in ("q", "qd", "qdd", "tau")}
    wrench = rng.standard_normal(6)
    ident = count_operations("inverse_dynamics", arm, state=state)
    for kwargs in ({}, {"hand_wrench": wrench}):
        idd = count_operations("inverse_dynamics_derivatives", arm, state=state, **kwargs)
        fdd = count_operations("forward_dynamics_derivatives", arm, state=state, **kwargs)
        assert idd.t == fdd.t == 2 * types.count("R")
        assert ident.m < idd.m < fdd.m and ident.a < idd.a < fdd.a
        compiled = (*zrp.inverse_dynamics_derivatives(arm, state["q"], state["qd"], state["qdd"],
                                                      **kwargs),
                    *zrp.forward_dynamics_derivatives(arm, state["q"], state["qd"], state["tau"],
                                                      **kwargs))
        for a, b in zip((*idd.result, *fdd.result), compiled, strict=True):
            np.testing.assert_allclose(a, b, rtol=RTOL_COUNTED,
                                       atol=RTOL_COUNTED * np.abs(b).max())
    if types == "RRRRRR":
        assert idd.m < 5 * ident.m


# -- zrp opcount ---------------------------------------------------------------------------------


def test_opcount_command_prints_zrp_and_paper_counts(puma, capsys, tmp_path):
    assert main(["opcount"]) == 0
    out = capsys.readouterr().out
    ours = count_operations("inverse_dynamics", puma)
    hc = count_operations("mass_matrix_and_bias", puma)
    assert f"{ours.m:>6} {ours.a:>6} {ours.t:>5}" in out
    assert f"{hc.m:>6} {hc.a:>6} {hc.t:>5}" in out
    assert "   816    708    12" in out and "  2468   1879    12" in out
    idd = count_operations("inverse_dynamics_derivatives", puma)
    assert "zrp.inverse_dynamics_derivatives" in out
    assert f"{idd.m:>6} {idd.a:>6} {idd.t:>5}   {idd.m / ours.m:5.1f}x m" in out
    path = tmp_path / "arm.toml"
    zrp.dump(puma, path)
    assert main(["opcount", str(path)]) == 0
    from_file = capsys.readouterr().out.splitlines()
    assert from_file[1:len(out.splitlines())] == out.splitlines()[1:]
    # the file loader's warning about Table 2's link 4 inertia is passed on
    assert "triangle inequality" in from_file[-1]


@pytest.mark.parametrize("name, message", [("missing.toml", "missing.toml"),
                                           ("arm.txt", "unknown file type")])
def test_opcount_command_refuses_bad_files(tmp_path, capsys, name, message):
    path = tmp_path / name
    if name.endswith(".txt"):
        path.write_text("not an arm")
    assert main(["opcount", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and message in captured.err
