"""Simulation (section 4): energy, order of accuracy, the worked example, MuJoCo, the CLI."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pin_direct
import pinocchio as pin
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from zrp.validation.mujoco_engine import rigid_body_only
from zrp.validation.strategies import arms

import zrp
from zrp.cli import main
from zrp.simulate import SimulationResult, sampled_torque, step_count

# Energy drift over 2 s at dt = 1e-3, relative to the largest kinetic energy of the run (the
# issue's bar). Seen: <= 1e-10 without gravity; <= 5e-11 (RK4) and 1.2e-9 (ABM4) for the
# paper's arm under gravity; <= 5e-11 on random arms under gravity.
ENERGY_RTOL = 1e-8
# Under gravity the exchange between kinetic and potential energy must be a real one (else the
# total-energy check would be the kinetic-energy one again): seen 0.91 of the largest KE.
MIN_ENERGY_EXCHANGE = 0.5
# The rates of the paper's worked trajectory peak at 0.35, 0.34, 0, 1.24, 0.52, 0.57 rad/s;
# the free swing of the energy test stays of that size (seen 3.1 rad/s at most).
MODERATE_RATE = 5.0
# Error ratio when dt halves for a fourth-order method is 2^4 = 16; this band allows the
# higher-order terms still present at the coarser steps (seen: 14.6 to 17.8).
ORDER_BAND = (13.0, 19.0)
# Closed loop on the worked example: the required bar (seen ~5e-10 rad with cubic
# interpolation of the 0.01 s torque samples).
CLOSED_LOOP_TOL = 1e-4
# zrp against MuJoCo's RK4, same model and step, 0.5 s: the required bar (seen: 6e-15 rad for
# zrp's RK4, the same scheme; 2.4e-7 rad for ABM4, a different scheme of the same order).
MUJOCO_TOL = 1e-6
# Cubic (4-point) interpolation of sin(3t) sampled every h: |f''''| / 4! * max|prod(t - t_i)|
# with |prod| <= h^4 anywhere on the samples (end intervals included).
INTERP_BOUND = 3.0**4 / 24.0
# Batched and single runs go through the same compiled code: bit-identical.
EXACT = 0.0

seeds = st.integers(0, 2**32 - 1)
# the hanging equilibrium of the paper's arm: upper arm and forearm straight down
Q_HANGING = np.array([0.0, np.pi / 2, -np.pi / 2, 0.0, 0.0, 0.0])


def _energies(arm, result):
    """Kinetic and potential energy at every sample, from Pinocchio (not from zrp)."""
    model, data, _ = pin_direct.build(arm)
    ke = np.array([pin.computeKineticEnergy(model, data, q, qd)
                   for q, qd in zip(result.q, result.qd, strict=True)])
    pe = np.array([pin.computePotentialEnergy(model, data, q) for q in result.q])
    return ke, pe


def _drift(arm, result) -> float:
    ke, pe = _energies(arm, result)
    total = ke + pe
    return float(np.abs(total - total[0]).max() / ke.max())


def _pendulum() -> zrp.Arm:
    """A smooth 3-joint arm (two revolute joints and a slider) hanging under gravity, SI."""
    return zrp.Arm(
        axes=[[0, 1, 0], [0, 1, 0], [1, 0, 0]],
        c=[[0, 0, -0.5], [0, 0, -0.4], [0.1, 0, -0.1]],
        d=[[0, 0, -0.5], [0, 0, -0.4], [0, 0, -0.1]],
        mass=[1.0, 0.8, 0.3],
        inertia=[np.diag([1 / 12, 1 / 12, 0.01]), np.diag([0.05, 0.05, 0.008]),
                 np.diag([0.002, 0.003, 0.004])],
        prismatic=[False, False, True],
        gravity=[0.0, 0.0, -9.81],
        name="pendulum",
    )


# -- energy ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["abm4", "rk4"])
def test_paper_arm_keeps_its_kinetic_energy_without_gravity(puma, method):
    arm = puma.replace(gravity=np.zeros(3))
    rng = np.random.default_rng(1)
    res = zrp.simulate(arm, rng.uniform(-1, 1, 6), rng.standard_normal(6), None, 2.0, 1e-3,
                       method)
    ke, pe = _energies(arm, res)
    assert np.abs(pe).max() == 0.0
    assert np.abs(ke - ke[0]).max() <= ENERGY_RTOL * ke[0]


@pytest.mark.parametrize("method", ["abm4", "rk4"])
def test_paper_arm_keeps_its_total_energy_under_gravity(puma, method):
    """Torque-free swing under gravity at dt = 1e-3: from the hanging pose, pushed at rates of
    the worked trajectory's size (every joint moving), the arm swings through 2 s exchanging
    kinetic and potential energy, and keeps their sum.

    Not a free fall from an arbitrary pose: the wrist's tiny inertias (1e-4 lb-in-s^2, and
    1.6e-3 for joints 4 and 6 turning against each other when their axes line up) let a falling
    arm whip joints 4 and 6 to 15-200 rad/s, far from the paper's motions, and such a run needs
    a smaller step (a release 0.1 rad from hanging at rest drifts 6e-8 with ABM4 at dt = 1e-3,
    3.9e-9 at 5e-4)."""
    qd0 = np.array([0.35, -0.35, 0.3, 1.2, 0.5, 0.55])
    res = zrp.simulate(puma, Q_HANGING, qd0, None, 2.0, 1e-3, method)
    assert np.abs(res.qd).max() <= MODERATE_RATE
    ke, pe = _energies(puma, res)
    assert np.ptp(pe) >= MIN_ENERGY_EXCHANGE * ke.max()
    assert _drift(puma, res) <= ENERGY_RTOL


@settings(max_examples=8)
@given(arms(max_joints=6), seeds, st.booleans())
def test_random_arms_keep_their_energy(arm, seed, gravity):
    """Torque-free motion of random arms at dt = 1e-3, gravity off (kinetic energy) or on
    (total energy), both methods."""
    if not gravity:
        arm = arm.replace(gravity=np.zeros(3))
    elif not np.any(arm.gravity):
        arm = arm.replace(gravity=[0.0, 0.0, -9.80665])
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(-np.pi, np.pi, arm.n)
    qd0 = 0.5 * rng.standard_normal(arm.n)
    for method in ("abm4", "rk4"):
        res = zrp.simulate(arm, q0, qd0, None, 2.0, 1e-3, method)
        # the step must resolve the motion (at least 50 steps per radian of the fastest joint)
        assume(np.abs(res.qd).max() * 1e-3 <= 0.02)
        assert _drift(arm, res) <= ENERGY_RTOL


# -- order of accuracy -----------------------------------------------------------------------------


@pytest.mark.parametrize("case", ["paper arm, no gravity", "pendulum"])
@pytest.mark.parametrize("method", ["abm4", "rk4"])
def test_fourth_order_accuracy(puma, case, method):
    """Error at t = 1 s against a 16x finer RK4 run shrinks ~16x each time dt halves."""
    if case == "pendulum":
        arm = _pendulum()
        q0, qd0 = np.array([1.0, -0.5, 0.1]), np.array([0.0, 0.5, 0.2])
    else:
        arm = puma.replace(gravity=np.zeros(3))
        rng = np.random.default_rng(1)
        q0, qd0 = rng.uniform(-1, 1, 6), rng.standard_normal(6)
    dts = (0.01, 0.005, 0.0025)
    reference = zrp.simulate(arm, q0, qd0, None, 1.0, dts[-1] / 16, "rk4").q[-1]
    errors = np.array([np.abs(zrp.simulate(arm, q0, qd0, None, 1.0, dt, method).q[-1]
                              - reference).max() for dt in dts])
    ratios = errors[:-1] / errors[1:]
    assert np.all((ratios >= ORDER_BAND[0]) & (ratios <= ORDER_BAND[1])), ratios


# -- the worked example, closed loop --------------------------------------------------------------


@pytest.fixture(scope="module")
def worked():
    from zrp.example import worked_example

    return worked_example(dt=0.01, t_end=9.0)


@pytest.mark.parametrize("method", ["abm4", "rk4"])
def test_worked_example_torques_reproduce_its_trajectory(worked, method):
    """Feeding the inverse-dynamics torques of the paper's trajectory (eqs 30-38), sampled every
    0.01 s and interpolated by cubics, back to the simulation from the trajectory's initial
    state gives back its joint values over the first second."""
    ex = worked
    torque = sampled_torque(ex.t, ex.tau)
    res = zrp.simulate(ex.arm, ex.q[0], ex.qd[0], torque, 1.0, 0.005, method)
    on_samples = res.t[::2]  # the example's samples every 0.01 s
    assert np.allclose(on_samples, ex.t[: len(on_samples)], rtol=0, atol=1e-12)
    assert np.abs(res.q[::2] - ex.q[: len(on_samples)]).max() <= CLOSED_LOOP_TOL


# -- MuJoCo --------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["abm4", "rk4"])
def test_paper_arm_agrees_with_mujoco_rk4(puma, method):
    """The paper's arm through ``zrp.converters.mujoco_model`` (SI, exact inertias, link 4's
    included), contacts and limits off, against MuJoCo's RK4 at the same step."""
    from zrp.converters import mujoco_model

    dt, t_end = 1e-3, 0.5
    q0 = Q_HANGING + np.array([0.1, 0.3, -0.2, 0.2, 0.4, -0.1])
    qd0 = np.array([0.3, -0.2, 0.1, 0.5, -0.4, 0.2])
    tau = np.array([5.0, -20.0, 10.0, 1.0, -1.0, 0.5])  # lbf in
    model, _ = mujoco_model(puma, limits=False)
    rigid_body_only(model)
    model.opt.timestep = dt
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    assert np.all(model.qpos0 == 0.0) and model.nv == 6
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = q0, qd0  # revolute joints: rad in both unit systems
    data.qfrc_applied[:] = tau * puma.effort_scale_to_si()
    q_mujoco = [data.qpos.copy()]
    for _ in range(step_count(t_end, dt)):
        mujoco.mj_step(model, data)
        q_mujoco.append(data.qpos.copy())
    res = zrp.simulate(puma, q0, qd0, tau, t_end, dt, method)
    assert res.q.shape == (len(q_mujoco), 6)
    assert np.abs(res.q - np.array(q_mujoco)).max() <= MUJOCO_TOL


# -- interface ------------------------------------------------------------------------------------


def test_samples_and_steps(puma):
    res = zrp.simulate(puma, np.zeros(6), np.zeros(6), None, 1.0, 0.3, "rk4",
                       gravity=np.zeros(3))
    assert isinstance(res, SimulationResult)
    np.testing.assert_array_equal(res.t, [0.0, 0.25, 0.5, 0.75, 1.0])  # 4 equal steps <= 0.3
    assert res.q.shape == res.qd.shape == res.qdd.shape == (5, 6)
    assert step_count(2.0, 1e-3) == 2000  # 2.0 / 1e-3 = 2000.0000000000002
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.t = None


def test_qdd_samples_are_the_dynamics_at_the_samples(puma):
    """qdd[k] = forward_dynamics(q[k], qd[k], tau) (the E of PECE, the k1 of RK4)."""
    tau = np.array([1.0, 50.0, 20.0, 0.1, 0.2, 0.1])
    for method in ("abm4", "rk4"):
        res = zrp.simulate(puma, np.zeros(6), np.ones(6), tau, 0.05, 0.01, method)
        expected = zrp.forward_dynamics(puma, res.q, res.qd, tau)
        assert np.abs(res.qdd - expected).max() <= EXACT


def test_batch_of_initial_states_equals_single_runs(puma):
    rng = np.random.default_rng(3)
    q0 = rng.uniform(-1, 1, (2, 3, 6))
    qd0 = rng.standard_normal((2, 3, 6))
    for method in ("abm4", "rk4"):
        res = zrp.simulate(puma, q0, qd0, np.ones(6), 0.05, 0.01, method)
        assert res.q.shape == (6, 2, 3, 6)
        one = zrp.simulate(puma, q0[1, 2], qd0[1, 2], np.ones(6), 0.05, 0.01, method)
        assert np.abs(res.q[:, 1, 2] - one.q).max() <= EXACT
        assert np.abs(res.qdd[:, 1, 2] - one.qdd).max() <= EXACT


def test_callable_torque_gets_time_and_state(puma):
    calls = []
    tau = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])

    def torque(t, q, qd):
        calls.append((t, q.shape, qd.shape))
        return tau

    a = zrp.simulate(puma, np.zeros(6), np.zeros(6), torque, 0.1, 0.01, "rk4")
    b = zrp.simulate(puma, np.zeros(6), np.zeros(6), tau, 0.1, 0.01, "rk4")
    assert np.abs(a.q - b.q).max() <= EXACT
    assert calls[0] == (0.0, (6,), (6,))
    assert {t for t, _, _ in calls} >= {0.005, 0.01, 0.1}  # RK4 stages at t + h/2 and t + h


def test_sampled_torque_is_fourth_order():
    for h in (0.02, 0.01):
        t = np.arange(0.0, 2.0 + h / 2, h)
        f = sampled_torque(t, np.stack([np.sin(3 * t), np.cos(3 * t)], axis=-1))
        fine = np.linspace(0.0, 2.0, 1001)
        values = np.array([f(x, None, None) for x in fine])
        exact = np.stack([np.sin(3 * fine), np.cos(3 * fine)], axis=-1)
        assert np.abs(values - exact).max() <= INTERP_BOUND * h**4
    with pytest.raises(zrp.StateError, match="outside"):
        f(2.5, None, None)
    with pytest.raises(zrp.StateError, match="increasing"):
        sampled_torque([0, 2, 1, 3], np.zeros((4, 2)))


def test_progress_bar_does_not_change_the_numbers(puma):
    a = zrp.simulate(puma, np.zeros(6), np.ones(6), None, 0.1, 0.01, progress=True)
    b = zrp.simulate(puma, np.zeros(6), np.ones(6), None, 0.1, 0.01, progress=False)
    assert np.abs(a.q - b.q).max() <= EXACT


@pytest.mark.parametrize("kwargs, name", [
    (dict(dt=0.0), "dt"),
    (dict(dt=-1e-3), "dt"),
    (dict(dt=float("nan")), "dt"),
    (dict(t_end=0.0), "t_end"),
    (dict(t_end="long"), "t_end"),
    (dict(dt=1e-12, t_end=1e3), "steps"),
    (dict(q0=np.zeros(5)), "q0"),
    (dict(qd0=[0, 0, np.nan, 0, 0, 0]), "qd0"),
    (dict(torque=np.zeros(4)), "torque"),
    (dict(torque=lambda t, q, qd: np.zeros(3)), r"torque\(0.0, q, qd\)"),
    (dict(torque=lambda t, q, qd: np.full(6, np.nan)), r"torque\(0.0, q, qd\)"),
    (dict(method="euler"), "method"),
    (dict(torque=np.full(6, 1e20), dt=1.0, t_end=10.0), "diverged"),
    (dict(torque=np.full(6, 1e200)), r"torque: beyond 1e\+50 in magnitude"),
])
def test_bad_input_is_named(puma, kwargs, name):
    args = dict(q0=np.zeros(6), qd0=np.zeros(6), torque=None, t_end=0.1, dt=0.01)
    args.update(kwargs)
    with pytest.raises(zrp.StateError, match=name):
        zrp.simulate(puma, **args)


# -- command line ---------------------------------------------------------------------------------


def test_cli_writes_the_samples(tmp_path, capsys):
    out = tmp_path / "run.csv"
    code = main(["simulate", str(zrp.examples.path()), "--t-end", "0.1", "--dt", "0.01",
                 "--torque", "0,100,50,0,0,0", "--q0", "0,0.1,0,0,0,0", "--method", "rk4",
                 "--out", str(out), "--no-progress"])
    assert code == 0
    lines = out.read_text().splitlines()
    assert lines[0] == "t," + ",".join(
        [f"q{k}" for k in range(1, 7)] + [f"qd{k}" for k in range(1, 7)]
        + [f"qdd{k}" for k in range(1, 7)])
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert table.shape == (11, 19)
    expected = zrp.simulate(zrp.examples.puma_type(), [0, 0.1, 0, 0, 0, 0], np.zeros(6),
                            [0, 100, 50, 0, 0, 0], 0.1, 0.01, "rk4")
    assert np.abs(table[:, 1:7] - expected.q).max() <= EXACT  # repr() round-trips
    captured = capsys.readouterr()
    assert "wrote" in captured.out
    # the paper's link 4 inertia is reported once, as one line, and simulated as printed
    notes = [x for x in captured.err.splitlines() if x.startswith("zrp simulate: note:")]
    assert len(notes) == 1 and "triangle inequality" in notes[0]


@pytest.mark.parametrize("dt, steps, message", [
    ("2", 1, "--dt 2 s longer than --t-end 1 s; 1 equal step of 1 s, ending exactly at --t-end"),
    ("0.3", 4, "--dt 0.3 s does not divide --t-end 1 s; 4 equal steps of 0.25 s"),
    ("0.25", 4, None),
])
def test_cli_says_when_it_changes_the_step(tmp_path, capsys, dt, steps, message):
    out = tmp_path / "run.csv"
    assert main(["simulate", str(zrp.examples.path()), "--t-end", "1", "--dt", dt,
                 "--out", str(out), "--no-progress"]) == 0
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert table.shape[0] == steps + 1 and table[-1, 0] == 1.0
    said = [x for x in capsys.readouterr().err.splitlines() if "step changed" in x]
    if message is None:
        assert said == []
    else:
        assert len(said) == 1 and said[0].startswith("zrp simulate: note: step changed: ")
        assert message in said[0]


@pytest.mark.parametrize("extra, message", [
    (["--torque", "1,2,3"], "--torque has 3 values"),
    (["--q0", "0,0,x,0,0,0"], "--q0: not a number"),
    (["--dt", "0"], "dt"),
])
def test_cli_refuses_bad_options_without_writing(tmp_path, capsys, extra, message):
    out = tmp_path / "run.csv"
    args = ["simulate", str(zrp.examples.path()), "--t-end", "0.1", "--dt", "0.01",
            "--out", str(out), "--no-progress"]
    code = main(args + extra)
    assert code == 2
    errors = [x for x in capsys.readouterr().err.splitlines()
              if x.startswith("zrp simulate: error:")]
    assert len(errors) == 1 and message in errors[0]
    assert not out.exists()


@pytest.mark.parametrize("content, name", [(None, "missing.toml"), ("name = [", "bad.toml"),
                                           ("", "arm.txt")])
def test_cli_refuses_bad_arm_files_without_writing(tmp_path, capsys, content, name):
    path = tmp_path / name
    if content is not None:
        path.write_text(content)
    out = tmp_path / "run.csv"
    code = main(["simulate", str(path), "--t-end", "0.1", "--dt", "0.01", "--out", str(out),
                 "--no-progress"])
    assert code == 2
    errors = [x for x in capsys.readouterr().err.splitlines()
              if x.startswith("zrp simulate: error:")]
    assert len(errors) == 1 and name in errors[0]
    assert not out.exists()
    assert list(tmp_path.iterdir()) == ([path] if content is not None else [])
