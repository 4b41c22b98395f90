"""``zrp convert`` and zrp.converters.load_model / save_model."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import zrp.converters
from zrp.converters import robots

import zrp
from zrp.cli import main

DATA = Path(__file__).parent / "data"
PUMA = Path(zrp.examples.__file__).parent / "puma_type.toml"
# A conversion writes repr floats; what comes back differs by the SI round trip only.
ROUND_TRIP_RTOL = 1e-12


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main(["convert", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("suffix", [".urdf", ".xml", ".mjcf", ".toml"])
def test_good_conversion_writes_the_file_and_one_line(tmp_path, capsys, suffix):
    out = tmp_path / f"puma{suffix}"
    code, stdout, stderr = run(capsys, PUMA, out)
    assert code == 0 and stderr == ""
    assert len(stdout.strip().splitlines()) == 1
    assert "'puma-type', 6 joints (RRRRRR)" in stdout
    assert "triangle inequality" in stdout  # the paper's link 4, noted
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]  # no temporary left
    with pytest.warns(zrp.NonPhysicalInertiaWarning, match="link 4"):
        back = zrp.converters.load_model(out)
    assert back.to_si().isclose(zrp.examples.puma_type().to_si(), rtol=ROUND_TRIP_RTOL)


def test_mjcf_output_notes_the_balanced_inertia(tmp_path, capsys):
    code, stdout, _ = run(capsys, PUMA, tmp_path / "puma.xml")
    assert code == 0
    assert "balanceinertia" in stdout and "zrp.converters.mujoco_model restores" in stdout


def test_vendor_urdf_with_links_given(tmp_path, capsys):
    out = tmp_path / "ur5.toml"
    code, stdout, _ = run(capsys, robots.robot_path("ur5"), out, "--base-link", "base_link",
                          "--tip-link", "tool0")
    assert code == 0
    assert "chain base_link -> tool0" in stdout and "wrist_3_link+ee_link+tool0" in stdout
    arm = zrp.load(out)
    assert arm.isclose(robots.load_robot("ur5"), rtol=ROUND_TRIP_RTOL)
    assert arm.joint_names[0] == "shoulder_pan_joint"


def test_panda_conversion_says_which_joints_it_locked(tmp_path, capsys):
    code, stdout, _ = run(capsys, robots.robot_path("panda"), tmp_path / "panda.xml",
                          "--base-link", "panda_link0", "--tip-link", "panda_hand_tcp")
    assert code == 0
    assert "locked at zero: panda_finger_joint1, panda_finger_joint2" in stdout


BAD = [
    ("malformed.urdf", "<robot name='x'><link name='a'>", "malformed XML"),
    ("planar.urdf", (DATA / "skewed_arm.urdf").read_text().replace("</robot>", (
        "<link name='slider'/><joint name='plane' type='planar'><parent link='l1'/>"
        "<child link='slider'/></joint></robot>")), "planar joints are not supported yet"),
    ("bad.xml", "<mujoco><worldbody><body><joint type='ball'/><inertial pos='0 0 0' mass='1' "
                "diaginertia='1 1 1'/></body></worldbody></mujoco>", "a ball joint on the chain"),
    ("bad.toml", "name = 'x'\n[[joint]]\ntype = 'R'\n", "joint 1: axis: missing"),
    ("nan.xml", (DATA / "skewed_arm.xml").read_text().replace('mass="2.0"', 'mass="nan"'),
     "<inertial> attribute mass='nan' (line 17): not a number"),
]


@pytest.mark.parametrize("name, text, message", BAD, ids=[b[0] for b in BAD])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, name, text,
                                                            message):
    src = tmp_path / name
    src.write_text(text)
    out = tmp_path / "out.urdf"
    code, stdout, stderr = run(capsys, src, out)
    assert code == 2 and stdout == ""
    assert len(stderr.strip().splitlines()) == 1 and message in stderr
    assert stderr.startswith(f"zrp convert: error: {src}: ") and "<string>" not in stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_failed_conversion_leaves_an_existing_output_alone(tmp_path, capsys):
    out = tmp_path / "arm.urdf"
    out.write_text("previous")
    src = tmp_path / "bad.urdf"
    src.write_text("<robot")
    assert run(capsys, src, out)[0] == 2
    assert out.read_text() == "previous"


@pytest.mark.parametrize("argv, message", [
    (["arm.stl", "out.urdf"], "arm.stl: unknown file type '.stl'; valid: .toml, .urdf, .xml, "
                              ".mjcf"),
    ([PUMA, "out.dae"], "out.dae: unknown file type '.dae'"),
    (["absent.urdf", "out.toml"], "absent.urdf: no such file"),
    ([PUMA, "no/such/dir/out.urdf"], "out.urdf: no such directory"),
    ([PUMA, "out.urdf", "--tip-link", "x"], "a ZRP file is one chain, from 'base' to 'hand'; it "
                                            "has no tip link 'x'"),
    ([PUMA, "out.urdf", "--tip-link", "hand"], None),
])
def test_bad_arguments_exit_2(tmp_path, capsys, argv, message):
    argv = [a if isinstance(a, Path) else tmp_path / a for a in argv[:2]] + argv[2:]
    code, _, stderr = run(capsys, *argv)
    if message is None:  # the ZRP file's own tip
        assert code == 0
        return
    assert code == 2 and message in stderr
    assert not (tmp_path / "out.urdf").exists() and not (tmp_path / "out.toml").exists()


def test_load_and_save_model_by_extension(tmp_path):
    arm = robots.load_robot("ur5")
    for suffix in (".toml", ".urdf", ".xml", ".mjcf"):
        path = tmp_path / f"arm{suffix}"
        zrp.converters.save_model(arm, path)
        back = zrp.converters.load_model(path)
        assert back.isclose(arm, rtol=ROUND_TRIP_RTOL)
        np.testing.assert_array_equal(back.limits, arm.limits)
    with pytest.raises(zrp.ModelError, match="unknown file type '.sdf'; valid: .toml, .urdf"):
        zrp.converters.save_model(arm, tmp_path / "arm.sdf")
    with pytest.raises(zrp.ModelError, match="unknown file type"):
        zrp.converters.load_model(tmp_path / "arm.sdf")


#: an arm as Menagerie's ur5e writes its passive terms: through a default class
PASSIVE_MJCF = """<mujoco model="ur5e">
  <default>
    <default class="ur5e"><joint damping="200" armature="0.1"/></default>
  </default>
  <worldbody>
    <body name="base">
      <body name="shoulder" pos="0 0 0.16">
        <joint name="shoulder_pan" class="ur5e" axis="0 0 1" frictionloss="2"/>
        <inertial pos="0 0 0" mass="3.7" diaginertia="0.0103 0.0103 0.0067"/>
        <body name="upper_arm" pos="0 0.14 0" quat="1 0 1 0">
          <joint name="shoulder_lift" class="ur5e" axis="0 1 0"/>
          <inertial pos="0 0 0.21" mass="8.4" diaginertia="0.134 0.134 0.0151"/>
          <body name="forearm" pos="0 -0.13 0.43">
            <joint name="elbow" type="slide" axis="0 0 1" damping="5" armature="2.5"/>
            <inertial pos="0 0 0.2" mass="2.3" diaginertia="0.031 0.031 0.004"/>
            <body name="wrist" pos="0 0 0.39"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_convert_keeps_damping_friction_and_armature(tmp_path, capsys):
    """zrp convert ur5e.xml ur5e.urdf keeps the joints' damping 200 and armature 0.1 (URDF
    <dynamics> and zrp's <zrp armature>), with no warning that they are dropped; MuJoCo's and
    Pinocchio's URDF readers see the damping and friction, and every further conversion
    keeps all three."""
    import mujoco
    import pinocchio as pin

    xml = tmp_path / "ur5e.xml"
    xml.write_text(PASSIVE_MJCF)
    code, stdout, stderr = run(capsys, xml, tmp_path / "ur5e.urdf")
    assert code == 0 and stderr == "", stderr
    assert "dropped" not in stdout and "no place for" not in stdout
    want = {"damping": [200.0, 200.0, 5.0], "friction": [2.0, 0.0, 0.0],
            "armature": [0.1, 0.1, 2.5]}
    text = (tmp_path / "ur5e.urdf").read_text()
    assert '<dynamics damping="200.0" friction="2.0" />' in text
    assert '<zrp armature="0.1" />' in text
    first = zrp.converters.load_model(xml)
    for name, step in (("ur5e.urdf", None), ("ur5e.toml", "ur5e.urdf"),
                       ("again.xml", "ur5e.toml"), ("again.urdf", "again.xml")):
        if step is not None:
            code, _, stderr = run(capsys, tmp_path / step, tmp_path / name)
            assert code == 0 and stderr == "", (name, stderr)
        back = zrp.converters.load_model(tmp_path / name)
        for field, values in want.items():
            np.testing.assert_allclose(getattr(back, field), values, rtol=1e-15, err_msg=name)
        assert back.isclose(first, rtol=ROUND_TRIP_RTOL), name
    # the libraries' own URDF readers
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "ur5e.urdf"))
    np.testing.assert_array_equal(model.dof_damping, want["damping"])
    np.testing.assert_array_equal(model.dof_frictionloss, want["friction"])
    pinocchio = pin.buildModelFromUrdf(str(tmp_path / "ur5e.urdf"))
    np.testing.assert_array_equal(pinocchio.damping, want["damping"])
    np.testing.assert_array_equal(pinocchio.friction, want["friction"])
    # zrp show lists them beside the tables
    assert main(["show", str(tmp_path / "ur5e.urdf")]) == 0
    shown = capsys.readouterr().out.splitlines()
    at = next(i for i, x in enumerate(shown) if x.startswith("passive terms, not in the "))
    assert [x.split() for x in shown[at + 1:at + 6]] == [
        ["k", "damping", "friction", "armature"], ["-", "-------", "--------", "--------"],
        ["1", "200", "2", "0.1"], ["2", "200", "0", "0.1"], ["3", "5", "0", "2.5"]]
    assert main(["show"]) == 0  # the paper's arm has none: no such table
    assert "passive terms" not in capsys.readouterr().out
    # the same arm in every file: zrp diff finds nothing, and names a term that differs
    assert main(["diff", str(xml), str(tmp_path / "again.urdf")]) == 0
    assert "same:" in capsys.readouterr().out
    (tmp_path / "less.xml").write_text(PASSIVE_MJCF.replace('damping="5"', 'damping="7"'))
    assert main(["diff", str(tmp_path / "ur5e.urdf"), str(tmp_path / "less.xml")]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("joint 3 'elbow': damping: 5 vs 7 "), lines
    assert len(lines) == 2


def test_a_negative_passive_term_in_a_file_is_one_line(tmp_path, capsys):
    xml = tmp_path / "bad.xml"
    xml.write_text(PASSIVE_MJCF.replace('damping="5"', 'damping="-5"'))
    code, stdout, stderr = run(capsys, xml, tmp_path / "bad.urdf")
    assert code == 2 and stdout == "" and not (tmp_path / "bad.urdf").exists()
    assert stderr.strip().splitlines() == [
        f"zrp convert: error: {xml}: joint 3 (elbow): damping: must be >= 0, got -5.0"], stderr
