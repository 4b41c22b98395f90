"""zrp.converters.to_mjcf / mujoco_model / from_mjcf against MuJoCo, Pinocchio and zrp."""

from __future__ import annotations

import warnings
from pathlib import Path

import mujoco
import numpy as np
import pin_direct
import pinocchio as pin
import pytest
import zrp.converters
from assertions import (
    DYNAMICS_RTOL,
    ROUND_TRIP_RTOL,
    assert_accelerations,
    assert_same_arm,
    rel,
)
from hypothesis import given
from hypothesis import strategies as st
from zrp.converters.mjcf import import_mjcf, mujoco_warnings
from zrp.validation.states import random_states
from zrp.validation.strategies import arms

import zrp

DATA = Path(__file__).parent / "data"

# Poses from MuJoCo's kinematics: products of a few rotations (quaternions), ~1e-15.
POSE_ATOL = 1e-12
STATES = 8


def mujoco_dynamics(m, q, qd, qdd, tau):
    """mj_inverse torques, mj_forward accelerations and the dense mass matrix, per state."""
    d = mujoco.MjData(m)
    out_tau, out_acc, H = [], [], []
    full = np.zeros((m.nv, m.nv))
    with mujoco_warnings():  # a nearly singular mass matrix (a massless link) is the arm's
        for i in range(len(q)):
            d.qpos[:], d.qvel[:], d.qacc[:] = q[i], qd[i], qdd[i]
            mujoco.mj_inverse(m, d)
            out_tau.append(d.qfrc_inverse.copy())
            d.qfrc_applied[:] = tau[i]
            mujoco.mj_forward(m, d)
            out_acc.append(d.qacc.copy())
            mujoco.mj_fullM(m, d, full)
            H.append(full.copy())
    return np.array(out_tau), np.array(out_acc), np.array(H)


def pinocchio_direct(arm, q, qd, qdd, tau):
    model, data, _ = pin_direct.build(arm)
    return (np.array([pin.rnea(model, data, q[i], qd[i], qdd[i]).copy() for i in range(len(q))]),
            np.array([pin.aba(model, data, q[i], qd[i], tau[i]).copy() for i in range(len(q))]))


# -- writing: MuJoCo compiles to_mjcf(arm) and agrees ------------------------------------------


@given(arm=arms(), seed=st.integers(0, 2**32 - 1))
def test_mujoco_model_agrees_with_pinocchio_and_zrp(arm, seed):
    q, qd, qdd = random_states(arm, STATES, seed)
    tau_in = np.random.default_rng(seed).standard_normal(q.shape)
    model, notes = zrp.converters.mujoco_model(arm)
    assert model.nv == arm.n and not (model.dof_armature.any() or model.dof_damping.any())
    tau_m, acc_m, H_m = mujoco_dynamics(model, q, qd, qdd, tau_in)
    tau_p, acc_p = pinocchio_direct(arm, q, qd, qdd, tau_in)
    tau_z = zrp.inverse_dynamics(arm, q, qd, qdd)
    acc_z = zrp.forward_dynamics(arm, q, qd, tau_in)
    for i in range(STATES):
        assert rel(tau_m[i], tau_p[i]) < DYNAMICS_RTOL
        assert rel(tau_z[i], tau_m[i]) < DYNAMICS_RTOL
    assert_accelerations(acc_m, acc_p, H_m, tau_in)
    assert_accelerations(acc_z, acc_m, H_m, tau_in)


@given(arm=arms(max_joints=5), seed=st.integers(0, 2**32 - 1))
def test_hand_site_is_the_tool_frame(arm, seed):
    q = random_states(arm, 4, seed)[0]
    model, _ = zrp.converters.mujoco_model(arm)
    d = mujoco.MjData(model)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "hand")
    R, p = zrp.forward_kinematics(arm, q)
    for i in range(len(q)):
        d.qpos[:] = q[i]
        mujoco.mj_kinematics(model, d)
        np.testing.assert_allclose(d.site_xpos[site], p[i], atol=POSE_ATOL)
        np.testing.assert_allclose(d.site_xmat[site].reshape(3, 3), R[i] @ arm.hand_rotation,
                                   atol=POSE_ATOL)


def test_paper_arm_is_balanced_for_the_compiler_and_restored_exactly(puma):
    """Table 2's link 4 violates the triangle inequality, which MuJoCo's compiler refuses."""
    text = zrp.converters.to_mjcf(puma)
    assert 'balanceinertia="true"' in text
    assert "zrp.converters.mujoco_model(arm) compiles it and restores the exact inertia" in text
    with pytest.raises(ValueError, match="A \\+ B >= C"):
        mujoco.MjModel.from_xml_string(text.replace(' balanceinertia="true"', ""))
    model, notes = zrp.converters.mujoco_model(puma)
    assert any("link 4" in n and "balanceinertia" in n and "restored to the exact" in n
               for n in notes)
    si = puma.to_si()
    q, qd, qdd = random_states(si, 200, seed=1)
    tau_m, _, H_m = mujoco_dynamics(model, q, qd, qdd, np.zeros_like(q))
    tau_p, _ = pinocchio_direct(si, q, qd, qdd, np.zeros_like(q))
    for i in range(len(q)):
        assert rel(tau_m[i], tau_p[i]) < DYNAMICS_RTOL
    # and MuJoCo's own balanced model is not the arm
    balanced = mujoco.MjModel.from_xml_string(text)
    tau_b, _, _ = mujoco_dynamics(balanced, q, qd, qdd, np.zeros_like(q))
    assert max(rel(tau_b[i], tau_p[i]) for i in range(len(q))) > 1e-3


def _torque_error(m, arm, count=50, seed=2) -> float:
    """Largest relative difference of mj_inverse from Pinocchio's direct model."""
    q, qd, qdd = random_states(arm, count, seed)
    tau_p, _ = pinocchio_direct(arm, q, qd, qdd, np.zeros_like(q))
    tau_m, _, _ = mujoco_dynamics(m, q, qd, qdd, np.zeros_like(q))
    return max(rel(tau_m[i], tau_p[i]) for i in range(count))


def test_restored_inertia_needs_body_sameframe_cleared(puma):
    """Regression: the compiler flags link 5's inertial frame as rotated like the body frame
    (body_sameframe = BODYROT: its diagonal inertia needs no rotation); mujoco_model restores
    the principal moments in ascending order with the matching body_iquat, and with the stale
    flag MuJoCo's kinematics ignores that body_iquat: the torques are wrong."""
    model, _ = zrp.converters.mujoco_model(puma)
    compiled = mujoco.MjModel.from_xml_string(zrp.converters.to_mjcf(puma))
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "link5")
    assert compiled.body_sameframe[body] == int(mujoco.mjtSameFrame.mjSAMEFRAME_BODYROT)
    assert model.body_sameframe[body] == 0 and not np.allclose(model.body_iquat[body],
                                                               [1, 0, 0, 0])
    stale = model.__copy__()
    stale.body_sameframe[body] = compiled.body_sameframe[body]
    si = puma.to_si()
    assert _torque_error(model, si) < DYNAMICS_RTOL
    assert _torque_error(stale, si) > 1000 * DYNAMICS_RTOL


def test_compiled_model_drops_small_products_of_inertia_which_mujoco_model_restores():
    """Regression: MuJoCo's compiler treats an inertial frame within about 1e-7 rad of the body
    frame as the body frame (body_sameframe), so a product of inertia of 1e-8 relative is lost
    and mj_inverse is off by ~1e-8 relative, above the 1e-9 bar; mujoco_model sets every
    body's exact inertia and clears the flag."""
    inertia = np.diag([0.3, 0.25, 0.1])
    inertia[0, 1] = inertia[1, 0] = 0.3e-8
    arm = zrp.Arm(axes=[[0, 0, 1.0], [0, 1.0, 0]], c=[[0.1, 0, 0], [0.2, 0, 0.1]],
                  d=[[0.2, 0, 0], [0.1, 0, 0]], mass=[1.0, 2.0], inertia=[inertia, inertia],
                  prismatic=[False, False])
    compiled = mujoco.MjModel.from_xml_string(zrp.converters.to_mjcf(arm))
    assert compiled.body_sameframe[2:4].all()  # body 1 is the base
    assert _torque_error(compiled, arm) > 10 * DYNAMICS_RTOL
    assert _torque_error(zrp.converters.mujoco_model(arm).model, arm) < 1e-13


def test_mj_set_const_does_not_bring_the_sameframe_shortcut_back():
    """Regression: mj_setConst derives body_sameframe anew with the compiler's tolerance; a
    body whose mass centre is at its origin and whose principal axes are 2e-7 rad off its axes
    got the flag back, and its product of inertia (1e-7 relative) was lost again."""
    inertia = np.diag([7.8125e-4, 2.65625e-3, 3.125e-3])
    inertia[0, 1] = inertia[1, 0] = -4.47e-10
    arm = zrp.Arm(axes=[[1.0, 0, 0], [0, 0, 1.0], [1.0, 0, 0]], c=np.zeros((3, 3)),
                  d=np.zeros((3, 3)), mass=[1.0, 1.0, 1.0],
                  inertia=[5e-3 * np.eye(3), 5e-3 * np.eye(3), inertia],
                  prismatic=[False, False, True], gravity=[0.0, 0.0, 0.0])
    model, _ = zrp.converters.mujoco_model(arm)
    assert not model.body_sameframe[2:5].any()  # body 1 is the base
    assert _torque_error(model, arm) < 1e-13


def _with(arm, **links):
    """The arm with some links' (mass, inertia) replaced."""
    mass, inertia = arm.mass.copy(), arm.inertia.copy()
    for j, (m, inertia_j) in links.items():
        mass[int(j[1:])], inertia[int(j[1:])] = m, inertia_j
    return arm.replace(mass=mass, inertia=inertia)


# MuJoCo's compiler (spec.compile, in from_mjcf) warns when the mass matrix at qpos0 is near
# singular, as some random arms with a massless link have it (the arm's property, not the file's)
@pytest.mark.filterwarnings("ignore:Inertia matrix is too close to singular")
@given(arm=arms(min_joints=3, max_joints=6, gravity=True), seed=st.integers(0, 2**32 - 1),
       data=st.data())
def test_massless_links_are_written_exactly(arm, seed, data):
    """A massless link with a link after it: its joint goes into the next body (MuJoCo applies
    a body's joints in order), so the file itself is exact and needs no placeholder."""
    j = data.draw(st.integers(0, arm.n - 2))
    arm = _with(arm, **{f"j{j}": (0.0, np.zeros((3, 3)))})
    text = zrp.converters.to_mjcf(arm)
    assert "placeholder" not in text and "balanceinertia" not in text
    with mujoco_warnings():  # a nearly singular mass matrix at qpos0: the arm's, not the file's
        compiled = mujoco.MjModel.from_xml_string(text)  # compiles as written
    assert compiled.body_jntnum[1:].max() == 2
    model, notes = zrp.converters.mujoco_model(arm)
    assert any(f"link {j + 2} (joint {arm.joint_names[j]!r}) is massless" in n for n in notes)
    q, qd, qdd = random_states(arm, STATES, seed)
    tau_m, _, _ = mujoco_dynamics(model, q, qd, qdd, np.zeros_like(q))
    tau_p, _ = pinocchio_direct(arm, q, qd, qdd, np.zeros_like(q))
    for i in range(STATES):
        assert rel(tau_m[i], tau_p[i]) < DYNAMICS_RTOL
    back = zrp.converters.from_mjcf(text)
    assert back.mass[j] == 0.0 and not back.inertia[j].any()
    np.testing.assert_allclose(back.c[j], 0.0)  # a massless link's mass centre: its joint centre
    np.testing.assert_allclose(back.joint_centres, arm.joint_centres, atol=1e-15)


def test_point_mass_and_massless_last_link_use_a_placeholder_restored_exactly():
    arm = zrp.examples.puma_type().to_si()
    arm = _with(arm, j1=(arm.mass[1], np.zeros((3, 3))), j5=(0.0, np.zeros((3, 3))))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", zrp.NonPhysicalInertiaWarning)
        text = zrp.converters.to_mjcf(arm)
        model, notes = zrp.converters.mujoco_model(arm)
    assert text.count("placeholder") >= 2
    assert sum("placeholder" in n and "restored" in n for n in notes) == 2
    i3, i7 = (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in ("link3", "link7"))
    assert model.body_mass[i7] == 0.0 and not model.body_inertia[i7].any()
    assert not model.body_inertia[i3].any()
    q, qd, qdd = random_states(arm, 50, seed=4)
    tau_m, _, _ = mujoco_dynamics(model, q, qd, qdd, np.zeros_like(q))
    tau_p, _ = pinocchio_direct(arm, q, qd, qdd, np.zeros_like(q))
    for i in range(len(q)):
        assert rel(tau_m[i], tau_p[i]) < DYNAMICS_RTOL
    # the file records the exact values beside the placeholders, and from_mjcf reads them back
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", zrp.NonPhysicalInertiaWarning)
        back, chain = import_mjcf(text)
    assert back.mass[5] == 0.0 and not back.inertia[5].any() and not back.inertia[1].any()
    assert back.isclose(arm, rtol=ROUND_TRIP_RTOL)
    assert sum("placeholder" in n for n in chain.notes) == 2


def test_limits_are_optional_in_the_mjcf(puma):
    arm = puma.replace(limits=np.tile([-1.0, 2.0], (puma.n, 1)))
    assert 'limited="true" range="-1.0 2.0"' in zrp.converters.to_mjcf(arm)
    assert 'limited="true"' not in zrp.converters.to_mjcf(arm, limits=False)
    model, _ = zrp.converters.mujoco_model(arm, limits=False)
    assert not model.jnt_limited.any()


# -- round trips ---------------------------------------------------------------------------


@given(arm=arms(), data=st.data())
def test_round_trip_zrp_mjcf_zrp(arm, data):
    lo = np.array(data.draw(st.lists(st.floats(-3, 0), min_size=arm.n, max_size=arm.n)))
    known = np.array(data.draw(st.lists(st.booleans(), min_size=arm.n, max_size=arm.n)))
    limits = np.column_stack([np.where(known, lo, -np.inf), np.where(known, lo + 1.0, np.inf)])
    arm = arm.replace(limits=limits)
    back = zrp.converters.from_mjcf(zrp.converters.to_mjcf(arm))
    assert_same_arm(back, arm)
    np.testing.assert_array_equal(back.limits, arm.limits)
    np.testing.assert_array_equal(back.distal, arm.distal)
    assert back.joint_names == arm.joint_names and back.name == arm.name


def test_round_trip_of_the_paper_arm_keeps_its_inertia(puma):
    with pytest.warns(zrp.NonPhysicalInertiaWarning, match="link 4"):
        arm, chain = import_mjcf(zrp.converters.to_mjcf(puma))
    assert arm.isclose(puma.to_si(), rtol=ROUND_TRIP_RTOL)
    assert any("balanced" in n and "exact fullinertia" in n for n in chain.notes)


# -- reading an MJCF that exercises every rule -----------------------------------------------


def test_skewed_mjcf_agrees_with_mujoco_loading_it():
    """Rotated bodies, joint anchors off the body origin, a hinge and a slide in one body, a
    ref, geom inertia, a fixed camera body, a locked finger, a site as the tool frame, and a
    free cube that is not part of the arm."""
    path = DATA / "skewed_arm.xml"
    arm, chain = import_mjcf(path, base_body="base", tip_body="tool")
    assert chain.joints == ("j1", "j2", "j3", "j4")
    assert chain.links[1] == () and arm.mass[1] == 0.0  # between j2 and j3, massless
    assert chain.locked == ("finger_joint",) and "camera" in chain.links[3]
    assert arm.joint_types == ("R", "R", "P", "R")
    np.testing.assert_allclose(arm.limits[2], [-0.2, 0.2])

    m = mujoco.MjModel.from_xml_path(str(path))
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT
                              | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    d = mujoco.MjData(m)
    ids = [m.joint(j).id for j in arm.joint_names]
    iq, iv = m.jnt_qposadr[ids], m.jnt_dofadr[ids]
    base, site = m.body("base").id, m.site("tool").id
    q, qd, qdd = random_states(arm, 100, seed=5)
    tau_z = zrp.inverse_dynamics(arm, q, qd, qdd)
    H_z = zrp.mass_matrix(arm, q)
    R_z, p_z = zrp.forward_kinematics(arm, q)
    model, pdata, _ = pin_direct.build(arm)
    full = np.zeros((m.nv, m.nv))
    for i in range(len(q)):
        d.qpos[:] = m.qpos0
        d.qpos[iq] += q[i]  # q = qpos - qpos0 (j2 has a ref)
        d.qvel[:] = 0.0
        d.qacc[:] = 0.0
        d.qvel[iv], d.qacc[iv] = qd[i], qdd[i]
        mujoco.mj_inverse(m, d)
        tau_m = d.qfrc_inverse[iv]
        assert rel(tau_z[i], tau_m) < DYNAMICS_RTOL
        assert rel(pin.rnea(model, pdata, q[i], qd[i], qdd[i]), tau_m) < DYNAMICS_RTOL
        mujoco.mj_fullM(m, d, full)
        assert rel(H_z[i], full[np.ix_(iv, iv)]) < DYNAMICS_RTOL
        Rb, pb = d.xmat[base].reshape(3, 3), d.xpos[base]
        np.testing.assert_allclose(Rb.T @ (d.site_xpos[site] - pb), p_z[i], atol=POSE_ATOL)
        np.testing.assert_allclose(Rb.T @ d.site_xmat[site].reshape(3, 3),
                                   R_z[i] @ arm.hand_rotation, atol=POSE_ATOL)


# -- errors --------------------------------------------------------------------------------

SKEWED = (DATA / "skewed_arm.xml").read_text()


def _edit(old: str, new: str) -> str:
    assert old in SKEWED
    return SKEWED.replace(old, new, 1)


ERRORS = [
    ("ball joint on the chain", _edit('name="j4" type="hinge" pos="0 0 0" axis="0 0.3 1" '
                                      'range="-2.5 2.5"', 'name="j4" type="ball"'),
     "base", "tool", "joint 'j4'.*a ball joint on the chain"),
    ("ball joint in a branch", _edit('<joint name="finger_joint" type="slide" axis="0 1 0" '
                                     'range="0 0.04"/>', '<joint name="loose" type="ball"/>'),
     "base", "tool", "joint 'loose'.*a ball joint in a branch of the chain cannot be locked"),
    ("free joint on the chain", _edit('euler="0.2 -0.1 0.4">', 'euler="0.2 -0.1 0.4">'
                                      '<freejoint name="floating_base"/>'),
     None, "tool", "joint 'floating_base'.*a free joint on the chain; .* start the chain below "
     "it, e.g. PATH::base..tool$"),
    ("malformed XML", SKEWED[:-40], "base", "tool", "MuJoCo cannot compile it: XML parse error"),
    ("ambiguous tip", SKEWED, "base", None, "ambiguous tip.*'camera', 'finger'"),
    ("unknown tip", SKEWED, "base", "nowhere", "--tip-link: no body named 'nowhere'"),
    ("joint equality", _edit("</mujoco>", '<equality><joint joint1="finger_joint" '
                             'joint2="j4"/></equality></mujoco>'),
     "base", "tool", "couples chain joint 'j4'"),
    ("loop", _edit("</mujoco>", '<equality><connect body1="l3" body2="base" '
                   'anchor="0 0 0"/></equality></mujoco>'),
     "base", "tool", "closes a loop"),
    # MuJoCo compiles a NaN with only a warning (and no element named): refused here
    ("NaN on the chain", _edit('axis="0 0.3 1"', 'axis="0 NaN 1"'),
     "base", "tool", r"<joint name='j4'> attribute axis='0 NaN 1' \(line 23\): not a number"),
    ("NaN off the chain", _edit('mass="0.3"', 'mass="nan"'),
     "base", "tool", r"<geom> attribute mass='nan' \(line 11\): not a number"),
]


@pytest.mark.parametrize("label, text, base, tip, message", ERRORS, ids=[e[0] for e in ERRORS])
def test_bad_mjcf_gives_model_error_naming_the_element(label, text, base, tip, message,
                                                       tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(zrp.ModelError, match=message):
        zrp.converters.from_mjcf(text, base_body=base, tip_body=tip)
    # MuJoCo's warnings are kept from the terminal and from MUJOCO_LOG.TXT
    assert capfd.readouterr().out == "" and list(tmp_path.iterdir()) == []


def test_what_zrp_cannot_hold_is_dropped_with_a_warning():
    """Stiffness and gravity compensation are dropped, said; armature, damping and friction
    loss are the arm's passive terms, kept without a word."""
    text = _edit('name="j1" type="hinge"', 'name="j1" type="hinge" armature="0.1" damping="2" '
                 'frictionloss="0.3" stiffness="4"')
    with pytest.warns(zrp.converters.ConversionWarning) as said:
        arm = zrp.converters.from_mjcf(text, base_body="base", tip_body="tool")
    (w,) = said
    assert "no place for: stiffness 4 of joint 'j1'; dropped" in str(w.message)
    assert "armature" not in str(w.message) and "damping" not in str(w.message)
    j = arm.joint_names.index("j1")
    assert (arm.armature[j], arm.damping[j], arm.friction[j]) == (0.1, 2.0, 0.3)
    assert not arm.damping[np.arange(arm.n) != j].any()
