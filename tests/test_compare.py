"""The comparison records: the relative error measure, worst states, JSON round trips, and the
seeded states they name."""

from __future__ import annotations

import json

import numpy as np
import pin_direct
import pinocchio as pin
import pytest
from zrp.validation.compare import (
    ABS_FLOOR,
    ERROR_BINS,
    FLOOR_FRACTION,
    QUANTITIES,
    QUANTITY_INPUTS,
    Accumulator,
    EngineInfo,
    ErrorHistogram,
    ModelInfo,
    QuantityComparison,
    RoundTrip,
    Throughput,
    ValidationRun,
    compare_values,
    relative_errors,
    unit_acceleration_effort,
)
from zrp.validation.quantities import TABLE
from zrp.validation.states import (
    CHUNK,
    effort_scale,
    random_states,
    sampling_ranges,
    state_at,
    state_chunks,
    state_set,
)

from zrp.errors import StateError

# The error measure is a few float operations on given numbers: exact up to one rounding.
EXACT = 1e-15


def _states(N: int, n: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(3)
    return {k: rng.standard_normal((N, n)) for k in ("q", "qd", "qdd", "tau")}


def test_relative_error_is_inf_norm_of_difference_over_larger_value():
    a = np.array([[1.0, -4.0], [2.0, 0.5], [10.0, 10.0]])
    b = np.array([[1.0, -4.4], [2.5, 0.5], [10.0, 10.0]])
    rel, err, floor = relative_errors(a, b)
    np.testing.assert_allclose(err, [0.4, 0.5, 0.0], rtol=EXACT, atol=EXACT)
    # denominators: max(|a|_inf, |b|_inf) = 4.4, 2.5, 10
    np.testing.assert_allclose(rel, [0.4 / 4.4, 0.5 / 2.5, 0.0], rtol=EXACT, atol=EXACT)
    # median of the per-state sizes (4.4, 2.5, 10) is 4.4
    assert floor == pytest.approx(FLOOR_FRACTION * 4.4, rel=EXACT)


def test_floor_keeps_near_zero_states_from_blowing_up():
    a = np.array([[1.0], [1.0], [1.0], [1e-12]])
    b = np.array([[1.0], [1.0], [1.0], [2e-12]])
    rel, _, floor = relative_errors(a, b)
    assert floor == pytest.approx(FLOOR_FRACTION, rel=EXACT)
    # 1e-12 difference measured against the floor, not against 2e-12
    assert rel[3] == pytest.approx(1e-12 / FLOOR_FRACTION, rel=EXACT)


def test_all_zero_quantity_uses_absolute_floor():
    rel, _, floor = relative_errors(np.zeros((3, 2)), np.full((3, 2), 1e-20))
    assert floor == ABS_FLOOR
    np.testing.assert_allclose(rel, 1e-20 / ABS_FLOOR, rtol=EXACT)


def test_non_finite_values_are_infinitely_wrong():
    a = np.ones((3, 2))
    b = a.copy()
    b[1, 0] = np.nan
    rel, err, _ = relative_errors(a, b)
    assert rel.tolist() == [0.0, np.inf, 0.0]
    assert np.isinf(err[1])


def test_shapes_must_match():
    with pytest.raises(ValueError, match="shapes"):
        relative_errors(np.ones((2, 3)), np.ones((2, 4)))


def test_compare_values_names_the_worst_state_and_its_inputs():
    N, n = 20, 3
    states = _states(N, n)
    a = np.ones((N, n, n))
    b = a.copy()
    b[13, 2, 1] += 1e-6
    c = compare_values("mass_matrix", a, b, engine_a="x", engine_b="y", model="m",
                       tolerance=1e-9, states=states, seed=5)
    assert not c.passed
    assert c.worst_index == 13
    assert c.max_rel == pytest.approx(1e-6 / (1 + 1e-6), rel=1e-12)
    assert c.max_abs == pytest.approx(1e-6, rel=1e-9)
    assert set(c.worst_state) == {"q"}
    assert c.worst_state["q"] == states["q"][13].tolist()
    assert c.worst_values["y"][2 * n + 1] == pytest.approx(1 + 1e-6, rel=EXACT)
    assert c.seed == 5 and c.pair == "x vs y"
    ok = compare_values("forward_dynamics", a[:, 0], a[:, 0] * (1 + 1e-12), engine_a="x",
                        engine_b="y", model="m", tolerance=1e-9, states=states, seed=5)
    assert ok.passed and set(ok.worst_state) == {"q", "qd", "tau"}


def test_every_quantity_has_its_inputs():
    # a chain's quantities are QUANTITIES; a whole robot's have their inputs too
    assert set(QUANTITIES) < set(QUANTITY_INPUTS) == set(TABLE)
    with pytest.raises(ValueError, match="unknown quantity"):
        compare_values("torque", np.ones((1, 1)), np.ones((1, 1)), engine_a="a", engine_b="b",
                       model="m", tolerance=0, states=_states(1, 1), seed=0)


def _run(fail: bool) -> ValidationRun:
    states = _states(4, 2)
    a = np.ones((4, 2))
    comps = [compare_values("inverse_dynamics", a, a * (1 + (1e-3 if fail else 0.0)),
                            engine_a="zrp[m]", engine_b="pinocchio[m]", model="m",
                            tolerance=1e-9, states=states, seed=0)]
    return ValidationRun(
        command="zrp validate", seed=0, states=4, tolerance=1e-9,
        models=[ModelInfo("m", "built-in", "builtin", 2, "RP", ["note"], ["warning"])],
        engines=[EngineInfo("zrp[m]", "0.1.0", "m"), EngineInfo("pinocchio[m]", "4.1", "m")],
        comparisons=comps, throughput=[Throughput("zrp[m]", "inverse_dynamics", "m", 0.5, 4)],
        round_trips=[RoundTrip("m: ZRP -> URDF -> ZRP", True, 1e-16, "ok")],
        worked_example={"t": np.arange(3.0), "checks": [{"name": "x", "passed": True}]},
        started="2024-01-01T00:00:00+00:00", duration_s=1.5,
    )


def test_run_verdict_and_failures():
    assert _run(False).passed and _run(False).failures == []
    bad = _run(True)
    assert not bad.passed
    assert [c.quantity for c in bad.failures] == ["inverse_dynamics"]
    trip_failed = ValidationRun(**{**_run(False).__dict__,
                                   "round_trips": [RoundTrip("x", False, 1.0, "bad")]})
    assert not trip_failed.passed


def test_run_json_round_trip():
    run = _run(True)
    text = run.to_json()
    d = json.loads(text)
    assert d["passed"] is False and d["schema"] == 2
    assert d["worked_example"]["t"] == [0.0, 1.0, 2.0]
    back = ValidationRun.from_json(text)
    assert back.models == run.models and back.engines == run.engines
    c, c0 = back.comparisons[0], run.comparisons[0]
    assert c.worst_state == c0.worst_state and c.worst_index == c0.worst_index
    # the distribution comes back as its counts
    assert np.array_equal(c.histogram.counts, c0.histogram.counts) and c.histogram.total == 4
    assert back.passed == run.passed


def test_infinite_errors_survive_json():
    c = QuantityComparison("hand_pose", "a", "b", "m", 1e-9, np.inf, np.inf, False,
                           ErrorHistogram.of(np.array([np.inf, 0.0])), 0, {"q": [0.0]}, 0)
    d = json.loads(json.dumps(c.to_dict(), allow_nan=False))
    back = QuantityComparison.from_dict(d)
    assert back.max_rel == np.inf
    assert (back.histogram.nonfinite, back.histogram.zeros, back.histogram.total) == (1, 1, 2)


def test_histogram_bins_errors_on_the_shared_edges():
    rel = np.array([0.0, 1e-30, 2e-16, 3e-16, 5e-10, 1e9, np.inf, np.nan])
    h = ErrorHistogram.of(rel)
    assert (h.zeros, h.nonfinite, h.total) == (1, 2, 8)
    # five bins per decade: 2e-16 and 3e-16 fall in neighbouring bins
    k = np.searchsorted(ERROR_BINS, [2e-16, 3e-16, 5e-10], side="right") - 1
    assert h.counts[k[0]] == 1 and h.counts[k[1]] == 1 and h.counts[k[2]] == 1
    # beyond the edges: counted in the end bins
    assert h.counts[0] == 1 and h.counts[-1] == 1
    assert ERROR_BINS[0] == 1e-24 and ERROR_BINS[-1] == pytest.approx(1e6)


def test_accumulated_chunks_equal_one_comparison():
    # the same comparison added in three chunks as at once: same maxima, worst state, counts
    # (the floor is fixed by the first chunk, so it is given the same here)
    rng = np.random.default_rng(8)
    N = 3000
    states = _states(N, 3)
    a = rng.standard_normal((N, 3))
    b = a * (1 + 1e-12 * rng.standard_normal((N, 3)))
    whole = compare_values("inverse_dynamics", a, b, engine_a="x", engine_b="y", model="m",
                           tolerance=1e-9, states=states, seed=1)
    acc = Accumulator("inverse_dynamics", "x", "y", model="m", tolerance=1e-9, seed=1)
    acc.floor = whole.floor
    for lo, hi in ((0, 1000), (1000, 2500), (2500, N)):
        acc.add(lo, a[lo:hi], b[lo:hi], {k: v[lo:hi] for k, v in states.items()})
    parts = acc.result()
    assert parts.worst_index == whole.worst_index and parts.max_rel == whole.max_rel
    assert parts.max_abs == whole.max_abs and parts.worst_state == whole.worst_state
    assert parts.worst_values == whole.worst_values and parts.states == N
    assert np.array_equal(parts.histogram.counts, whole.histogram.counts)
    # an engine that gave nothing on a chunk: those states are not finite, the pair fails
    acc.add(N, None, b[:10], {k: v[:10] for k, v in states.items()})
    failed = acc.result()
    assert not failed.passed and failed.max_rel == np.inf and failed.worst_index == N
    assert failed.histogram.nonfinite == 10


def test_effort_floor_from_the_mass_matrix():
    # efforts that all nearly cancel (1e-11) on an arm whose mass matrix entries are 2.5e-3:
    # round-off of 1e-18 is judged against the effort of a unit acceleration
    M = np.full((3, 2, 2), 2.5e-3)
    M[1] *= 2.0
    scale = unit_acceleration_effort([M, M * (1 + 1e-15)])
    assert scale == pytest.approx(2.5e-3, rel=1e-12)
    a = np.full((3, 2), 1e-11)
    rel, _, floor = relative_errors(a, a + 1e-18, scale)
    assert floor == pytest.approx(FLOOR_FRACTION * 2.5e-3, rel=1e-12)
    np.testing.assert_allclose(rel, 1e-18 / floor, rtol=1e-6)
    assert unit_acceleration_effort([None]) == 0.0


# -- the states a comparison names -----------------------------------------------------------


def test_state_sets_are_reproducible_and_within_limits(puma):
    limits = np.array([[-1.0, 2.0], [-np.inf, np.inf], [0.0, 0.5], [-3, 3], [-2, 2], [-1, 1]])
    arm = puma.replace(limits=limits).to_si()
    s = state_set(arm, 2000, seed=9)
    again = state_set(arm, 2000, seed=9)
    for k, v in s.arrays().items():
        assert np.array_equal(v, again.arrays()[k])
        assert v.shape == (2000, 6)
    # the same q, qd, qdd as random_states, so a worst state can be drawn either way
    for a, b in zip(random_states(arm, 2000, 9), (s.q, s.qd, s.qdd), strict=True):
        assert np.array_equal(a, b)
    finite = np.isfinite(limits)
    lo = np.where(finite[:, 0], limits[:, 0], -np.pi)
    hi = np.where(finite[:, 1], limits[:, 1], np.pi)
    assert np.all(s.q >= lo) and np.all(s.q <= hi)
    assert s.state(17)["tau"] == s.tau[17].tolist()
    assert not np.array_equal(state_set(arm, 10, seed=10).q, s.q[:10])


def test_revolute_ranges_wider_than_a_turn_are_drawn_over_one_turn(puma):
    """iris.urdf's rotors have +-1e16 rad ("unlimited"): drawn there, sin and cos keep few
    digits and MuJoCo's finite differences lose their 1e-6 step in the angle's round-off."""
    limits = np.array([[-1e16, 1e16], [-2 * np.pi, 2 * np.pi], [0.0, 10.0], [-20.0, -1.0],
                       [-1.0, 2.0], [-np.inf, np.inf]])
    arm = puma.replace(limits=limits).to_si()
    lo, hi = sampling_ranges(arm)
    # one turn about zero, or the turn at the end nearer zero
    np.testing.assert_allclose(lo, [-np.pi, -np.pi, 0.0, -1.0 - 2 * np.pi, -1.0, -np.pi], rtol=0,
                               atol=1e-15)
    np.testing.assert_allclose(hi, [np.pi, np.pi, 2 * np.pi, -1.0, 2.0, np.pi],
                               rtol=0, atol=1e-15)
    q = random_states(arm, 5000, seed=3)[0]
    assert np.all(q >= lo) and np.all(q <= hi)
    assert np.all(q.max(axis=0) - q.min(axis=0) > 0.99 * (hi - lo))  # the whole turn is used
    # a prismatic joint keeps its range, however long
    slide = puma.replace(prismatic=np.r_[True, puma.prismatic[1:]],
                         limits=np.r_[[[-100.0, 100.0]], limits[1:]])
    assert sampling_ranges(slide)[0][0] == -100.0 and sampling_ranges(slide)[1][0] == 100.0


def test_large_state_sets_come_in_chunks_each_state_drawn_again_alone(puma):
    arm = puma.to_si()
    count = 2 * CHUNK + 123
    chunks = list(state_chunks(arm, count, seed=4))
    assert [start for start, _ in chunks] == [0, CHUNK, 2 * CHUNK]
    assert [c.count for _, c in chunks] == [CHUNK, CHUNK, 123]
    whole = state_set(arm, count, seed=4)
    assert whole.count == count
    # chunks are independent draws, not repeats of each other
    assert not np.array_equal(chunks[0][1].q[:123], chunks[2][1].q)
    for index in (0, CHUNK - 1, CHUNK, count - 1):
        assert state_at(arm, count, 4, index) == whole.state(index)
    # a set of one chunk is random_states' draw, whatever its size
    assert np.array_equal(state_set(arm, CHUNK, 4).q, random_states(arm, CHUNK, 4)[0])
    with pytest.raises(StateError, match="index"):
        state_at(arm, count, 4, count)


def test_random_efforts_are_of_the_arms_size(puma):
    # tau is drawn with an effort that holds the arm up and accelerates it at 1 rad/s^2: it
    # bounds every static (gravity) torque, and not by much (Pinocchio's static torques)
    si = puma.to_si()
    scale = effort_scale(si)
    model, data, _ = pin_direct.build(si)
    q = random_states(si, 500, seed=2)[0]
    static = np.abs([pin.rnea(model, data, x, np.zeros(6), np.zeros(6)) for x in q])
    assert np.all(static <= scale)
    assert np.all(static.max(axis=0)[1:3] > 0.2 * scale[1:3])  # the joints gravity loads
    s = state_set(si, 20000, seed=1)
    # a sample standard deviation of 20000 normal draws is within 1/sqrt(2 N) = 0.5% (one
    # sigma) of the true one: 3% is six sigma
    np.testing.assert_allclose(s.tau.std(axis=0), scale, rtol=0.03)


def test_a_pair_with_non_finite_values_says_on_how_many_states():
    """An engine that gave NaN on some states: the terminal line and the JUnit message say
    so and count them, instead of printing a number."""
    from zrp.validation.cli import describe_failure

    N = 40
    states = _states(N, 3)
    a = np.ones((N, 3))
    b = a.copy()
    b[[3, 17, 30], 1] = np.nan
    c = compare_values("inverse_dynamics", a, b, engine_a="x", engine_b="y", model="m",
                       tolerance=1e-9, states=states, seed=1)
    assert not c.passed and c.histogram.nonfinite == 3
    line = describe_failure(c)
    assert ": relative error not finite (NaN, inf or nothing from an engine on 3 of 40 " \
           "states); worst state" in line, line
