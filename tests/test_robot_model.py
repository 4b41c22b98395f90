"""The whole robot (zrp.Robot) from files: real trees against Pinocchio's and MuJoCo's own
readers, chains against the chain importers, the TOML tree form, and bad input."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st
from zrp.converters.mjcf import import_robot_mjcf
from zrp.converters.robots import ROBOTS, load_robot, robots_dir
from zrp.converters.tree import _children, chain_from_robot
from zrp.converters.urdf import import_robot_urdf, pinocchio_joint_order, urdf_tree

import zrp
from zrp.cli import main
from zrp.io import tomllib

#: example-robot-data's trees with floating bases (the issue's list)
TREES = {
    "talos": "talos_data/robots/talos_reduced.urdf",
    "solo12": "solo_description/robots/solo12.urdf",
    "go2": "go2_description/urdf/go2.urdf",
    "g1": "g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "hyq": "hyq_description/robots/hyq_no_sensors.urdf",
    "romeo": "romeo_description/urdf/romeo.urdf",
}


def _path(name: str) -> Path:
    return robots_dir() / TREES[name]


def _quiet(load, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load(*args, **kwargs)


def _link_frame(robot: zrp.Robot, j: int) -> tuple[np.ndarray, np.ndarray]:
    """(R, p) of the link joint j moves: its own frame, else its joint centre in base axes."""
    link = robot.link_names[j]
    for f in robot.frames:
        if f.name == link:
            return f.rotation, f.position
    return np.eye(3), robot.centres[j]


def _same_robot(a: zrp.Robot, b: zrp.Robot) -> None:
    """Every field equal, bit for bit."""
    for fld in ("parents", "axes", "centres", "prismatic", "mass", "com", "inertia", "distal",
                "limits", "armature", "damping", "friction", "base_com", "base_inertia",
                "gravity"):
        np.testing.assert_array_equal(getattr(a, fld), getattr(b, fld), err_msg=fld)
    for fld in ("joint_names", "link_names", "base_link", "base_mass", "floating", "name",
                "units"):
        assert getattr(a, fld) == getattr(b, fld), fld
    assert [(f.name, f.link) for f in a.frames] == [(f.name, f.link) for f in b.frames]
    for f, g in zip(a.frames, b.frames, strict=True):
        np.testing.assert_array_equal(f.position, g.position)
        np.testing.assert_array_equal(f.rotation, g.rotation)


def _same_arm(a: zrp.Arm, b: zrp.Arm, rtol: float = 1e-14) -> None:
    assert a.isclose(b, rtol=rtol), (a, b)
    for fld in ("joint_names", "link_names", "base_link", "tip_link", "name", "units"):
        assert getattr(a, fld) == getattr(b, fld), fld
    np.testing.assert_array_equal(a.limits, b.limits)
    np.testing.assert_array_equal(a.distal, b.distal)


# -- real trees against Pinocchio and MuJoCo -----------------------------------------------------


@pytest.mark.parametrize("name", TREES)
def test_floating_urdf_is_pinocchios_free_flyer_model(name):
    path = _path(name)
    robot = _quiet(zrp.load, path, floating_base=True)
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    data = model.createData()
    assert isinstance(robot, zrp.Robot) and robot.floating
    assert (robot.nq, robot.nv) == (model.nq, model.nv)
    names = list(model.names)[2:]
    # the same tree: each joint's parent is Pinocchio's (by name; 1 is the free flyer)
    at = {n: k for k, n in enumerate(robot.joint_names)}
    for i, n in enumerate(names, start=2):
        p = model.parents[i]
        assert robot.parents[at[n]] == (at[model.names[p]] if p > 1 else -1), n
    # Pinocchio's order is depth-first too, a link's children sorted by joint name (urdfdom's
    # std::map); zrp's is the file's (MuJoCo's): the same on solo12, go2 and g1
    assert pinocchio_joint_order(robot) == tuple(names)
    assert (robot.joint_names == tuple(names)) == (name in ("solo12", "go2", "g1"))
    total = pin.computeTotalMass(model)
    assert abs(robot.total_mass() - total) <= 1e-12 * total
    q = pin.neutral(model)
    pin.forwardKinematics(model, data, q)
    pin.computeJointJacobians(model, data, q)
    for i, n in enumerate(names, start=2):
        j = at[n]
        R, p = _link_frame(robot, j)
        np.testing.assert_allclose(p, data.oMi[i].translation, rtol=0, atol=1e-12)
        np.testing.assert_allclose(robot.centres[j], data.oMi[i].translation, rtol=0, atol=1e-12)
        np.testing.assert_allclose(R, data.oMi[i].rotation, rtol=0, atol=1e-12)
        J = pin.getJointJacobian(model, data, i, pin.ReferenceFrame.WORLD)
        column = J[:3, model.joints[i].idx_v] if robot.prismatic[j] else \
            J[3:, model.joints[i].idx_v]
        np.testing.assert_allclose(robot.axes[j], column, rtol=0, atol=1e-12)
        inertia = model.inertias[i]  # the link and the links fixed to it, as the robot's
        assert abs(robot.mass[j] - inertia.mass) <= 1e-12 * max(inertia.mass, 1.0)
        if inertia.mass > 0:
            np.testing.assert_allclose(robot.com[j], data.oMi[i].act(inertia.lever), rtol=0,
                                       atol=1e-12)


def _mujoco_floating(path: Path):
    """MuJoCo's own URDF compiler on the file, a free joint added to the root (MjSpec),
    fixed links kept as bodies; mass properties set to 1 (this checks the structure and the
    kinematics: MuJoCo refuses hyq's and romeo's inertias, which the masses above check)."""
    from zrp.validation.mujoco_engine import _strip_urdf_geometry

    spec = mujoco.MjSpec.from_string(_strip_urdf_geometry(path))
    spec.compiler.fusestatic = False
    for e in list(spec.equalities):  # mimic joints: independent in the robot
        spec.delete(e)
    for b in spec.bodies:
        b.mass, b.inertia, b.explicitinertial = 1.0, [1.0, 1.0, 1.0], True
        b.fullinertia, b.ipos, b.iquat = [np.nan] * 6, [0.0] * 3, [1.0, 0.0, 0.0, 0.0]
    spec.worldbody.first_body().add_freejoint()
    return spec.compile()


@pytest.mark.parametrize("name", TREES)
def test_floating_urdf_is_mujocos_model_in_its_order(name):
    path = _path(name)
    robot = _quiet(zrp.load, path, floating_base=True)
    m = _mujoco_floating(path)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    assert (robot.nq, robot.nv) == (m.nq, m.nv)
    assert robot.joint_names == tuple(m.joint(i).name for i in range(1, m.njnt))
    for j, n in enumerate(robot.joint_names):
        jid = m.joint(n).id
        np.testing.assert_allclose(robot.centres[j], d.xanchor[jid], rtol=0, atol=1e-12)
        np.testing.assert_allclose(robot.axes[j], d.xaxis[jid], rtol=0, atol=1e-12)
        R, p = _link_frame(robot, j)
        b = m.body(robot.link_names[j]).id
        np.testing.assert_allclose(p, d.xpos[b], rtol=0, atol=1e-12)
        np.testing.assert_allclose(R, d.xmat[b].reshape(3, 3), rtol=0, atol=1e-12)
    for f in robot.frames:  # every fixed link is a frame at its body's pose
        b = m.body(f.name).id
        np.testing.assert_allclose(f.position, d.xpos[b], rtol=0, atol=1e-12)


def _leaves(path: Path) -> tuple[str, list[str]]:
    bodies = urdf_tree(path)[0]
    children = _children(bodies)
    return bodies[0].name, [b.name for i, b in enumerate(bodies) if not children[i]]


@pytest.mark.parametrize("name", TREES)
def test_chains_of_the_robot_are_the_importers(name):
    """Root-to-leaf chains (every fourth leaf, each limb's and sensor's): the robot's chain is
    the arm zrp.load(path, base_link=..., tip_link=...) gives, to 1e-14 and by name."""
    path = _path(name)
    robot = _quiet(zrp.load, path, floating_base=True)
    root, leaves = _leaves(path)
    compared = 0
    for leaf in leaves[::2]:
        try:
            arm = _quiet(zrp.load, path, base_link=root, tip_link=leaf)
        except zrp.ModelError as exc:  # a mimic joint on the chain, or nothing that moves
            assert re.search("mimics joint|no moving joint", str(exc)), exc
            continue
        _same_arm(robot.chain(root, leaf), arm)
        compared += 1
    assert compared >= 2


def test_mimic_joints_are_independent_joints_kept_as_mimics_with_a_note():
    robot, notes = _quiet(import_robot_urdf, _path("romeo"))
    assert "LFinger12" in robot.joint_names
    (note,) = [n for n in notes if "mimic" in n]
    assert note.startswith("mimic joints kept as mimics, independent joints for the dynamics: ")
    assert "LFinger12 (mimics LHand)" in note
    assert ("LFinger12", "LHand") in [(m.joint, m.leader) for m in robot.mimics]


def test_whole_file_is_an_arm_where_it_is_one_fixed_chain(tmp_path):
    """A serial chain on a fixed base loads as the Arm it always did; a branching or floating
    file as a Robot; the commands still take a chain (a branching file's tip is ambiguous)."""
    arm = zrp.examples.puma_type()
    for suffix in (".urdf", ".xml", ".toml"):
        path = tmp_path / f"puma{suffix}"
        zrp.save(arm, path)
        loaded = _quiet(zrp.load, path)
        assert isinstance(loaded, zrp.Arm)
        _same_arm(loaded, _quiet(zrp.converters.load_model, path), rtol=0)
        floating = _quiet(zrp.load, path, floating_base=True) if suffix != ".xml" else None
        if floating is not None:
            assert floating.floating and floating.nq == arm.n + 7
    with pytest.raises(zrp.ModelError, match="an MJCF model says itself whether its base"):
        zrp.load(tmp_path / "puma.xml", floating_base=True)
    go2 = _path("go2")
    assert isinstance(_quiet(zrp.load, go2), zrp.Robot)
    with pytest.raises(zrp.ModelError, match="ambiguous tip"):
        zrp.converters.load_model(go2)
    with pytest.raises(zrp.ModelError, match="floating_base: a chain's base is fixed"):
        zrp.load(f"{go2}::base..FL_foot", floating_base=True)
    _same_arm(_quiet(zrp.load, f"{go2}::base..FL_foot"),
              _quiet(zrp.converters.from_urdf, go2, base_link="base", tip_link="FL_foot"), rtol=0)


# -- MJCF ---------------------------------------------------------------------------------------

_MJCF = """<mujoco model="walker">
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="floor_marker" pos="3 0 0"/>
    <body name="pelvis" pos="0.1 0.2 1.0" quat="0.9 0.1 0.3 0.2">
      <freejoint name="root"/>
      <inertial pos="0 0 0.01" mass="5" diaginertia="0.1 0.2 0.15"/>
      <site name="imu" pos="0 0 0.05"/>
      <body name="hip" pos="0 0.1 -0.1">
        <joint name="hip_x" type="hinge" axis="1 0 0" pos="0 0 0.02"/>
        <joint name="hip_y" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 -0.2" mass="3" diaginertia="0.05 0.05 0.01"/>
        <body name="shin" pos="0 0 -0.4" euler="0.1 0.2 0.3">
          <joint name="knee" type="slide" axis="0 0 1" ref="0.05"/>
          <inertial pos="0 0 -0.2" mass="2" diaginertia="0.03 0.03 0.005"/>
          <body name="foot" pos="0 0 -0.4">
            <inertial pos="0.05 0 0" mass="0.5" diaginertia="0.001 0.002 0.002"/>
            <site name="sole" pos="0.02 0 -0.03" euler="0 0.5 0"/>
          </body>
        </body>
      </body>
      <body name="arm" pos="0 -0.2 0.3">
        <joint name="shoulder" type="hinge" axis="0 1 1"/>
        <inertial pos="0 0 -0.1" mass="1" diaginertia="0.01 0.01 0.002"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_mjcf_free_joint_is_the_floating_base(tmp_path):
    path = tmp_path / "walker.xml"
    path.write_text(_MJCF)
    robot = zrp.load(path)
    assert isinstance(robot, zrp.Robot)
    _same_robot(robot, import_robot_mjcf(path)[0])
    assert import_robot_mjcf(path)[1] == (
        "fixed to the world, not part of the floating robot, left out: world, floor_marker",)
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    assert robot.floating and (robot.nq, robot.nv) == (m.nq, m.nv)
    assert robot.joint_names == tuple(m.joint(i).name for i in range(1, m.njnt))
    assert robot.link_names == ("hip_hip_x", "hip", "shin", "arm")
    assert robot.parents.tolist() == [-1, 0, 1, -1]
    assert robot.base_link == "pelvis"
    assert {f.name: f.link for f in robot.frames if f.name != f.link} == {
        "imu": "pelvis", "foot": "shin", "sole": "shin"}
    total = float(m.body_mass[2:].sum())  # the robot: all but the world and its marker
    assert abs(robot.total_mass() - total) <= 1e-12 * total
    # coordinates: the pelvis frame at qpos0; gravity in the world's axes (MuJoCo's qpos of the
    # free joint is the base's pose in the world)
    b = m.body("pelvis").id
    R0, p0 = d.xmat[b].reshape(3, 3), d.xpos[b]
    np.testing.assert_array_equal(robot.gravity, m.opt.gravity)
    for j, n in enumerate(robot.joint_names):
        jid = m.joint(n).id
        np.testing.assert_allclose(robot.centres[j], R0.T @ (d.xanchor[jid] - p0), atol=1e-14)
        np.testing.assert_allclose(robot.axes[j], R0.T @ d.xaxis[jid], atol=1e-14)
    # the chains are the MJCF importer's, to a site too, but for gravity: the importer's is at
    # qpos0, where this pelvis is turned, the robot's at its zero position, where it is not
    for tip in ("sole", "foot", "arm", "hip"):
        arm = _quiet(zrp.load, path, base_link="pelvis", tip_link=tip)
        np.testing.assert_allclose(arm.gravity, R0.T @ m.opt.gravity, rtol=1e-15)
        _same_arm(robot.chain("pelvis", tip), arm.replace(gravity=m.opt.gravity))
    # a pelvis not turned at qpos0 (as humanoids' files have it): the very same chains
    upright = tmp_path / "upright.xml"
    upright.write_text(_MJCF.replace(' quat="0.9 0.1 0.3 0.2"', ""))
    robot = _quiet(zrp.load, upright)
    for tip in ("sole", "foot", "arm", "hip"):
        _same_arm(robot.chain("pelvis", tip), _quiet(zrp.load, upright, base_link="pelvis",
                                                      tip_link=tip))


def test_mjcf_fixed_base_is_the_body_fixed_at_the_world_origin(tmp_path):
    """As the MJCF importer's default base: the one joint-less body at the world's origin
    (the base link zrp.converters.to_mjcf writes); the world is a frame on it."""
    path = tmp_path / "two_arms.xml"
    path.write_text("""<mujoco model="two-arms">
  <worldbody>
    <body name="base">
      <inertial pos="0 0 0.1" mass="4" diaginertia="0.1 0.1 0.1"/>
      <body name="left" pos="0 0.3 0.2"><joint name="l1" axis="0 1 0"/>
        <inertial pos="0.2 0 0" mass="1" diaginertia="0.01 0.02 0.02"/>
        <body name="left_tip" pos="0.4 0 0"><site name="left_tool" quat="0 1 0 0"/></body>
      </body>
      <body name="right" pos="0 -0.3 0.2"><joint name="r1" axis="0 1 0"/>
        <joint name="r2" type="slide" axis="1 0 0"/>
        <inertial pos="0.2 0 0" mass="1" diaginertia="0.01 0.02 0.02"/>
      </body>
    </body>
  </worldbody>
</mujoco>
""")
    robot = _quiet(zrp.load, path)
    assert isinstance(robot, zrp.Robot) and not robot.floating
    assert robot.base_link == "base" and robot.base_mass == 4.0
    assert robot.joint_names == ("l1", "r1", "r2")
    assert robot.link_names == ("left", "right_r1", "right")
    assert robot.frame("world").link == "base"
    for base, tip in ((None, "left_tool"), ("world", "left_tip"), ("base", "right")):
        _same_arm(robot.chain(base, tip), _quiet(zrp.converters.from_mjcf, path,
                                                 base_body=base, tip_body=tip))


def test_mjcf_ball_joint_is_named(tmp_path):
    text = _MJCF.replace('<joint name="hip_x" type="hinge" axis="1 0 0" pos="0 0 0.02"/>\n'
                         '        <joint name="hip_y" type="hinge" axis="0 1 0"/>',
                         '<joint name="hip_x" type="ball"/>')
    path = tmp_path / "bad.xml"
    path.write_text(text)
    with pytest.raises(zrp.ModelError, match=r"joint 'hip_x' \(in body 'hip'\): a ball joint; "
                                             r"ball joints are not supported yet") as info:
        _quiet(zrp.load, path)
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)


_URDF = """<robot name="r">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="a"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0"
    izz="1"/></inertial></link>
  <joint name="loose" type="KIND"><parent link="a"/><child link="b"/></joint>
  <link name="b"/>
</robot>
"""


@pytest.mark.parametrize("kind,message", [
    ("planar", r"joint 'loose' \(line 7\): a planar joint; planar joints are not supported yet"),
    ("floating", r"joint 'loose' \(line 7\): a floating joint below the root; a floating base"),
])
def test_urdf_joints_a_robot_cannot_hold_are_named(tmp_path, kind, message):
    path = tmp_path / "bad.urdf"
    path.write_text(_URDF.replace("KIND", kind))
    with pytest.raises(zrp.ModelError, match=message) as info:
        _quiet(zrp.load, path, floating_base=True)
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)


def test_talos_as_mjcf_with_a_free_joint_is_the_floating_urdf(tmp_path):
    """talos_reduced through MuJoCo's URDF compiler and a free joint (MjSpec), written as MJCF:
    the same robot as the floating URDF, in the same order."""
    from zrp.validation.mujoco_engine import _strip_urdf_geometry

    spec = mujoco.MjSpec.from_string(_strip_urdf_geometry(_path("talos")))
    spec.compiler.fusestatic = False
    spec.worldbody.first_body().add_freejoint()
    spec.compile()
    path = tmp_path / "talos.xml"
    path.write_text(spec.to_xml())
    robot = _quiet(zrp.load, path)
    urdf = _quiet(zrp.load, _path("talos"), floating_base=True)
    m = mujoco.MjModel.from_xml_path(str(path))
    assert robot.floating and (robot.nq, robot.nv) == (m.nq, m.nv) == (39, 38)
    assert robot.joint_names == urdf.joint_names
    np.testing.assert_array_equal(robot.parents, urdf.parents)
    np.testing.assert_allclose(robot.centres, urdf.centres, atol=1e-9)  # MJCF's printed digits
    total = float(m.body_mass.sum())
    assert abs(robot.total_mass() - total) <= 1e-12 * total
    for tip in ("left_sole_link", "gripper_right_fingertip_1_link", "rgbd_optical_frame"):
        _same_arm(robot.chain("base_link", tip), _quiet(zrp.load, path, base_link="base_link",
                                                        tip_link=tip))


# -- arms through Robot.from_arm ----------------------------------------------------------------


@pytest.mark.parametrize("name", ["puma_type", "random_chain", *ROBOTS])
def test_from_arm_chain_is_the_arm(name):
    if name == "puma_type":
        arm = zrp.examples.puma_type()
    elif name == "random_chain":
        arm = zrp.examples.random_chain(9, seed=3, joint_types="RP")
    else:
        arm = _quiet(load_robot, name)
    robot = zrp.Robot.from_arm(arm)
    assert robot.is_serial and robot.n == arm.n
    _same_arm(_quiet(robot.chain, arm.base_link, arm.tip_link), arm, rtol=1e-12)
    _same_arm(_quiet(robot.chain), arm, rtol=1e-12)  # the base link and the one tool frame


def test_chain_ends_may_be_frames():
    robot = zrp.examples.torso()
    arm, chain = chain_from_robot(robot, base="neck", tip="right_hand")
    assert arm.base_link == "neck" and arm.tip_link == "right_hand"
    assert arm.joint_names == ("right_shoulder_pitch", "right_shoulder_roll", "right_elbow")
    np.testing.assert_allclose(arm.origin, [0.0, -0.2, -0.05])  # seen from the neck
    np.testing.assert_allclose(arm.hand_axial, [0.0, 0.0, -1.0])
    with pytest.raises(zrp.ModelError, match="ambiguous tip"):
        robot.chain()
    with pytest.raises(zrp.ModelError, match="no link or frame named 'nose'"):
        robot.chain("nose", "left_hand")


# -- the TOML tree form -------------------------------------------------------------------------


def test_shipped_torso_is_physical_and_reads_back_exactly(tmp_path):
    robot = zrp.examples.torso()
    assert robot.floating and robot.total_mass() == 31.0 and not robot.triangle_violations()
    assert robot.parents.tolist() == [-1, 0, 1, 2, 0, 4, 5]
    _same_robot(zrp.loads(zrp.dumps(robot), source=robot.source), robot)
    zrp.save(robot, tmp_path / "torso.toml")
    _same_robot(zrp.load(tmp_path / "torso.toml").replace(source=robot.source), robot)


def test_readme_tree_block_is_the_shipped_file():
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    (block,) = re.findall(r"```toml title=zrp/examples/torso.toml\n(.*?)```", readme, re.S)
    shipped = {line.split("#")[0].strip() for line in
               zrp.examples.path("torso").read_text().splitlines()}
    for line in block.splitlines():
        assert line.split("#")[0].strip() in shipped, line


@pytest.mark.parametrize("name", TREES)
def test_real_robot_reads_back_exactly(name):
    robot = _quiet(zrp.load, _path(name), floating_base=True)
    _same_robot(zrp.loads(zrp.dumps(robot), source=robot.source), robot)


def test_a_floating_body_without_joints_is_a_robot():
    """A quadrotor's URDF (one link): floating, nq 7, nv 6, Pinocchio's mass; its file too."""
    path = robots_dir() / "hector_description/robots/quadrotor_base.urdf"
    robot = _quiet(zrp.load, path, floating_base=True)
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    assert (robot.n, robot.nq, robot.nv) == (0, model.nq, model.nv) == (0, 7, 6)
    assert abs(robot.total_mass() - pin.computeTotalMass(model)) <= 1e-12 * robot.total_mass()
    _same_robot(zrp.loads(zrp.dumps(robot), source=robot.source), robot)


def test_joints_in_any_order_are_read_depth_first_in_file_order():
    doc = tomllib.loads(zrp.examples.path("torso").read_text())
    joints = doc["joint"]
    for j, jd in enumerate(joints):
        jd.setdefault("parent", joints[j - 1]["name"] if j else "pelvis")
    # right arm first, its elbow before its shoulder, the torso last
    doc["joint"] = [joints[6], joints[4], joints[5], joints[3], joints[1], joints[2], joints[0]]
    robot = zrp.loads(tomli_w.dumps(doc))
    assert robot.joint_names == ("torso_yaw", "right_shoulder_pitch", "right_shoulder_roll",
                                 "right_elbow", "left_shoulder_pitch", "left_shoulder_roll",
                                 "left_elbow")
    assert robot.parents.tolist() == [-1, 0, 1, 2, 0, 4, 5]
    torso = zrp.examples.torso()
    arm = robot.chain("pelvis", "left_hand")
    _same_arm(arm.replace(source=torso.source), torso.chain("pelvis", "left_hand"), rtol=0)


_TORSO = zrp.examples.path("torso").read_text()
BAD_TREES = [
    ("unknown parent", 'parent = "torso_yaw"', 'parent = "hip"',
     r"joint 'left_shoulder_pitch': parent: no joint 'hip'; a parent is a joint's name or the "
     r"base link 'pelvis'"),
    ("cycle", 'name = "torso_yaw"', 'name = "torso_yaw"\nparent = "left_elbow"',
     r"joint 'torso_yaw': parent: the parents form a cycle: 'torso_yaw' -> 'left_elbow' -> "
     r"'left_shoulder_roll' -> 'left_shoulder_pitch' -> 'torso_yaw'"),
    ("its own parent", 'name = "torso_yaw"', 'name = "torso_yaw"\nparent = "torso_yaw"',
     r"joint 'torso_yaw': parent: the parents form a cycle: 'torso_yaw' -> 'torso_yaw'"),
    ("duplicate joint names", 'name = "right_elbow"', 'name = "left_elbow"',
     r"joint 'left_elbow': name: 'left_elbow' is used twice \(joint 4 too\)"),
    ("duplicate link names", 'link = "right_forearm"', 'link = "left_forearm"',
     r"link name 'left_forearm' is used twice"),
    ("duplicate frame names", 'name = "right_hand"', 'name = "left_hand"',
     r"frame 'left_hand': the name is used twice"),
    ("bad frame link", 'link = "left_forearm"\nposition', 'link = "left_paw"\nposition',
     r"frame 'left_hand': link 'left_paw' is not a link of the robot"),
    ("frame not a rotation", "rotation = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]",
     "rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]",
     r"frame 'left_hand': rotation: not a rotation matrix"),
    ("non-unit axis", "axis = [0.0, 0.0, 1.0]", "axis = [0.0, 0.0, 2.0]",
     r"joint 'torso_yaw': axis: must be a unit vector"),
    ("c in a tree file", "centre = [0.0, 0.0, 0.1]", "centre = [0.0, 0.0, 0.1]\nc = [0.0, 0, 0]",
     r"joint 'torso_yaw': c: a tree file .* places each joint by its centre"),
    ("missing centre", "centre = [0.0, 0.0, 0.1]\n", "",
     r"joint 'torso_yaw': centre: missing"),
    ("hand in a tree file", 'name = "torso"', 'name = "torso"\ntip_link = "left_hand"',
     r"tip_link: not a key of a tree file"),
    ("floating not a boolean", "floating = true", 'floating = "yes"',
     r"base: floating: expected true or false, got 'yes'"),
    ("negative base mass", "mass = 8.0", "mass = -8.0",
     r"base link 'pelvis': mass: must be >= 0"),
    ("base link named as a joint", 'link = "pelvis"', 'link = "torso_yaw"',
     r"base: link: 'torso_yaw' is also a joint's name"),
]


def _bad_tree(tmp_path, old: str, new: str) -> Path:
    assert old in _TORSO
    path = tmp_path / "bad_tree.toml"
    path.write_text(_TORSO.replace(old, new, 1))
    return path


@pytest.mark.parametrize("what,old,new,message", BAD_TREES, ids=[b[0] for b in BAD_TREES])
def test_bad_tree_is_one_line_naming_file_joint_and_field(tmp_path, what, old, new, message):
    path = _bad_tree(tmp_path, old, new)
    with pytest.raises(zrp.ModelError, match=message) as info:
        zrp.load(path)
    assert str(info.value).startswith(f"{path}: ") and "\n" not in str(info.value)


@pytest.mark.parametrize("command", ["show", "validate"])
@pytest.mark.parametrize("what,old,new,message", [BAD_TREES[0], BAD_TREES[1], BAD_TREES[3],
                                                   BAD_TREES[6], BAD_TREES[8]],
                         ids=["unknown parent", "cycle", "duplicate", "frame link", "axis"])
def test_bad_tree_in_a_command_is_exit_2_with_that_line(tmp_path, capsys, command, what, old,
                                                        new, message):
    path = _bad_tree(tmp_path, old, new)
    assert main([command, str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and re.search(message, captured.err)
    assert str(path) in captured.err


def test_a_tree_file_in_a_command_is_its_chain(tmp_path, capsys):
    path = zrp.examples.path("torso")
    assert main(["show", str(path)]) == 2
    assert "ambiguous tip" in capsys.readouterr().err
    assert main(["show", f"{path}::pelvis..left_hand"]) == 0
    assert capsys.readouterr().out.startswith("torso: 4 joints (RRRR)")


def test_serial_file_may_name_the_joint_before_as_parent():
    text = zrp.examples.path().read_text()
    same = text.replace('name = "shoulder"\n', 'name = "shoulder"\nparent = "waist"\n', 1)
    assert isinstance(_quiet(zrp.loads, same), zrp.Arm)
    branching = text.replace('name = "elbow"\n', 'name = "elbow"\nparent = "waist"\n', 1)
    assert branching != text
    with pytest.raises(zrp.ModelError, match=r"joint 3 \(elbow\): parent: 'waist' is not the "
                                             r"joint before; a branching file places its joints"):
        _quiet(zrp.loads, branching, source="puma.toml")


# -- random trees round trip --------------------------------------------------------------------

_unit = st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(
    lambda v: np.linalg.norm(v) > 0.1).map(lambda v: np.array(v) / np.linalg.norm(v))
_point = st.lists(st.floats(-2, 2, allow_subnormal=False), min_size=3, max_size=3)


@st.composite
def _trees(draw):
    n = draw(st.integers(1, 7))
    parents: list[int] = []  # depth-first: a joint hangs from the last one or an ancestor of it
    for j in range(n):
        line = [-1]
        k = j - 1
        while k >= 0:
            line.append(k)
            k = parents[k]
        parents.append(draw(st.sampled_from(line)))
    inertia = []
    for _ in range(n + 1):
        x2, y2, z2 = (draw(st.floats(0.01, 1.0)) for _ in range(3))
        q = draw(_unit)
        K = np.array([[0, -q[2], q[1]], [q[2], 0, -q[0]], [-q[1], q[0], 0]])
        R = np.eye(3) + np.sin(1.0) * K + (1 - np.cos(1.0)) * K @ K
        inertia.append(R @ np.diag([y2 + z2, x2 + z2, x2 + y2]) @ R.T)
    inertia = np.array(inertia)
    inertia = 0.5 * (inertia + inertia.transpose(0, 2, 1))
    prismatic = [draw(st.booleans()) for _ in range(n)]
    links = [f"l{j}" for j in range(n)]
    frames = []
    for k in range(draw(st.integers(0, 3))):
        u = draw(_unit)
        K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
        angle = draw(st.floats(-3, 3))
        R = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
        frames.append(zrp.Frame(f"f{k}", draw(st.sampled_from(["root", *links])),
                                draw(_point), R))
    lower = [draw(st.floats(-3, 0)) for _ in range(n)]
    return zrp.Robot(
        parents=parents, axes=[draw(_unit) for _ in range(n)],
        centres=[draw(_point) for _ in range(n)], prismatic=prismatic,
        mass=[draw(st.floats(0, 10)) for _ in range(n)], com=[draw(_point) for _ in range(n)],
        inertia=inertia[1:], distal=[p and draw(st.booleans()) for p in prismatic],
        limits=[[lo, draw(st.sampled_from([np.inf, lo + 1.0]))] for lo in lower],
        damping=[draw(st.floats(0, 1)) for _ in range(n)],
        joint_names=[f"j{j}" for j in range(n)], link_names=links, base_link="root",
        base_mass=draw(st.floats(0, 10)), base_com=draw(_point), base_inertia=inertia[0],
        floating=draw(st.booleans()), frames=tuple(frames),
        units=draw(st.sampled_from([zrp.SI, zrp.Units("in", "lbf")])), name="random",
        source="<string>",
    )


@settings(max_examples=40, derandomize=True, deadline=None)
@given(_trees())
def test_random_trees_read_back_exactly(robot):
    _same_robot(zrp.loads(zrp.dumps(robot)), robot)
