"""The parser defects zrp knows (:data:`zrp.validation.defects.DEFECTS`), each found by
``zrp validate`` on a small file written here with the structure of the file it was seen in:
a ur5e-style root body with pos and quat (Menagerie), jaco-style mesh geoms with ``mass`` and
no ``<inertial>`` (dm_control), go2-style joint defaults through a class chain (Menagerie).
The cause line names the engine, the body or joint, the quantity and the upstream reference;
a perturbed file's cause comes from the engine's model read back, with exact values.
"""

from __future__ import annotations

import json
import re
import struct
from pathlib import Path

import numpy as np
import pytest

from zrp.cli import main

ROOT = Path(__file__).resolve().parents[1]

ROOT_POSE = """<mujoco model="rootpose">
  <compiler angle="radian"/>
  <worldbody>
    <body name="base" pos="0.1 0.2 0.3" quat="1 0 0 1">
      <inertial pos="0 0 0.05" mass="2" diaginertia="0.01 0.01 0.01"/>
      <body name="shoulder_link" pos="0 0 0.163">
        <joint name="shoulder_pan_joint" axis="0 0 1"/>
        <inertial pos="0.1 0 0" mass="3.7" diaginertia="0.0102 0.0102 0.00666"/>
        <body name="upper_arm_link" pos="0 0.138 0" quat="1 0 1 0">
          <joint name="shoulder_lift_joint" axis="0 1 0"/>
          <inertial pos="0 0 0.2125" mass="8.393" diaginertia="0.133 0.133 0.0151"/>
          <body name="wrist" pos="0 -0.131 0.425"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

GEOM_MASS = """<mujoco model="geommass">
  <compiler angle="radian"/>
  <asset><mesh name="box" file="box.stl"/></asset>
  <default><geom type="mesh"/></default>
  <worldbody>
    <body name="b_0">
      <joint name="joint_1" axis="0 0 1"/>
      <geom name="link_0" mesh="box" mass="0.8"/>
      <body name="b_1" pos="0.3 0 0">
        <joint name="joint_2" axis="0 1 0"/>
        <geom name="link_1" mesh="box" mass="0.643205"/>
        <body name="tip" pos="0.25 0 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

DEFAULT_CLASS = """<mujoco model="defaultclass">
  <compiler angle="radian"/>
  <default>
    <default class="go2">
      <joint axis="0 1 0" damping="0.1"/>
      <default class="abduction">
        <joint axis="1 0 0" range="-1.0472 1.0472"/>
      </default>
      <default class="hip">
        <default class="front_hip">
          <joint range="-1.5708 3.4907"/>
        </default>
      </default>
      <default class="knee">
        <joint range="-2.7227 -0.83776"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="FL_hip" pos="0 0 0.5" childclass="go2">
      <joint name="FL_hip_joint" class="abduction"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.02 0.03"/>
      <body name="FL_thigh" pos="0 0.08 0">
        <joint name="FL_thigh_joint" class="front_hip"/>
        <inertial pos="0 0 -0.1" mass="1" diaginertia="0.01 0.02 0.03"/>
        <body name="FL_calf" pos="0 0 -0.2">
          <joint name="FL_calf_joint" class="knee"/>
          <inertial pos="0 0 -0.1" mass="0.5" diaginertia="0.01 0.02 0.03"/>
          <body name="FL_foot" pos="0 0 -0.2"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def write_box_stl(path: Path) -> None:
    """A closed box mesh, 0.2 x 0.06 x 0.06 m from the origin along x (binary STL)."""
    lo, hi = np.array([0.0, -0.03, -0.03]), np.array([0.2, 0.03, 0.03])
    corners = [np.array([x, y, z]) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
               for z in (lo[2], hi[2])]
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1), (2, 3, 7),
             (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    out = bytearray(80) + struct.pack("<I", len(faces))
    for a, b, c in faces:
        A, B, C = corners[a], corners[b], corners[c]
        normal = np.cross(B - A, C - A)
        out += struct.pack("<12fH", *(normal / np.linalg.norm(normal)), *A, *B, *C, 0)
    path.write_bytes(bytes(out))


def validate(tmp_path: Path, name: str, text: str, engines: str, capsys) -> tuple[int, list, dict]:
    """``zrp validate`` of the file: exit code, its cause lines and its JSON."""
    path = tmp_path / name
    path.write_text(text)
    rc = main(["validate", str(path), "--states", "16", "--no-progress", "--engines", engines,
               "--report", str(tmp_path / "report")])
    out = capsys.readouterr().out.splitlines()
    run = json.loads((tmp_path / "report" / "run.json").read_text())
    return rc, [x for x in out if x.startswith("cause: ")], run


def test_pinocchio_drops_a_fixed_root_body_pose(tmp_path, capsys):
    rc, causes, run = validate(tmp_path, "ur5e_like.xml", ROOT_POSE, "zrp,pinocchio,mujoco",
                               capsys)
    assert rc == 1
    mine = [c for c in causes if c.startswith("cause: pinocchio[ur5e_like.xml]: ")]
    assert len(mine) == 1, causes
    line = mine[0]
    assert "body 'base': placement:" in line
    assert '<body name="base" pos="0.1 0.2 0.3" quat="1 0 0 1">' in line
    assert "pinocchio-mjcf-root-pose" in line and "pinocchio issue 2782" in line
    assert "pull request 2934" in line and f"Pinocchio {run['engines'][1]['version']}" in line
    # neither gravity nor a fit of the torques: the model read back says it exactly
    assert not any("gravity" in c or "least squares" in c or "not found" in c for c in causes)
    assert run["causes"] == causes


def test_pinocchio_ignores_a_mesh_geom_mass(tmp_path, capsys):
    write_box_stl(tmp_path / "box.stl")
    rc, causes, run = validate(tmp_path, "jaco_like.xml", GEOM_MASS, "zrp,pinocchio,mujoco",
                               capsys)
    assert rc == 1
    mine = [c for c in causes if c.startswith("cause: pinocchio[jaco_like.xml]: ")]
    b_1 = [c for c in mine if c.startswith("cause: pinocchio[jaco_like.xml]: joint 2 "
                                           "'joint_2': mass: ")]
    assert len(b_1) == 1, causes
    assert ("body 'b_1' has no <inertial>: MuJoCo computes 0.643205 kg from geom 'link_1' "
            '(mass="0.643205"); Pinocchio ') in b_1[0]
    assert re.search(r"MJCF parser read 1 kg", b_1[0]), b_1[0]
    assert "pinocchio-mjcf-geom-mass" in b_1[0]
    # from its model, not from its torques
    assert not any("least squares" in c or "not explained" in c or "not found" in c
                   for c in causes), causes
    assert run["causes"] == causes


def test_drake_loses_joint_defaults_through_a_class_without_joint(tmp_path, capsys):
    rc, causes, run = validate(tmp_path, "go2_like.xml", DEFAULT_CLASS, "zrp,drake,mujoco",
                               capsys)
    assert rc == 1
    mine = [c for c in causes if c.startswith("cause: drake[go2_like.xml]: ")]
    assert len(mine) == 1, causes
    line = mine[0]
    assert line.startswith("cause: drake[go2_like.xml]: joint 2 'FL_thigh_joint': axis: ")
    assert "default class 'go2'" in line and "class 'hip', which has no <joint>" in line
    assert "[0, 1, 0] in the file (MuJoCo), [0, 0, 1] in its model" in line
    assert "drake-mjcf-default-class" in line and "Drake 1.51" in line
    assert not any("gravity" in c or "not found" in c for c in causes), causes
    assert run["causes"] == causes


def test_a_perturbed_file_is_named_from_the_model_read_back(tmp_path, capsys):
    """One link 10% heavier in the MJCF than in the URDF: every engine reading the MJCF reads
    it so, and the description's line says it with the exact values; no engine's model read
    back differs from its own file, so no engine is blamed and no torques are fitted."""
    import zrp.converters
    from zrp.converters.robots import load_robot

    arm = load_robot("panda")
    zrp.converters.save_model(arm, tmp_path / "a.urdf")
    mass = arm.mass.copy()
    mass[2] *= 1.1
    zrp.converters.save_model(arm.replace(mass=mass), tmp_path / "b.xml")
    rc = main(["validate", str(tmp_path / "a.urdf"), str(tmp_path / "b.xml"), "--states", "16",
               "--no-progress", "--engines", "zrp,pinocchio,mujoco,drake"])
    causes = [x for x in capsys.readouterr().out.splitlines() if x.startswith("cause: ")]
    assert rc == 1
    assert len(causes) == 1, causes
    assert causes[0].startswith(f"cause: a.urdf vs b.xml: joint 3 {arm.joint_names[2]!r}: "
                                f"mass: {arm.mass[2]:.10g} vs {mass[2]:.10g} kg")


@pytest.mark.parametrize("engine", ["pinocchio", "mujoco", "drake", "pybullet"])
def test_a_changed_model_is_read_back_exactly(engine, tmp_path):
    """The model an engine holds, changed in the library after parsing (a link's mass set in
    its own data structure), is what its read-back says, to the digit."""
    import zrp.converters
    from zrp.validation import registry
    from zrp.validation.causes import model_causes
    from zrp.validation.run import build_engines, load_model

    path = tmp_path / "ur5e_like.xml"
    path.write_text(ROOT_POSE.replace('pos="0.1 0.2 0.3" quat="1 0 0 1"', ""))
    if engine == "pybullet":  # it reads URDF
        zrp.converters.save_model(load_model(path).arm, path.with_suffix(".urdf"))
        path = path.with_suffix(".urdf")
    model = load_model(path)
    (built,) = build_engines(model, registry.select([engine]))
    e = built.engine
    if engine == "pinocchio":
        e.pin_model.inertias[2].mass = 9.5
    elif engine == "mujoco":
        e.mj_model.body_mass[3] = 9.5
    elif engine == "pybullet":
        import pybullet as pb

        link = next(k for k in range(pb.getNumJoints(e.body, physicsClientId=e.client))
                    if pb.getJointInfo(e.body, k, physicsClientId=e.client)[1].decode()
                    == "shoulder_lift_joint")
        pb.changeDynamics(e.body, link, mass=9.5, physicsClientId=e.client)
    else:
        from pydrake.multibody.tree import SpatialInertia, UnitInertia

        body = e.plant.GetBodyByName("upper_arm_link")
        M = body.CalcSpatialInertiaInBodyFrame(e.context)
        unit = M.get_unit_inertia()
        body.SetSpatialInertiaInBodyFrame(e.context, SpatialInertia(9.5, M.get_com(), UnitInertia(
            unit.get_moments()[0], unit.get_moments()[1], unit.get_moments()[2],
            unit.get_products()[0], unit.get_products()[1], unit.get_products()[2])))
    lines = [line for line, _ in model_causes(e, model, 1e-9)]
    assert any(line.startswith(f"cause: {e.name}: joint 2 'shoulder_lift_joint': mass: 8.393 vs "
                               "9.5 kg") for line in lines), lines


def test_readme_lists_every_known_defect_with_its_test():
    from zrp.validation.defects import DEFECTS

    text = (ROOT / "README.md").read_text()
    for defect in DEFECTS:
        row = next((x for x in text.splitlines() if x.startswith(f"| `{defect.id}` ")), None)
        assert row is not None, defect.id
        assert defect.reference in row and f"`{defect.test}`" in row
        test = defect.test.split("::")[1]
        assert f"def {test}(" in (ROOT / defect.test.split("::")[0]).read_text()


def test_a_cause_is_printed_only_under_what_it_can_move(tmp_path, capsys):
    """The MJCF of an arm with damping 200 on every joint (which no engine computes with) and
    a tool frame 1 cm off: every torque agrees and the hand pose disagrees, so the tool frame
    is named and the damping is not (it cannot move a hand pose)."""
    import zrp.converters
    from zrp.converters.robots import load_robot

    arm = load_robot("ur5")
    zrp.converters.save_model(arm, tmp_path / "a.urdf")
    d = arm.d.copy()
    d[-1] += [0.0, 0.01, 0.0]
    zrp.converters.save_model(arm.replace(d=d), tmp_path / "b.xml")
    text = (tmp_path / "b.xml").read_text()
    (tmp_path / "b.xml").write_text(text.replace('damping="0"', 'damping="200"', 1))
    rc = main(["validate", str(tmp_path / "a.urdf"), str(tmp_path / "b.xml"), "--states", "16",
               "--no-progress", "--engines", "zrp,pinocchio,mujoco", "--report",
               str(tmp_path / "report")])
    causes = [x for x in capsys.readouterr().out.splitlines() if x.startswith("cause: ")]
    run = json.loads((tmp_path / "report" / "run.json").read_text())
    failed = {c["quantity"] for c in run["comparisons"] if not c["passed"]}
    assert rc == 1 and failed == {"hand_pose", "hand_jacobian"}, failed
    assert any(": arm: tool frame: " in c for c in causes), causes
    assert not any("damping" in c or "not found" in c for c in causes), causes
    # zrp diff does list the damping: the run leaves it out because it moves no hand pose
    from zrp.diff import diff_files

    said = diff_files(tmp_path / "a.urdf", tmp_path / "b.xml").differences
    assert {d.quantity for d in said} == {"tool frame", "damping"}
