"""zrp.converters.to_urdf / from_urdf against Pinocchio, yourdfpy and zrp's own algorithms."""

from __future__ import annotations

import io
import warnings
from pathlib import Path

import numpy as np
import pin_direct
import pinocchio as pin
import pytest
import yourdfpy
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
from zrp.converters.tree import matrix_rpy, rpy_matrix
from zrp.converters.urdf import import_urdf
from zrp.validation.states import random_states
from zrp.validation.strategies import arms, rotations

import zrp

DATA = Path(__file__).parent / "data"

# Link poses (m and rotation entries): one product of a few rotations, round-off ~1e-15.
POSE_ATOL = 1e-12
STATES = 8


def symmetric(M: np.ndarray) -> np.ndarray:
    """crba fills the upper triangle only."""
    return np.triu(M) + np.triu(M, 1).T


def pin_states(model, data, q, qd, qdd, tau):
    """rnea, aba and crba of a model whose joints are the arm's, per state."""
    Q = zrp.converters.pinocchio_configuration(model, q)
    out_tau = np.array([pin.rnea(model, data, Q[i], qd[i], qdd[i]).copy() for i in range(len(q))])
    out_acc = np.array([pin.aba(model, data, Q[i], qd[i], tau[i]).copy() for i in range(len(q))])
    H = np.array([symmetric(pin.crba(model, data, Q[i])) for i in range(len(q))])
    return out_tau, out_acc, H


# -- writing: engines load to_urdf(arm) and agree ---------------------------------------------


@given(arm=arms(), seed=st.integers(0, 2**32 - 1), continuous=st.booleans())
def test_pinocchio_loading_to_urdf_agrees_with_direct_model_and_zrp(arm, seed, continuous):
    q, qd, qdd = random_states(arm, STATES, seed)
    tau_in = np.random.default_rng(seed).standard_normal(q.shape)
    model, hand = zrp.converters.pinocchio_model(arm, continuous=continuous)
    assert model.nv == arm.n
    tau_u, acc_u, H_u = pin_states(model, model.createData(), q, qd, qdd, tau_in)
    direct, ddata, _ = pin_direct.build(arm)
    tau_d, acc_d, H_d = pin_states(direct, ddata, q, qd, qdd, tau_in)
    tau_z = zrp.inverse_dynamics(arm, q, qd, qdd)
    acc_z = zrp.forward_dynamics(arm, q, qd, tau_in)
    for i in range(STATES):
        assert rel(tau_u[i], tau_d[i]) < DYNAMICS_RTOL
        assert rel(tau_z[i], tau_u[i]) < DYNAMICS_RTOL
        assert rel(H_u[i], H_d[i]) < DYNAMICS_RTOL
    assert_accelerations(acc_u, acc_d, H_d, tau_in)
    assert_accelerations(acc_z, acc_u, H_d, tau_in)


@given(arm=arms(max_joints=5), seed=st.integers(0, 2**32 - 1))
def test_pinocchio_hand_frame_is_the_tool_frame(arm, seed):
    q = random_states(arm, 4, seed)[0]
    model, hand = zrp.converters.pinocchio_model(arm)
    data = model.createData()
    R, p = zrp.forward_kinematics(arm, q)
    for i in range(len(q)):
        Q = zrp.converters.pinocchio_configuration(model, q[i])
        pin.framesForwardKinematics(model, data, Q)
        np.testing.assert_allclose(data.oMf[hand].translation, p[i], atol=POSE_ATOL)
        np.testing.assert_allclose(data.oMf[hand].rotation, R[i] @ arm.hand_rotation,
                                   atol=POSE_ATOL)


@given(arm=arms(max_joints=6), seed=st.integers(0, 2**32 - 1))
def test_yourdfpy_reports_the_same_kinematics(arm, seed):
    """yourdfpy's link frames: link k+1 is at R_k Q_0k + t_k with rotation R_k (all frames
    base-aligned at the zero position), the hand at the tool pose."""
    text = zrp.converters.to_urdf(arm)
    urdf = yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False)
    assert urdf.validate()
    assert [j.name for j in urdf.actuated_joints] == list(arm.joint_names)
    q = random_states(arm, 3, seed)[0]
    R, G = zrp.link_poses(arm, q)
    R_h, p_h = zrp.forward_kinematics(arm, q)
    for i in range(len(q)):
        urdf.update_cfg(q[i])
        for j in range(arm.n):
            T = urdf.get_transform(f"link{j + 2}", "base")
            np.testing.assert_allclose(T[:3, :3], R[i, j], atol=POSE_ATOL)
            np.testing.assert_allclose(T[:3, 3], G[i, j] - R[i, j] @ arm.c[j], atol=POSE_ATOL)
        T = urdf.get_transform("hand", "base")
        np.testing.assert_allclose(T[:3, 3], p_h[i], atol=POSE_ATOL)
        np.testing.assert_allclose(T[:3, :3], R_h[i] @ arm.hand_rotation, atol=POSE_ATOL)


def test_paper_arm_urdf_keeps_the_non_physical_inertia_and_says_so(puma):
    text = zrp.converters.to_urdf(puma)
    assert "violates the triangle inequality" in text
    model, _ = zrp.converters.pinocchio_model(puma)
    si = puma.to_si()
    np.testing.assert_allclose(model.inertias[3].inertia, si.inertia[2], rtol=0, atol=1e-15)
    assert model.inertias[3].mass == pytest.approx(si.mass[2], rel=1e-15)


def test_urdf_text_is_si_with_lossless_floats(puma):
    text = zrp.converters.to_urdf(puma)
    si = puma.to_si()
    assert f'value="{float(si.mass[1])!r}"' in text  # mass of link 3, repr
    assert 'name="puma-type"' in text
    assert '<joint name="waist" type="continuous">' in text


# -- round trips ---------------------------------------------------------------------------


@given(arm=arms(), data=st.data())
def test_round_trip_zrp_urdf_zrp(arm, data):
    lo = np.array(data.draw(st.lists(st.floats(-3, 0), min_size=arm.n, max_size=arm.n)))
    known = np.array(data.draw(st.lists(st.sampled_from(["both", "none", "upper"]),
                                        min_size=arm.n, max_size=arm.n)))
    limits = np.column_stack([np.where(known == "both", lo, -np.inf),
                              np.where(known == "none", np.inf, lo + 1.0)])
    arm = arm.replace(limits=limits)
    for continuous in (True, False):
        back = zrp.converters.from_urdf(zrp.converters.to_urdf(arm, continuous=continuous))
        assert_same_arm(back, arm)
        np.testing.assert_array_equal(back.limits, arm.limits)
        np.testing.assert_array_equal(back.distal, arm.distal)  # the <zrp collar> element
        assert back.joint_names == arm.joint_names and back.name == arm.name
        np.testing.assert_allclose(back.mass_centres, arm.mass_centres, rtol=0,
                                   atol=ROUND_TRIP_RTOL * np.abs(arm.mass_centres).max())


def test_round_trip_keeps_massless_links_and_their_mass_centres():
    arm = zrp.examples.puma_type().to_si()
    mass, inertia = arm.mass.copy(), arm.inertia.copy()
    mass[3], inertia[3] = 0.0, 0.0
    arm = arm.replace(mass=mass, inertia=inertia)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", zrp.NonPhysicalInertiaWarning)
        back = zrp.converters.from_urdf(zrp.converters.to_urdf(arm))
    assert back.mass[3] == 0.0
    assert back.isclose(arm, rtol=ROUND_TRIP_RTOL)


@given(R=rotations())
def test_rpy_inverts_the_urdf_rotation(R):
    np.testing.assert_allclose(rpy_matrix(matrix_rpy(R)), R, atol=1e-15)


@pytest.mark.parametrize("pitch", [np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-13, np.pi / 2 + 1e-9])
def test_rpy_at_gimbal_lock(pitch):
    R = rpy_matrix([0.7, pitch, -0.4])
    np.testing.assert_allclose(rpy_matrix(matrix_rpy(R)), R, atol=1e-15)


# -- reading a URDF that exercises every rule --------------------------------------------------


def _vendor_model(path: Path, arm: zrp.Arm, tip: str, base: str | None = None):
    """Pinocchio loading the file itself, joints off the chain locked at zero."""
    full = pin.buildModelFromUrdf(str(path))
    lock = [i for i in range(1, full.njoints) if full.names[i] not in arm.joint_names]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    assert [model.names[i] for i in range(1, model.njoints)] == list(arm.joint_names)
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    base_pose = data.oMf[model.getFrameId(base)] if base else pin.SE3.Identity()
    model.gravity = pin.Motion(base_pose.rotation @ arm.gravity, np.zeros(3))
    return model, data, model.getFrameId(tip), base_pose.copy()


@pytest.mark.parametrize("base", [None, "base_link"])
def test_skewed_urdf_agrees_with_pinocchio_loading_it(base):
    """Rotated joint origins and inertial frames, unnormalised skewed axes, a prismatic and a
    continuous joint, a fixed link mid-chain, a sensor, a mimic gripper, a rotated base."""
    path = DATA / "skewed_arm.urdf"
    arm, chain = import_urdf(path, base_link=base, tip_link="tcp")
    assert chain.joints == ("j1", "j2", "j3", "j4", "j5")
    assert chain.locked == ("finger_joint", "finger_mimic")
    assert chain.links[2] == ("l3", "l3b") and chain.links[3] == ("l4", "sensor")
    assert arm.joint_types == ("R", "R", "P", "R", "R")
    np.testing.assert_array_equal(arm.limits[2], [-0.1, 0.3])
    assert np.isinf(arm.limits[1]).all()  # continuous
    model, data, tip, base_pose = _vendor_model(path, arm, "tcp", base)
    direct, ddata, hand = pin_direct.build(arm)
    q, qd, qdd = random_states(arm, 50, seed=3)
    Q = zrp.converters.pinocchio_configuration(model, q)
    tau_z = zrp.inverse_dynamics(arm, q, qd, qdd)
    for i in range(len(q)):
        tau = pin.rnea(model, data, Q[i], qd[i], qdd[i])
        assert rel(pin.rnea(direct, ddata, q[i], qd[i], qdd[i]), tau) < DYNAMICS_RTOL
        assert rel(tau_z[i], tau) < DYNAMICS_RTOL
        H = symmetric(pin.crba(model, data, Q[i]))
        assert rel(symmetric(pin.crba(direct, ddata, q[i])), H) < DYNAMICS_RTOL
        pin.framesForwardKinematics(model, data, Q[i])
        pin.framesForwardKinematics(direct, ddata, q[i])
        expected = base_pose.actInv(data.oMf[tip])
        np.testing.assert_allclose(ddata.oMf[hand].homogeneous, expected.homogeneous,
                                   atol=POSE_ATOL)


def test_chain_reports_what_the_import_did():
    chain = zrp.converters.chain(DATA / "skewed_arm.urdf", tip_link="tcp")
    assert chain.base == "world" and chain.tip == "tcp"
    assert chain.ignored == ("base_link",)


# -- errors --------------------------------------------------------------------------------


BASE = (DATA / "skewed_arm.urdf").read_text()


def _edit(old: str, new: str) -> str:
    assert old in BASE
    return BASE.replace(old, new, 1)


def _without_inertials(*links: str) -> str:
    """The fixture with the <inertial> of these links removed."""
    text = BASE
    for link in links:
        start = text.index(f'<link name="{link}">')
        a = text.index("<inertial>", start)
        b = text.index("</inertial>", a) + len("</inertial>")
        text = text[:a] + text[b:]
    return text


ERRORS = [
    ("floating joint", _edit('name="j2" type="continuous"', 'name="j2" type="floating"'),
     "tcp", "joint 'j2'.*a floating joint on the chain"),
    ("planar joint", _edit('name="j4" type="revolute"', 'name="j4" type="planar"'),
     "tcp", "joint 'j4'.*a planar joint on the chain"),
    ("floating joint in a branch", _edit('name="finger_joint" type="prismatic"',
                                         'name="finger_joint" type="floating"'),
     "tcp", "joint 'finger_joint'.*floating joint in a branch"),
    ("loop", _edit('<link name="tcp"/>', '<link name="tcp"/>\n<joint name="closing" '
                   'type="fixed"><parent link="tcp"/><child link="l2"/></joint>'),
     "tcp", "link 'l2'.*child of both joint 'j2' and joint 'closing'.*loop"),
    ("no root", _edit('<link name="tcp"/>', '<link name="tcp"/>\n<joint name="closing" '
                      'type="fixed"><parent link="tcp"/><child link="world"/></joint>'),
     "tcp", "no root link"),
    ("several roots", _edit('<link name="tcp"/>', '<link name="tcp"/><link name="stray"/>'),
     "tcp", "several root links \\('world', 'stray'\\)"),
    ("ambiguous tip", BASE, None, "ambiguous tip.*'sensor', 'finger', 'finger2', 'tcp'"),
    ("zero axis", _edit('<axis xyz="0 0.6 0.8"/>', '<axis xyz="0 0 0"/>'),
     "tcp", "joint 'j3': <axis>.*zero axis '0 0 0'"),
    ("malformed XML", BASE[:-30], "tcp", "malformed XML"),
    ("not a number", _edit('<mass value="1.2"/>', '<mass value="heavy"/>'),
     "tcp", "link 'l3': <mass value>.*expected 1 finite number, got 'heavy'"),
    ("damping not a number", _edit('name="j1" type="revolute">',
                                   'name="j1" type="revolute"><dynamics damping="abc"/>'),
     "tcp", "joint 'j1': <dynamics damping>.*expected 1 finite number, got 'abc'"),
    ("unknown joint type", _edit('name="j1" type="revolute"', 'name="j1" type="hinge"'),
     "tcp", "unknown joint type 'hinge'"),
    ("missing link", _edit('<child link="l3"/>', '<child link="l9"/>'),
     "tcp", "joint 'j3'.*names link 'l9'"),
    ("unknown tip", BASE, "nowhere", "--tip-link: no link named 'nowhere'"),
    ("tip above base", BASE, "l1", "--tip-link 'l1' does not hang below --base-link 'l3'"),
    ("revolute without limit", _edit('<limit lower="-1.5" upper="1.5" effort="20" '
                                     'velocity="3"/>', ''),
     "tcp", "joint 'j4'.*needs <limit>"),
    ("not a URDF", '<mujoco model="x"/>', "tcp", "not a URDF.*<mujoco>"),
    ("mimic on the chain", _edit('<axis xyz="0 0 -1"/>',
                                 '<axis xyz="0 0 -1"/><mimic joint="j4"/>'),
     "tcp", "joint 'j5'.*mimics joint 'j4' but lies on the chain"),
]


@pytest.mark.parametrize("label, text, tip, message", ERRORS, ids=[e[0] for e in ERRORS])
def test_bad_urdf_gives_model_error_naming_the_element(label, text, tip, message):
    base = "l3" if label == "tip above base" else None
    with pytest.raises(zrp.ModelError, match=message):
        zrp.converters.from_urdf(text, base_link=base, tip_link=tip)


def test_link_without_inertial_is_massless():
    arm, chain = import_urdf(_without_inertials("l4", "sensor"), tip_link="tcp")
    assert arm.mass[3] == 0.0 and not arm.inertia[3].any()
    np.testing.assert_array_equal(arm.c[3], [0.0, 0.0, 0.0])  # at the joint centre
    assert chain.notes == ("no mass data (no <inertial>), read as massless: l4",)


@pytest.mark.parametrize("label, text, message", [
    ("mimic of a missing joint", _edit('<mimic joint="finger_joint"', '<mimic joint="gone"'),
     "joint 'finger_mimic': <mimic>.*mimics joint 'gone', which the file does not have"),
    ("zero axis", _edit('<axis xyz="0 0.6 0.8"/>', '<axis xyz="0 0 0"/>'),
     "joint 'j3': <axis>.*zero axis"),
])
def test_defect_is_refused_on_the_chain_and_a_warning_off_it(label, text, message):
    with pytest.warns(zrp.converters.ConversionWarning, match="not used by the chain.*" + message):
        zrp.converters.from_urdf(text, base_link="l3" if label == "zero axis" else None,
                             tip_link="tcp" if label == "zero axis" else "l2")
    if label == "zero axis":
        with pytest.raises(zrp.ModelError, match=message):
            zrp.converters.from_urdf(text, tip_link="tcp")


def test_missing_file_gives_model_error(tmp_path):
    with pytest.raises(zrp.ModelError, match="cannot read"):
        zrp.converters.from_urdf(tmp_path / "absent.urdf")


def test_duplicate_joint_names_cannot_be_written(puma):
    with pytest.raises(zrp.ModelError, match="joint name 'a' is used twice"):  # nor built
        zrp.converters.to_urdf(puma.replace(joint_names=("a",) * puma.n))
