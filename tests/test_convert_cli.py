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
    ("ambiguous.urdf", (DATA / "skewed_arm.urdf").read_text(), "ambiguous tip"),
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
