"""Real robot files as they are (example-robot-data): what URDF allows and the engines accept,
zrp reads too, and a defect the chain does not use is a warning, not a refusal."""

from __future__ import annotations

import warnings

import mujoco
import numpy as np
import pytest
import zrp.converters
import zrp.validation.run
from zrp.converters import robots
from zrp.converters.tree import ConversionWarning
from zrp.converters.urdf import import_urdf
from zrp.validation.checks import check_arm
from zrp.validation.compare import QUANTITIES, ValidationRun
from zrp.validation.run import ModelFile, validate
from zrp.validation.states import random_states

import zrp
from zrp.cli import main


def erd(path: str):
    """A file of example-robot-data's robots directory."""
    return robots.robots_dir() / path


#: the engines these tests are about (the others have their own tests)
THREE = ["zrp", "pinocchio", "mujoco"]
DOUBLE_PENDULUM = "double_pendulum_description/urdf/double_pendulum.urdf"


def test_limit_without_a_range_is_unknown_and_sampled_over_the_full_turn():
    # double_pendulum: <limit lower="0" upper="0" effort="0" velocity="0"/>, which MuJoCo's
    # importer ignores ("equal lower and upper limits"); quadruped FL_KFE: effort and
    # velocity only
    arm = zrp.converters.from_urdf(erd(DOUBLE_PENDULUM))
    assert np.isinf(arm.limits).all()
    q = random_states(arm, 2000, seed=1)[0]
    assert q.min() < -3.0 and q.max() > 3.0
    leg = zrp.converters.from_urdf(erd("quadruped_description/urdf/quadruped.urdf"),
                               tip_link="FL_shank")
    np.testing.assert_array_equal(leg.limits, [[-10.0, 10.0], [-np.inf, np.inf]])


def test_unlimited_rotor_written_as_1e16_rad_is_drawn_over_one_turn_and_agrees():
    """iris.urdf's rotors: revolute, limits +-1e16 rad. Drawn over that range, MuJoCo's
    finite-difference derivatives lost their 1e-6 step in the angle's round-off and disagreed
    with zrp and Pinocchio by 100%; drawn over one turn all three agree."""
    path = erd("iris_description/robots/iris.urdf")
    arm = zrp.converters.from_urdf(path, base_link="iris__base_link", tip_link="iris__rotor_0")
    np.testing.assert_array_equal(arm.limits, [[-1e16, 1e16]])
    assert np.abs(random_states(arm, 1000, seed=0)[0]).max() <= np.pi
    run = validate([ModelFile(path, "iris__base_link", "iris__rotor_0")], states=300,
                   progress=False, worked=False, engines=THREE)
    assert run.verdict == "agree", [c.pair for c in run.failures]
    derivatives = {c.pair: c.max_rel for c in run.comparisons
                   if c.quantity == "forward_dynamics_derivatives"}
    assert len(derivatives) == 3 and max(derivatives.values()) < 1e-6, derivatives


def test_converted_double_pendulum_compiles_in_mujoco(tmp_path, capsys):
    out = tmp_path / "double_pendulum.xml"
    assert main(["convert", str(erd(DOUBLE_PENDULUM)), str(out)]) == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.njnt == 2 and not model.jnt_limited.any()
    back = zrp.converters.from_mjcf(out)
    assert np.isinf(back.limits).all()


def test_links_without_inertial_are_massless():
    # human.urdf: the virtual links between the joints of a hip or an ankle have no <inertial>
    arm, chain = import_urdf(erd("human_description/robots/human.urdf"), tip_link="left_foot")
    assert chain.joints == ("left_hip_Z", "left_hip_X", "left_hip_Y", "left_knee_Z",
                            "left_ankle_Z", "left_ankle_X")
    np.testing.assert_array_equal(arm.mass, [0.0, 0.0, 9.22, 3.6, 0.0, 0.9])
    assert not arm.inertia[[0, 1, 4]].any()
    assert any("read as massless: left_upperleg_virtual, left_upperleg_virtual_2, "
               "left_foot_virtual" in n for n in chain.notes)


def test_massless_links_convert_to_a_zrp_file_that_reads_back(tmp_path):
    out = tmp_path / "leg.toml"
    source = f"{erd('human_description/robots/human.urdf')}::..left_foot"
    assert main(["convert", source, str(out)]) == 0
    back, arm = zrp.load(out), zrp.converters.load_model(source)
    assert back.isclose(arm, rtol=1e-12) and back.tip_link == "left_foot"
    np.testing.assert_array_equal(back.mass[[0, 1, 4]], 0.0)


def test_defect_off_the_chain_is_a_warning():
    # alex_psyonic_hands: the fingers' <mimic> name joints the file does not have
    path = erd("alex_description/urdf/alex_psyonic_hands.urdf")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        arm, chain = import_urdf(path, tip_link="RightGripperYawLink")
    assert arm.n == 10 and chain.joints[-1] == "RightGripperYaw"
    said = [str(w.message) for w in caught if issubclass(w.category, ConversionWarning)]
    assert len(said) == 1
    assert "joint 'Left_index_q2': <mimic>" in said[0]
    assert "mimics joint 'index_q1', which the file does not have" in said[0]
    with pytest.raises(zrp.ModelError, match="Left_index_q2.*mimic"):
        import_urdf(path, tip_link="Left_index_anchor")


def test_rotor_on_its_joint_is_not_denser_than_tungsten():
    # iris: a rotor whose frame, mass centre and joint coincide; it has a radius (its
    # radius of gyration), not a length
    arm = zrp.converters.from_urdf(erd("iris_description/robots/iris.urdf"),
                               tip_link="iris__rotor_0")
    assert arm.n == 1
    assert [w.kind for w in check_arm(arm)] == []
    # ... while a grams-as-kilograms rotor still is
    heavy = arm.replace(mass=arm.mass * 1e6)
    assert "mass" in [w.kind for w in check_arm(heavy)]


# -- every engine loads what the chain needs ---------------------------------------------------

CHAINS = [  # file, base, tip, what the engines had to do
    ("so_arm_description/urdf/so100.urdf", "base", "gripper", "buildReducedModel refuses"),
    ("go1_description/urdf/go1.urdf", "trunk", "FL_foot", "reduced to the chain"),
    ("hyq_description/robots/hyq_no_sensors.urdf", "base_link", "lf_foot",
     "lumped into it ('lf_foot' was refused)"),
    ("tiago_description/robots/tiago.urdf", "torso_lift_link", "arm_tool_link",
     "'base_antenna_left_link' was refused"),
    ("anymal_c_simple_description/urdf/anymal.urdf", "base", "RH_FOOT", "reduced to the chain"),
    ("human_description/robots/human.urdf", None, "left_foot", "compiled with a placeholder"),
    ("alex_description/urdf/alex_psyonic_hands.urdf", None, "RightGripperYawLink",
     "lumped into it"),
    # a chain link beyond the triangle inequality, one not positive definite (-5e-20)
    ("allegro_hand_description/urdf/allegro_right_hand.urdf", None, "link_3.0_tip",
     "lumped into it ('link_3.0' was refused)"),
    ("icub_description/robots/icub.urdf", None, "l_sole",
     "lumped into it ('l_ankle_2' was refused)"),
    # point masses written as inertias of -5e-20: PSD within round-off, so zrp reads them too
    ("icub_description/robots/icub.urdf", "root_link", "r_foot_dh_frame",
     "reduced to the chain"),
]


@pytest.mark.parametrize("path, base, tip, said", CHAINS, ids=[c[0].split("/")[0] for c in CHAINS])
def test_every_engine_compares_the_chain_of_a_file_it_refuses_as_a_whole(path, base, tip, said):
    run = validate([ModelFile(erd(path), base, tip)], states=40, progress=False, worked=False,
                   engines=["zrp", "pinocchio", "mujoco"])
    assert sorted(e.kind for e in run.engines) == ["mujoco", "pinocchio", "zrp"]
    assert len(run.comparisons) == 3 * len(QUANTITIES)
    assert run.passed, [str(c.max_rel) for c in run.failures]
    notes = run.models[0].notes
    assert any(said in n for n in notes), notes
    assert not any("NOT COMPARED" in n or "NOT the file's" in n for n in notes)


def test_mujoco_warnings_go_into_the_notes(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    run = validate([erd(DOUBLE_PENDULUM)], states=10, progress=False, worked=False,
                   engines=THREE)
    out, err = capfd.readouterr()
    assert "WARNING" not in out + err
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert ("mujoco[double_pendulum.urdf]: MuJoCo warned: joint 'joint1' has equal lower and "
            "upper limits, limit ignored") in run.models[0].notes


# -- names and chains kept ---------------------------------------------------------------------


def _names(arm) -> tuple:
    return arm.joint_names, arm.link_names, arm.base_link, arm.tip_link


def test_names_are_kept_through_urdf_zrp_and_mjcf():
    arm = zrp.converters.from_urdf(robots.robot_path("ur10"), base_link="base_link",
                               tip_link="tool0")
    assert _names(arm) == (
        ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
         "wrist_2_joint", "wrist_3_joint"),
        ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link",
         "wrist_3_link"), "base_link", "tool0")
    urdf = zrp.converters.from_urdf(zrp.converters.to_urdf(arm))
    mjcf = zrp.converters.from_mjcf(zrp.converters.to_mjcf(arm))
    toml = zrp.loads(zrp.dumps(arm))
    for back in (urdf, mjcf, toml):
        assert _names(back) == _names(arm)
        assert back.isclose(arm, rtol=1e-12)


def test_tip_named_like_the_link_it_ends_keeps_its_name():
    # so100: the chain ends at the link 'gripper' the last joint moves; the written file's
    # tool frame is 'gripper', the link whose frame is base-aligned 'gripper_link'
    arm = zrp.converters.from_urdf(erd("so_arm_description/urdf/so100.urdf"), base_link="base",
                               tip_link="gripper")
    for back in (zrp.converters.from_urdf(zrp.converters.to_urdf(arm), tip_link="gripper"),
                 zrp.converters.from_mjcf(zrp.converters.to_mjcf(arm), tip_link="gripper")):
        assert back.tip_link == "gripper" and back.link_names[-1] == "gripper_link"
        assert back.isclose(arm, rtol=1e-12)


def test_converted_file_validates_against_its_source_with_the_same_tip(tmp_path, capsys):
    urdf = robots.robot_path("ur10")
    xml = tmp_path / "ur10.xml"
    assert main(["convert", str(urdf), str(xml), "--tip-link", "tool0"]) == 0
    report = tmp_path / "report"
    code = main(["validate", str(urdf), str(xml), "--tip-link", "tool0", "--states", "200",
                 "--report", str(report), "--no-progress", "--engines", ",".join(THREE)])
    captured = capsys.readouterr()
    out = captured.out + captured.err  # the notes are on stderr
    assert code == 0, out
    assert "chain from 'world' to 'tool0'" in out
    run = ValidationRun.from_json((report / "run.json").read_text())
    assert len(run.engines) == 6 and run.passed
    assert all(t.passed for t in run.round_trips)


def test_one_chain_rule_for_every_command(tmp_path, capsys):
    # z1: the file's own chain (root to its only leaf) in show, convert and validate alike,
    # wherever the file lies; the robot table's ends only for --robot z1
    z1 = robots.robot_path("z1")
    copy = tmp_path / "z1.urdf"
    copy.write_text(z1.read_text())
    n = zrp.converters.load_model(z1).n
    assert zrp.validation.run.load_model(z1).arm.n == n == zrp.validation.run.load_model(copy).arm.n
    assert main(["show", str(z1)]) == 0
    assert f"{n} joints" in capsys.readouterr().out.splitlines()[0]
    assert main(["convert", str(copy), str(tmp_path / "z1.toml")]) == 0
    assert zrp.load(tmp_path / "z1.toml").n == n
    r = robots.robot("z1")
    assert zrp.converters.load_model(f"{z1}::{r.base_link}..{r.tip_link}").n == 6 != n


@pytest.mark.parametrize("argument, message", [
    ("arm.urdf::base_link", "a model's chain is written PATH::BASE..TIP"),
])
def test_bad_chain_argument_is_one_line_exit_2(tmp_path, capsys, argument, message):
    code = main(["validate", str(tmp_path / argument), "--report", str(tmp_path / "r"),
                 "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


TWO_ARMS = """<mujoco model="two">
  <worldbody>
    <body name="torso">
      <body name="r1" pos="0.2 0 0"><joint name="r_j1" axis="0 0 1"/>
        <inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.02 0.03"/>
        <body name="r2" pos="0.3 0 0"><joint name="r_j2" axis="0 1 0"/>
          <inertial pos="0.1 0 0" mass="0.5" diaginertia="0.01 0.01 0.01"/>
          <body name="right_hand" pos="0.2 0 0"/></body></body>
      <body name="l1" pos="-0.2 0 0"><joint name="l_j1" axis="0 0 1"/>
        <inertial pos="-0.1 0 0" mass="1" diaginertia="0.01 0.02 0.03"/>
        <body name="left_hand" pos="-0.3 0 0"/></body>
    </body>
  </worldbody>
  <actuator><motor name="m_r1" joint="r_j1"/><motor name="m_l1" joint="l_j1"/></actuator>
  <sensor><jointpos name="s_l1" joint="l_j1"/></sensor>
</mujoco>
"""


def test_mujoco_keeps_a_file_whose_actuators_drive_joints_off_the_chain(tmp_path):
    # robosuite's baxter and tiago: the other arm's actuators named joints MuJoCo's copy had
    # removed (locked), and it refused the file
    path = tmp_path / "two.xml"
    path.write_text(TWO_ARMS)
    run = validate([ModelFile(path, None, "right_hand")], states=20, progress=False,
                   worked=False, engines=THREE)
    assert sorted(e.name.split("[")[0] for e in run.engines) == ["mujoco", "pinocchio", "zrp"]
    assert run.passed


def test_an_empty_urdf_is_refused_as_empty_and_a_nameless_one_read_with_a_warning(tmp_path):
    with pytest.raises(zrp.ModelError, match=r"no <link>: the file describes no robot"):
        import_urdf(erd("ur_description/urdf/ur3.urdf"))  # an unexpanded xacro wrapper
    nameless = tmp_path / "nameless.urdf"
    nameless.write_text(erd(DOUBLE_PENDULUM).read_text().replace('name="2dof_planar"', ""))
    with pytest.warns(ConversionWarning, match="no name attribute .* named 'nameless'"):
        arm, _ = import_urdf(nameless)
    assert arm.n == 2 and arm.name == "nameless"
