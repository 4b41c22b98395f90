"""The paper's worked example (section 3) and the commands ``zrp example`` and ``zrp show``.

The findings asserted are the paper's (section 3, after eq 38): q4 makes a full turn while
the other joints return to their start values, q3 hardly changes (in fact not at all), the
torques at the start and the end are the static ones, joints 2 and 3 carry most of the
gravity load. The torques are checked against Pinocchio's RNEA on the model built directly
from the arm's numbers.
"""

from __future__ import annotations

import csv
import importlib

import numpy as np
import pin_direct
import pinocchio as pin
import pytest

import zrp
from zrp.cli import main
from zrp.example import CSV_NAME, FIGURES, worked_example, write_outputs

# The inverse kinematics converges to 1e-10 in, i.e. ~1e-11 rad at the arm's ~20 in levers;
# joints returning to their start (or q4 after a full turn) agree to well within this.
RETURN_TOL = 1e-9
# The required bound on q3's range (the wrist centre stays at a fixed distance from joint 2).
Q3_RANGE_TOL = 1e-9
# The same bound on that distance's range (in), the geometric reason for it.
WRIST_DISTANCE_TOL = 1e-9
# Agreement with Pinocchio's rnea / gravity torques, relative to the largest torque (issue 3).
TORQUE_RTOL = 1e-9
# A rendered figure of the paper's size is tens of kB; a blank or broken one is far smaller.
MIN_PNG_BYTES = 10_000


@pytest.fixture(scope="module")
def example():
    return worked_example()


@pytest.fixture(scope="module")
def pin_model(example):
    return pin_direct.build(example.arm)


def test_samples_and_shapes(example):
    assert example.t.shape == (901,)
    assert example.t[0] == 0.0 and example.t[-1] == 9.0
    np.testing.assert_allclose(np.diff(example.t), 0.01, rtol=0, atol=1e-12)
    for x in (example.q, example.qd, example.qdd, example.tau):
        assert x.shape == (901, 6) and np.all(np.isfinite(x))


def test_starts_on_the_branch_nearest_the_zero_position(example):
    assert example.branches.shape == (8, 6)
    np.testing.assert_allclose(example.q[0], example.branches[0], rtol=0, atol=1e-12)
    norms = np.linalg.norm(example.branches, axis=1)
    assert norms[0] == norms.min()


def test_q4_turns_once_and_the_other_joints_return(example):
    q = example.q
    change = q[-1] - q[0]
    assert abs(abs(change[3]) - 2 * np.pi) < RETURN_TOL
    others = [0, 1, 2, 4, 5]
    assert np.abs(change[others]).max() < RETURN_TOL
    # continuous: no jumps between samples (q4 moves at most ~1.3 rad/s * 0.01 s)
    assert np.abs(np.diff(q, axis=0)).max() < 0.02


def test_q3_does_not_change(example, pin_model):
    assert np.ptp(example.q[:, 2]) < Q3_RANGE_TOL
    model, data, _ = pin_model
    distance = []
    for q in example.q:
        pin.forwardKinematics(model, data, q)
        distance.append(np.linalg.norm(data.oMi[4].translation - data.oMi[2].translation))
    assert np.ptp(distance) < WRIST_DISTANCE_TOL


def test_rest_at_both_ends(example):
    for i in (0, -1):
        np.testing.assert_array_equal(example.qd[i], 0.0)
        np.testing.assert_array_equal(example.qdd[i], 0.0)


def test_torques_agree_with_pinocchio_rnea_along_the_path(example, pin_model):
    model, data, _ = pin_model
    tau = np.array([pin.rnea(model, data, q, qd, qdd).copy()
                    for q, qd, qdd in zip(example.q, example.qd, example.qdd, strict=True)])
    assert np.abs(example.tau - tau).max() < TORQUE_RTOL * np.abs(tau).max()


def test_end_torques_are_the_static_gravity_torques(example, pin_model):
    model, data, _ = pin_model
    for i in (0, -1):
        g = pin.computeGeneralizedGravity(model, data, example.q[i])
        assert np.abs(example.tau[i] - g).max() < TORQUE_RTOL * np.abs(g).max()
    # the start and end configurations hold the same static load
    np.testing.assert_allclose(example.tau[-1], example.tau[0], rtol=0,
                               atol=TORQUE_RTOL * np.abs(example.tau[0]).max())


def test_joints_2_and_3_carry_the_largest_gravity_load(example, pin_model):
    model, data, _ = pin_model
    gravity = np.array([pin.computeGeneralizedGravity(model, data, q).copy()
                        for q in example.q])
    two_largest = np.sort(np.argsort(-np.abs(gravity), axis=1)[:, :2], axis=1)
    assert np.all(two_largest == [1, 2])  # joints 2 and 3 (0-based 1, 2) at every sample
    # and they dominate the torques the actuators actually give
    tau = np.abs(example.tau)
    assert np.all(tau[:, [1, 2]].min(axis=1) > tau[:, [0, 3, 4, 5]].max(axis=1))


@pytest.mark.parametrize("kwargs, message", [
    ({"dt": 0.0}, "dt: must be a positive"),
    ({"dt": float("nan")}, "dt: must be a positive"),
    ({"t_end": 10.0}, "t_end: must be in (0, 9]"),
    ({"dt": 0.007}, "not a whole number of steps"),
    ({"dt": 1e-7}, "at most 1000000 are allowed"),
])
def test_bad_sampling_raises_state_error(kwargs, message):
    with pytest.raises(zrp.StateError) as info:
        worked_example(**kwargs)
    assert message in str(info.value)


# -- zrp example ---------------------------------------------------------------------------


def test_example_command_writes_the_csv_and_figures(tmp_path, capsys, example):
    out = tmp_path / "new" / "dir"
    assert main(["example", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.split()
    assert sorted(printed) == sorted(str(out / name) for name in [CSV_NAME, *FIGURES])
    assert sorted(p.name for p in out.iterdir()) == sorted([CSV_NAME, *FIGURES])
    with open(out / CSV_NAME, newline="") as fh:
        rows = list(csv.reader(fh))
    header = ["t"] + [f"{x}{k}" for x in ("q", "qd", "qdd", "tau") for k in range(1, 7)]
    assert rows[0] == header
    assert len(rows) == 1 + 901
    table = np.array(rows[1:], dtype=float)
    expected = np.column_stack([example.t, example.q, example.qd, example.qdd, example.tau])
    np.testing.assert_array_equal(table, expected)  # written with 17 significant digits
    from matplotlib.image import imread

    for name in FIGURES:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > MIN_PNG_BYTES
        image = imread(out / name)
        assert image.shape[0] > 300 and image.shape[1] > 400 and image.std() > 0.01


@pytest.mark.parametrize("where", ["file", "under_file"])
def test_example_command_refuses_an_unwritable_out_and_writes_nothing(tmp_path, capsys, where):
    blocker = tmp_path / "plain.txt"
    blocker.write_text("not a directory")
    out = blocker if where == "file" else blocker / "out"
    before = sorted(tmp_path.rglob("*"))
    assert main(["example", "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("zrp example: error: --out")
    assert sorted(tmp_path.rglob("*")) == before
    assert blocker.read_text() == "not a directory"


def test_example_command_removes_the_directory_it_made_when_it_fails(tmp_path, capsys,
                                                                    monkeypatch):
    module = importlib.import_module("zrp.example")

    def unreachable(*args, **kwargs):
        raise zrp.IKError("path sample 17: inverse kinematics did not converge")

    monkeypatch.setattr(module, "worked_example", unreachable)
    out = tmp_path / "a" / "b"
    assert main(["example", "--out", str(out)]) == 2
    assert "path sample 17" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_write_outputs_leaves_nothing_when_a_rename_fails(tmp_path, monkeypatch, example):
    module = importlib.import_module("zrp.example")
    calls = {"n": 0}
    real_replace = module.os.replace

    def failing_replace(src, dst):
        calls["n"] += 1
        if calls["n"] == 3:
            raise OSError(28, "No space left on device")
        real_replace(src, dst)

    monkeypatch.setattr(module.os, "replace", failing_replace)
    out = tmp_path / "out"
    with pytest.raises(OSError):
        write_outputs(example, out)
    assert not out.exists()


# -- zrp show -------------------------------------------------------------------------------


def test_show_prints_the_paper_tables(capsys):
    assert main(["show"]) == 0
    text = capsys.readouterr().out
    lines = text.splitlines()
    assert lines[0].startswith("puma-type: 6 joints (RRRRRR)")
    assert "Table 1: joints and links at the zero position (in)" in text
    row = next(line for line in lines if line.startswith("2  shoulder"))
    assert row.split("  ")[0:1] == ["2"] and "(0, 1, 0)" in row and "(8, 2, 0)" in row
    assert "(9, -2, 0)" in row and "(17, 0, 0)" in row
    link4 = next(line for line in lines if line.startswith("4  12 "))
    assert link4.split()[3:6] == ["1.405", "1.585", "0.034"]
    assert "gravity: (0, 0, -386.089) in/s^2" in text
    assert "point h (17, 10, -22) in" in text and "axial u_0a (0, 0, -1)" in text
    assert "transverse u_0t (0, -1, 0)" in text
    centres = lines[lines.index("joint centres at the zero position (in):") + 3:][:6]
    assert [c.split("  ", 1)[1].strip() for c in centres] == [
        "(0, 0, 0)", "(0, 10, 0)", "(17, 10, 0)", "(17, 10, -17)", "(17, 10, -17)",
        "(17, 10, -17)"]
    assert "triangle inequality" in text  # Table 2's link 4, kept as printed


TURNED = """<robot name="turned">
  <link name="base"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0 0 3.141592653589793"/><axis xyz="1 0 0"/></joint>
  <link name="l1"><inertial><origin xyz="0.1 0 0" rpy="0.3 0.2 0.1"/><mass value="1"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 1 0"/></joint>
  <link name="l2"><inertial><origin xyz="0.1 0 0"/><mass value="0.5"/>
    <inertia ixx="0.005" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>
"""


def test_show_prints_round_off_as_zero(tmp_path, capsys):
    """A half turn about z and a quarter turn about x leave ~1e-16 in axes, vectors and
    inertias (1.22465e-16 where cos(pi) meets sin(pi)): shown as 0, real entries as they are."""
    import zrp.converters

    path = tmp_path / "turned.urdf"
    path.write_text(TURNED)
    arm = zrp.converters.load_model(path)
    assert 0 < abs(arm.axes[0, 1]) < 1e-15 and 0 < abs(arm.inertia[1, 0, 1]) < 1e-17  # in it
    assert main(["show", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[5].split() == ["1", "j1", "R", "(-1,", "0,", "0)", "(-0.1,", "0,", "0)",
                                "(-0.2,", "0,", "0)", "(-0.3,", "0,", "0)"]
    assert lines[6].split()[3:6] == ["(0,", "0,", "1)"]
    link2 = next(x for x in lines if x.startswith("2  9.80665"))
    assert link2.split()[3:] == ["0.0104904", "0.0199043", "0.0196053", "-0.00095414",
                                 "-0.00193736", "-0.000194385"]  # a turned inertia: real
    link3 = next(x for x in lines if x.startswith("3  4.90332"))
    assert link3.split()[3:] == ["0.005", "0.01", "0.01", "0", "0", "0"]
    assert "point h (-0.3, 0, 0.1) m" in "\n".join(lines)


def test_show_reads_toml_and_urdf(tmp_path, capsys, puma):
    import zrp.converters
    toml = tmp_path / "arm.toml"
    zrp.dump(puma, toml)
    assert main(["show", str(toml)]) == 0
    text = capsys.readouterr().out
    assert "point h (17, 10, -22) in" in text and "note:" in text
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(zrp.converters.to_urdf(puma))
    assert main(["show", str(urdf)]) == 0
    text = capsys.readouterr().out
    assert "Table 1: joints and links at the zero position (m)" in text
    assert "(0.4318, 0, 0)" in text  # b_03 = 17 in


@pytest.mark.parametrize("name, message", [
    ("arm.stl", "unknown file type '.stl'"),
    ("missing.toml", "cannot read"),
])
def test_show_bad_input_is_one_line_exit_2(tmp_path, capsys, name, message):
    path = tmp_path / name
    if name.endswith(".stl"):
        path.write_text("solid")
    assert main(["show", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert len(captured.err.strip().splitlines()) == 1 and message in captured.err


def test_docstring_examples():
    import doctest

    for name in ("zrp.show", "zrp.example"):
        result = doctest.testmod(importlib.import_module(name))
        assert result.failed == 0
    assert doctest.testmod(importlib.import_module("zrp.show")).attempted >= 2
