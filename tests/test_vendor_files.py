"""Real robot files as they are (example-robot-data): what URDF allows and the engines accept,
zrp reads too, and a defect the chain does not use is a warning, not a refusal."""

from __future__ import annotations

import warnings

import mujoco
import numpy as np
import pytest

import converters
import zrp
from converters import robots
from converters.tree import ConversionWarning
from converters.urdf import import_urdf
from validation.checks import check_arm
from validation.compare import QUANTITIES
from validation.run import ModelFile, validate
from validation.states import random_states
from zrp.cli import main


def erd(path: str):
    """A file of example-robot-data's robots directory."""
    return robots.robots_dir() / path


DOUBLE_PENDULUM = "double_pendulum_description/urdf/double_pendulum.urdf"


def test_limit_without_a_range_is_unknown_and_sampled_over_the_full_turn():
    # double_pendulum: <limit lower="0" upper="0" effort="0" velocity="0"/>, which MuJoCo's
    # importer ignores ("equal lower and upper limits"); quadruped FL_KFE: effort and
    # velocity only
    arm = converters.from_urdf(erd(DOUBLE_PENDULUM))
    assert np.isinf(arm.limits).all()
    q = random_states(arm, 2000, seed=1)[0]
    assert q.min() < -3.0 and q.max() > 3.0
    leg = converters.from_urdf(erd("quadruped_description/urdf/quadruped.urdf"),
                               tip_link="FL_shank")
    np.testing.assert_array_equal(leg.limits, [[-10.0, 10.0], [-np.inf, np.inf]])


def test_converted_double_pendulum_compiles_in_mujoco(tmp_path, capsys):
    out = tmp_path / "double_pendulum.xml"
    assert main(["convert", str(erd(DOUBLE_PENDULUM)), str(out)]) == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.njnt == 2 and not model.jnt_limited.any()
    back = converters.from_mjcf(out)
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
    arm = converters.from_urdf(erd("iris_description/robots/iris.urdf"),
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
    run = validate([erd(DOUBLE_PENDULUM)], states=10, progress=False, worked=False)
    out, err = capfd.readouterr()
    assert "WARNING" not in out + err
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert ("mujoco[double_pendulum.urdf]: MuJoCo warned: joint 'joint1' has equal lower and "
            "upper limits, limit ignored") in run.models[0].notes
