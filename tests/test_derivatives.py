"""Analytical derivatives of the dynamics against Pinocchio, MuJoCo and central differences.

Pinocchio: ``computeRNEADerivatives`` and ``computeABADerivatives`` on the model built from
the arm's own numbers (``pin_direct.build``, no converter) and on the vendor UR5 and Panda.
MuJoCo: its finite differences ``mjd_inverseFD`` and ``mjd_transitionFD`` on the MJCF model the
harness builds (``zrp.validation.mujoco_engine.from_arm``).

Error measure, everywhere in this file, per state: max |ours - ref| / max(1, max |ref|) over
the n x n entries (the issue's measure), worst over the states.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pin_direct
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_inverse_dynamics import random_wrenches
from test_vendor_robots import pinocchio_vendor
from zrp.converters import robots
from zrp.validation.mujoco_engine import from_arm
from zrp.validation.quantities import DERIVATIVES
from zrp.validation.states import random_states
from zrp.validation.strategies import arms

import zrp
from zrp import _jit

# zrp and Pinocchio evaluate equivalent analytical recursions in double precision; over 150
# hypothesis arms x 10 states, with and without a hand wrench, the worst seen is 2e-14 for
# d tau / d (q, qd) and 8e-13 for d qdd / d (q, qd, tau) (H^-1 of badly conditioned arms), so
# the required 1e-9 keeps three digits of margin and still catches any missing or wrong term
# (those are O(1) relative).
RTOL_ENGINE = 1e-9
# Central differences of zrp's own functions with step 1e-6: truncation error ~1e-12 |f'''|
# plus round-off ~1e-16 |f| / 1e-6 = 1e-10 |f|, where badly conditioned H (masses down to
# 0.01 kg) multiply the round-off of qdd by up to ~1e3: worst seen ~1e-7 of
# max(1, |reference|, |f|). 1e-6 bounds it and still rejects any wrong term.
RTOL_CENTRAL = 1e-6
# MuJoCo differentiates numerically. mjd_inverseFD takes one-sided differences with step eps:
# truncation error eps/2 |d^2 tau / d q^2|, with eps = 1e-6 and second derivatives of O(1-10)
# relative to max(1, |d tau / d q|) about 1e-6 to 1e-5 (worst seen over 150 arms: 3e-6).
# mjd_transitionFD (centred, semi-implicit Euler with step h) gives h d qdd / d(q, qd) to
# ~eps^2 plus the round-off of a difference of velocities, ~1e-16 |qd| / eps, which the
# division by h amplifies to ~1e-7 (worst seen 3e-7). 1e-4 covers both with a factor 30 and
# still rejects a wrong term, which is O(1).
RTOL_MUJOCO = 1e-4
MUJOCO_EPS = 1e-6
MUJOCO_STEP = 1e-3
STATES_PER_ARM = 10
seeds = st.integers(0, 2**32 - 1)


def rel_error(ours: np.ndarray, ref: np.ndarray) -> float:
    """Worst over states of max |ours - ref| / max(1, max |ref|) (last two axes: one state)."""
    ours, ref = np.asarray(ours).reshape(-1, *ref.shape[-2:]), ref.reshape(-1, *ref.shape[-2:])
    scale = np.maximum(1.0, np.abs(ref).max(axis=(1, 2)))
    return float((np.abs(ours - ref).max(axis=(1, 2)) / scale).max())


def hand_frame_correction(model, data, q, wrench) -> np.ndarray:
    """J^T d f_local / d q: what separates zrp's hand wrench from Pinocchio's ``fext``.

    zrp's wrench keeps its base-axes components (force F_h, moment M_h at h) as the arm moves;
    Pinocchio's ``fext`` is given in the last joint's frame and its derivatives hold it fixed
    there. With f_local = (R^T F_h, R^T M_h + h_local x R^T F_h) (h_local fixed in that frame)
    and the joint's local Jacobian J, tau = tau_free - J^T f_local, so d tau / d q (zrp) =
    d tau / d q (Pinocchio) - J^T d f_local / d q, where d(R^T x) / d q_j = -w_j x R^T x with
    w_j the local angular column of joint j.
    """
    jid = model.njoints - 1
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.LOCAL).reshape(6, model.nv)
    oMi = data.oMi[jid]
    R = oMi.rotation
    h_local = R.T @ (data.oMf[model.getFrameId("hand")].translation - oMi.translation)
    F, M = R.T @ wrench[:3], R.T @ wrench[3:]
    df = np.empty((6, model.nv))
    for j in range(model.nv):
        w = J[3:, j]
        dF = -np.cross(w, F)
        df[:3, j] = dF
        df[3:, j] = -np.cross(w, M) + np.cross(h_local, dF)
    return J.T @ df


def pinocchio_derivatives(arm, q, qd, qdd, tau, wrench=None):
    """Pinocchio's (d tau / d q, d tau / d qd) at qdd and (d qdd / d q, d qdd / d qd,
    d qdd / d tau) at tau, per state, for zrp's hand wrench (see hand_frame_correction)."""
    model, data, _ = pin_direct.build(arm)
    n, count = arm.n, len(q)
    out = [np.empty((count, n, n)) for _ in range(5)]
    for i in range(count):
        fext = None if wrench is None else pin_direct.hand_fext(model, data, q[i], wrench[i])
        extra = () if fext is None else (fext,)
        # (Pinocchio returns views of ``data``: copied here before the next call)
        dq, dv, _ = pin.computeRNEADerivatives(model, data, q[i], qd[i], qdd[i], *extra)
        out[0][i], out[1][i] = dq, dv
        ddq, ddv, Minv = pin.computeABADerivatives(model, data, q[i], qd[i], tau[i], *extra)
        out[2][i], out[3][i], out[4][i] = ddq, ddv, Minv
        if fext is not None:
            K = hand_frame_correction(model, data, q[i], wrench[i])
            out[0][i] -= K
            out[2][i] += Minv @ K
    return out


def check_against_pinocchio(arm, seed, loaded):
    q, qd, qdd = random_states(arm, STATES_PER_ARM, seed)
    tau = np.random.default_rng(seed).standard_normal(q.shape)
    wrench = random_wrenches(arm, STATES_PER_ARM, seed) if loaded else None
    ref = pinocchio_derivatives(arm, q, qd, qdd, tau, wrench)
    ours = (*zrp.inverse_dynamics_derivatives(arm, q, qd, qdd, hand_wrench=wrench),
            *zrp.forward_dynamics_derivatives(arm, q, qd, tau, hand_wrench=wrench))
    for name, a, b in zip(["dtau/dq", "dtau/dqd", "dqdd/dq", "dqdd/dqd", "dqdd/dtau"], ours, ref,
                          strict=True):
        assert rel_error(a, b) < RTOL_ENGINE, name


# -- Pinocchio, on the arm's own numbers ----------------------------------------------------------


@given(arms(), seeds, st.booleans())
def test_mixed_arms_match_pinocchio(arm, seed, loaded):
    """R and P joints mixed, both collars, gravity on or off, with or without a hand wrench."""
    check_against_pinocchio(arm, seed, loaded)


@given(arms(joint_types="R", gravity=True), seeds, st.booleans())
def test_revolute_arms_under_gravity_match_pinocchio(arm, seed, loaded):
    check_against_pinocchio(arm, seed, loaded)


@given(arms(joint_types="P", max_joints=5), seeds, st.booleans())
def test_prismatic_arms_match_pinocchio(arm, seed, loaded):
    check_against_pinocchio(arm, seed, loaded)


def test_paper_arm_matches_pinocchio(puma):
    """Inches and lbf, Table 2's non-physical link 4 as printed."""
    check_against_pinocchio(puma, seed=3, loaded=True)
    check_against_pinocchio(puma, seed=4, loaded=False)


def test_gravity_argument_is_differentiated_with_the_arms(puma):
    g = np.array([30.0, -20.0, 100.0])
    q, qd, qdd = random_states(puma, 5, seed=8)
    tau = np.zeros_like(q)
    ref = pinocchio_derivatives(puma.replace(gravity=g), q, qd, qdd, tau)
    ours = (*zrp.inverse_dynamics_derivatives(puma, q, qd, qdd, gravity=g),
            *zrp.forward_dynamics_derivatives(puma, q, qd, tau, gravity=g))
    for a, b in zip(ours, ref, strict=True):
        assert rel_error(a, b) < RTOL_ENGINE


# -- Pinocchio, on the vendor robots ---------------------------------------------------------------


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_vendor_robots_match_pinocchio_loading_their_urdf(name):
    """zrp's import of the vendor URDF against Pinocchio reading the URDF itself (the Panda's
    fingers locked by buildReducedModel); both derivatives are with respect to the joint
    angles, in Pinocchio's tangent space for its (cos, sin) continuous joints."""
    arm = robots.load_robot(name)
    model, data, _, _, configuration, iv, _ = pinocchio_vendor(name, arm)
    q, qd, qdd = random_states(arm, 200, seed=21)
    tau = zrp.inverse_dynamics(arm, q, qd, qdd) + np.random.default_rng(21).standard_normal(
        q.shape)
    Q = configuration(q)
    ix = np.ix_(iv, iv)
    ours = (*zrp.inverse_dynamics_derivatives(arm, q, qd, qdd),
            *zrp.forward_dynamics_derivatives(arm, q, qd, tau))
    for i in range(len(q)):
        v = np.zeros(model.nv)
        a = np.zeros(model.nv)
        t = np.zeros(model.nv)
        v[iv], a[iv], t[iv] = qd[i], qdd[i], tau[i]
        # Pinocchio returns views of ``data``: copy before the next call overwrites them
        ref = [x.copy() for x in pin.computeRNEADerivatives(model, data, Q[i], v, a)[:2]]
        ref += [x.copy() for x in pin.computeABADerivatives(model, data, Q[i], v, t)]
        for k, (ours_k, ref_k) in enumerate(zip(ours, ref, strict=True)):
            assert rel_error(ours_k[i], ref_k[ix]) < RTOL_ENGINE, (name, k, i)


# -- central differences of zrp's own functions ------------------------------------------------


def central_error(ours, fn, x, step=1e-6) -> float:
    """max |ours - central differences of fn at x| / max(1, max |reference|, max |fn(x)|).

    The round-off of a central difference is relative to the function's own size (|qdd| can
    be 1e3 where its derivative is ~0), hence |fn(x)| in the scale.
    """
    cols = [(fn(x + step * e) - fn(x - step * e)) / (2 * step) for e in np.eye(len(x))]
    ref = np.stack(cols, axis=-1)
    scale = max(1.0, np.abs(ref).max(), np.abs(fn(x)).max())
    return float(np.abs(ours - ref).max() / scale)


@settings(max_examples=25)
@given(arms(max_joints=6), seeds, st.booleans())
def test_central_differences_of_zrps_own_dynamics(arm, seed, loaded):
    q, qd, qdd = random_states(arm, 2, seed)
    tau = zrp.inverse_dynamics(arm, q, qd, qdd)
    w = random_wrenches(arm, 2, seed) if loaded else np.zeros((2, 6))
    dq, dqd = zrp.inverse_dynamics_derivatives(arm, q, qd, qdd, hand_wrench=w)
    fq, fqd, ftau = zrp.forward_dynamics_derivatives(arm, q, qd, tau, hand_wrench=w)
    for i in range(2):
        check_central_differences(arm, q[i], qd[i], qdd[i], tau[i], w[i],
                                  (dq[i], dqd[i], fq[i], fqd[i], ftau[i]))


def check_central_differences(arm, q, qd, qdd, tau, w, derivatives):
    dq, dqd, fq, fqd, ftau = derivatives

    def tau_of(qi, qdi):
        return zrp.inverse_dynamics(arm, qi, qdi, qdd, hand_wrench=w)

    def qdd_of(qi, qdi, ti):
        return zrp.forward_dynamics(arm, qi, qdi, ti, hand_wrench=w)

    assert central_error(dq, lambda x: tau_of(x, qd), q) < RTOL_CENTRAL
    assert central_error(dqd, lambda x: tau_of(q, x), qd) < RTOL_CENTRAL
    assert central_error(fq, lambda x: qdd_of(x, qd, tau), q) < RTOL_CENTRAL
    assert central_error(fqd, lambda x: qdd_of(q, x, tau), qd) < RTOL_CENTRAL
    assert central_error(ftau, lambda x: qdd_of(q, qd, x), tau) < RTOL_CENTRAL


# -- MuJoCo's finite differences -------------------------------------------------------------------


def mujoco_derivatives(engine, q, qd, qdd, tau):
    """MuJoCo's (d tau / d q, d tau / d qd) by mjd_inverseFD at qdd and (d qdd / d q,
    d qdd / d qd, d qdd / d tau) by mjd_transitionFD at tau, arm order, zrp's convention
    (row: output, column: input; MuJoCo's inverse derivatives are transposed)."""
    m, d = engine.mj_model, mujoco.MjData(engine.mj_model)
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    m.opt.timestep = MUJOCO_STEP
    iq, iv = engine._iq, engine._iv
    nv, count = m.nv, len(q)
    ix = np.ix_(iv, iv)
    out = [np.empty((count, len(iv), len(iv))) for _ in range(5)]
    DfDq, DfDv, DfDa = (np.zeros((nv, nv)) for _ in range(3))
    A = np.zeros((2 * nv + m.na, 2 * nv + m.na))
    for i in range(count):
        d.qpos[iq] = q[i] + engine._q0
        d.qvel[iv] = qd[i]
        d.qacc[iv] = qdd[i]
        d.qfrc_applied[:] = 0.0
        mujoco.mj_inverse(m, d)
        mujoco.mjd_inverseFD(m, d, MUJOCO_EPS, False, DfDq, DfDv, DfDa, None, None, None, None)
        out[0][i], out[1][i] = DfDq.T[ix], DfDv.T[ix]
        d.qfrc_applied[iv] = tau[i]
        mujoco.mj_forward(m, d)
        mujoco.mjd_transitionFD(m, d, MUJOCO_EPS, True, A, None, None, None)
        h = m.opt.timestep
        out[2][i] = A[nv:2 * nv, :nv][ix] / h
        out[3][i] = (A[nv:2 * nv, nv:2 * nv] - np.eye(nv))[ix] / h
        # d qdd / d tau = M^-1, with M = d tau / d qdd from the same finite differences
        out[4][i] = np.linalg.inv(DfDa.T[ix])
    return out


@settings(max_examples=15)
@given(arms(max_joints=6), seeds)
def test_random_arms_match_mujocos_finite_differences(arm, seed):
    engine = from_arm(arm)
    q, qd, qdd = random_states(arm, 4, seed)
    tau = zrp.inverse_dynamics(arm, q, qd, qdd)
    ref = mujoco_derivatives(engine, q, qd, qdd, tau)
    ours = (*zrp.inverse_dynamics_derivatives(arm, q, qd, qdd),
            *zrp.forward_dynamics_derivatives(arm, q, qd, tau))
    for k, (a, b) in enumerate(zip(ours, ref, strict=True)):
        assert rel_error(a, b) < RTOL_MUJOCO, k


def test_paper_arm_matches_mujocos_finite_differences(puma):
    arm = puma.to_si()
    q, qd, qdd = random_states(arm, 20, seed=9)
    tau = zrp.inverse_dynamics(arm, q, qd, qdd)
    ref = mujoco_derivatives(from_arm(arm), q, qd, qdd, tau)
    ours = (*zrp.inverse_dynamics_derivatives(arm, q, qd, qdd),
            *zrp.forward_dynamics_derivatives(arm, q, qd, tau))
    for k, (a, b) in enumerate(zip(ours, ref, strict=True)):
        assert rel_error(a, b) < RTOL_MUJOCO, k


# -- batches and bad input -------------------------------------------------------------------------


def test_batches_equal_single_states_and_split_over_cores(puma, monkeypatch):
    q, qd, qdd = random_states(puma, 3 * _jit.PARALLEL_MIN, seed=6)
    w = random_wrenches(puma, len(q), seed=6)
    tau = zrp.inverse_dynamics(puma, q, qd, qdd, hand_wrench=w)
    ID = zrp.inverse_dynamics_derivatives(puma, q, qd, qdd, hand_wrench=w)
    FD = zrp.forward_dynamics_derivatives(puma, q, qd, tau, hand_wrench=w)
    grid = zrp.inverse_dynamics_derivatives(puma, q[:6].reshape(2, 3, 6), qd[:6].reshape(2, 3, 6),
                                            qdd[0], hand_wrench=w[:6].reshape(2, 3, 6))
    assert grid[0].shape == (2, 3, 6, 6)
    monkeypatch.setattr(_jit, "PARALLEL_MIN", 10**12)
    for s in (0, 5, len(q) - 1):
        one = zrp.inverse_dynamics_derivatives(puma, q[s], qd[s], qdd[s], hand_wrench=w[s])
        assert one[0].shape == (6, 6)
        for a, b in zip(one, ID, strict=True):
            assert np.array_equal(a, b[s])
        one = zrp.forward_dynamics_derivatives(puma, q[s], qd[s], tau[s], hand_wrench=w[s])
        for a, b in zip(one, FD, strict=True):
            assert np.array_equal(a, b[s])
    for a, b in zip(zrp.inverse_dynamics_derivatives(puma, q, qd, qdd, hand_wrench=w), ID,
                    strict=True):
        assert np.array_equal(a, b)
    one = zrp.inverse_dynamics_derivatives(puma, q[4], qd[4], qdd[0], hand_wrench=w[4])
    assert np.array_equal(grid[0][1, 1], one[0])


def test_empty_batch(puma):
    z = np.zeros((0, 6))
    assert zrp.inverse_dynamics_derivatives(puma, z, z, z)[0].shape == (0, 6, 6)
    assert zrp.forward_dynamics_derivatives(puma, z, z, z)[2].shape == (0, 6, 6)


@pytest.mark.parametrize("call, name", [
    (lambda a, z: zrp.inverse_dynamics_derivatives(a, z[:5], z, z), "q"),
    (lambda a, z: zrp.inverse_dynamics_derivatives(a, z, [0, np.nan, 0, 0, 0, 0], z), "qd"),
    (lambda a, z: zrp.inverse_dynamics_derivatives(a, z, z, "x"), "qdd"),
    (lambda a, z: zrp.inverse_dynamics_derivatives(a, z, z, z, gravity=[0, 0]), "gravity"),
    (lambda a, z: zrp.forward_dynamics_derivatives(a, z, z, z[:4]), "tau"),
    (lambda a, z: zrp.forward_dynamics_derivatives(a, z, z, z, hand_wrench=[np.inf] * 6),
     "hand_wrench"),
])
def test_bad_arguments_are_named(puma, call, name):
    with pytest.raises(zrp.StateError, match=name):
        call(puma, np.zeros(6))


def test_massless_chain_is_refused(puma):
    arm = puma.replace(mass=np.r_[puma.mass[:-1], 0.0],
                       inertia=np.concatenate([puma.inertia[:-1], np.zeros((1, 3, 3))]),
                       source="massless.toml")
    with pytest.raises(zrp.StateError, match="massless.toml.*not positive definite"):
        zrp.forward_dynamics_derivatives(arm, np.zeros(6), np.zeros(6), np.zeros(6))


# -- the harness -----------------------------------------------------------------------------------


def test_validate_compares_the_derivatives_of_every_engine_pair():
    """zrp validate: zrp and Pinocchio held to the run's tolerance, MuJoCo's finite
    differences to the registry's looser one."""
    from zrp.validation import registry, validate

    run = validate(states=40, progress=False, worked=False)
    for quantity in ("inverse_dynamics_derivatives", "forward_dynamics_derivatives"):
        got = {(c.engine_a.split("[")[0], c.engine_b.split("[")[0]): c
               for c in run.comparisons if c.quantity == quantity}
        assert set(got) == {("zrp", "pinocchio"), ("zrp", "mujoco"), ("pinocchio", "mujoco")}
        assert got["zrp", "pinocchio"].tolerance == run.tolerance == 1e-9
        assert got["zrp", "pinocchio"].max_rel < 1e-10  # round-off (4e-12 seen: M^-1)
        assert got["zrp", "mujoco"].tolerance == registry.MUJOCO_FD_TOLERANCE
        assert all(c.passed and c.max_rel > 0.0 for c in got.values())
    # names of the stacked components, for the report
    from zrp.validation.quantities import component_names

    names = component_names("forward_dynamics_derivatives", 3 * 36)
    assert names[0] == "dqdd[1]/dq[1]" and names[-1] == "dqdd[6]/dtau[6]"


def test_pinocchio_with_an_off_chain_joint_held_at_zero(tmp_path, capsys):
    """so100: Pinocchio keeps the whole model with the jaw held at zero, so its ABA derivatives
    would let the jaw move; the adapter differentiates H qdd + h of the arm's joints instead."""
    import json

    from zrp.cli import main

    out = tmp_path / "run.json"
    assert main(["validate", "--robot", "so100", "--states", "60", "--engines",
                 "zrp,pinocchio,mujoco", "--json", str(out), "--no-progress",
                 "--report", str(tmp_path / "r")]) == 0
    capsys.readouterr()
    got = {(c["quantity"], c["engine_a"].split("[")[0], c["engine_b"].split("[")[0]): c
           for c in json.loads(out.read_text())["comparisons"]}
    for q in ("inverse_dynamics_derivatives", "forward_dynamics_derivatives"):
        assert got[q, "zrp", "pinocchio"]["max_rel"] < 1e-12  # 7e-14 seen
        assert 0.0 < got[q, "zrp", "mujoco"]["max_rel"] < 1e-4  # finite differences: 6e-6


def test_a_run_with_one_engine_that_differentiates_leaves_the_derivatives_out():
    """zrp and an engine without derivatives: nothing to compare them with, so they are not
    computed, not expected (the run is complete) and a note says so."""
    from zrp.validation import registry, validate

    spec = registry.EngineSpec(
        "pin2", "Pinocchio", "pin", registry.get("pinocchio").from_arm, "zrp.converters.to_urdf")
    run = validate([], states=5, progress=False, worked=False, engines=["zrp", spec])
    assert run.verdict == "agree" and run.exit_code == 0
    assert not {c.quantity for c in run.comparisons} & set(DERIVATIVES)
    assert "forward_dynamics_derivatives" not in run.engines[0].quantities
    assert ("inverse_dynamics_derivatives not compared: zrp alone of this run's engines "
            "computes it") in run.models[0].notes


def test_an_rk4_mjcf_and_its_toml_agree_in_every_engine(tmp_path, capsys):
    """MuJoCo's mjd_* functions refuse RK4 ("RK4 integrator is not supported"); the adapter
    differentiates a copy with Euler's integrator (the dynamics do not depend on it), so an
    MJCF with integrator="RK4" is compared on the derivatives too, and the file's own model
    keeps its integrator."""
    import json

    import zrp.converters
    from zrp.validation.mujoco_engine import from_file
    from zrp.validation.registry import engines

    from zrp.cli import main

    arm = zrp.examples.random_chain(4, seed=1)
    zrp.save(arm, tmp_path / "arm.toml")
    xml = tmp_path / "arm.xml"
    zrp.converters.save_model(arm, xml)
    text = xml.read_text()
    assert text.count("<option ") == 1
    xml.write_text(text.replace("<option ", '<option integrator="RK4" '))
    out = tmp_path / "run.json"
    code = main(["validate", str(xml), str(tmp_path / "arm.toml"), "--states", "40",
                 "--json", str(out), "--no-progress", "--report", str(tmp_path / "r")])
    printed = capsys.readouterr().out
    assert code == 0, printed
    run = json.loads(out.read_text())
    assert run["verdict"] == "agree" and not run["coverage"]["gaps"]
    kinds = [s.name for s in engines()[0]]
    assert run["coverage"]["requested"] == [f"{k}[{m}]" for m in ("arm.xml", "arm.toml")
                                            for k in kinds]
    for q in DERIVATIVES:
        assert "mujoco[arm.xml]" in run["coverage"]["compared"][q]
        mine = [c for c in run["comparisons"] if c["quantity"] == q
                and "mujoco[arm.xml]" in (c["engine_a"], c["engine_b"])]
        assert mine and all(c["passed"] and c["max_rel"] > 0.0 for c in mine)
    engine = from_file(xml, joint_names=list(arm.joint_names), tip_link=arm.tip_link)
    assert engine.mj_model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
