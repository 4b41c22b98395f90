"""``zrp convert`` of whole robots, checked by the engines each reading the files themselves.

A URDF converted to MJCF: MuJoCo's own compile of the output has the dynamics Pinocchio has of
the input (its free flyer mapped as tests/tree_engines.py maps it); an MJCF written by MuJoCo
converted to URDF: Pinocchio's dynamics of the output are MuJoCo's of the input. Round trips
URDF -> MJCF -> URDF keep every link, joint and frame name, and the shapes with their meshes.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import tree_engines as te
from test_trees_real import FILES, pinocchio_order, states, to_pinocchio
from zrp.converters.cli import convert
from zrp.converters.mjcf import MUJOCO_MESHES
from zrp.converters.robots import robots_dir

import zrp
from zrp.cli import main
from zrp.robot import Geom

#: the engines compute the same rigid-body dynamics from files written losslessly
RTOL = 1e-10


def rel(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    return float(np.abs(a - b).max() / max(np.abs(a).max(), np.abs(b).max(), 1e-300))


def quiet_convert(src, dst, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return convert(Path(src), Path(dst), **kw)


def rigid_body_only(m: mujoco.MjModel) -> mujoco.MjModel:
    """The comparison's switches, not the file's: no constraints, no passive terms (Pinocchio
    has none of them)."""
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    m.dof_armature[:] = m.dof_damping[:] = m.dof_frictionloss[:] = 0.0
    return m


def mujoco_terms(m, q, v, a):
    """MuJoCo's inverse dynamics and mass matrix at one state (its coordinates: zrp's)."""
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.qacc[:] = q, v, a
    mujoco.mj_inverse(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return d.qfrc_inverse.copy(), M


def pinocchio_terms(model, robot, q, v, a):
    """Pinocchio's inverse dynamics and mass matrix (free flyer) in zrp's coordinates."""
    data = model.createData()
    order = pinocchio_order(model, robot)
    vidx = np.r_[0:6, [iv for _, iv, _ in order]]
    qp, vp, ap = to_pinocchio(model, order, robot, q, v, a)
    tau = te.force_from_pinocchio(robot, q, pin.rnea(model, data, qp, vp, ap)[vidx])
    H = pin.crba(model, data, qp)
    H = (np.triu(H) + np.triu(H, 1).T)[np.ix_(vidx, vidx)]
    return tau, te.matrix_from_pinocchio(robot, q, H)


def mujoco_order(m, robot) -> np.ndarray:
    """MuJoCo's dof index of each of zrp's v entries (free joint first), by joint name."""
    dofs = [m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]
            for n in robot.joint_names]
    return np.r_[0:6, dofs]


def engines_difference(m, urdf, robot, seed: int) -> float:
    """The largest relative difference of MuJoCo's (model ``m``) and Pinocchio's (reading
    ``urdf``, free flyer, ``m``'s gravity) inverse dynamics and mass matrices, at random
    states of ``robot`` mapped to each engine by joint name."""
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    model.gravity = pin.Motion(np.asarray(m.opt.gravity, float), np.zeros(3))
    idx = mujoco_order(m, robot)
    qidx = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]
            for n in robot.joint_names]
    worst = 0.0
    for q, v, a in zip(*states(robot, 3, seed=seed), strict=True):
        qm, vm, am = m.qpos0.copy(), np.zeros(m.nv), np.zeros(m.nv)
        qm[:7], qm[qidx], vm[idx], am[idx] = q[:7], q[7:], v, a
        tau_m, M_m = mujoco_terms(m, qm, vm, am)
        tau_p, M_p = pinocchio_terms(model, robot, q, v, a)
        worst = max(worst, rel(tau_m[idx], tau_p), rel(M_m[np.ix_(idx, idx)], M_p))
    return worst


def urdf_names(path) -> tuple[set[str], set[str]]:
    root = ET.parse(path).getroot()
    return ({e.get("name") for e in root.findall("link")},
            {e.get("name") for e in root.findall("joint")})


def test_talos_urdf_to_mjcf_mujoco_equals_pinocchio(tmp_path):
    src = robots_dir() / FILES["talos"]
    out = tmp_path / "talos.xml"
    robot, notes = quiet_convert(src, out, floating_base=True)
    assert isinstance(robot, zrp.Robot) and robot.floating and robot.nv == 38
    m = mujoco.MjModel.from_xml_path(str(out))  # MuJoCo's own compile of what was written
    bodies = {m.body(i).name for i in range(m.nbody)}
    sites = {m.site(i).name for i in range(m.nsite)}
    links, _ = urdf_names(src)
    assert links <= bodies | sites, links - bodies - sites
    assert m.ngeom == len(robot.geometry) and m.nmesh > 0
    assert np.array_equal(m.opt.gravity, [0.0, 0.0, -9.80665])
    rigid_body_only(m)
    assert np.array_equal(mujoco_order(m, robot), np.arange(m.nv))  # the robot's order
    worst = engines_difference(m, src, robot, seed=2)
    assert worst <= RTOL, worst


def mujoco_written_humanoid(tmp_path) -> Path:
    """talos as MJCF written by MuJoCo itself (its URDF importer, a free joint added, saved
    with ``MjSpec.to_xml``), the shapes left out (MuJoCo cannot open ``package://``)."""
    from zrp.validation.mujoco_engine import _strip_urdf_geometry

    spec = mujoco.MjSpec.from_string(_strip_urdf_geometry(str(robots_dir() / FILES["talos"])))
    spec.worldbody.first_body().add_freejoint(name="root")
    path = tmp_path / "talos_mujoco.xml"
    path.write_text(spec.to_xml())
    return path


def test_mujoco_written_mjcf_to_urdf_pinocchio_equals_mujoco(tmp_path):
    src = mujoco_written_humanoid(tmp_path)
    out = tmp_path / "talos.urdf"
    robot, notes = quiet_convert(src, out)
    assert robot.floating and any("floating base" in n for n in notes)
    m = rigid_body_only(mujoco.MjModel.from_xml_path(str(src)))
    worst = engines_difference(m, out, robot, seed=3)
    assert worst <= RTOL, worst


def shape_counts(robot) -> dict:
    out: dict = {}
    for g in robot.geometry:
        out[(g.link, g.role, g.kind)] = out.get((g.link, g.role, g.kind), 0) + 1
    return out


@pytest.mark.parametrize("name", ["talos", "solo12", "go2", "g1"])
def test_round_trip_urdf_mjcf_urdf_keeps_names_shapes_and_meshes(tmp_path, name):
    src = robots_dir() / FILES[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = zrp.load(src, floating_base=True)
    (tmp_path / "mjcf").mkdir()
    xml, urdf = tmp_path / "mjcf" / f"{name}.xml", tmp_path / f"{name}.urdf"
    quiet_convert(src, xml, floating_base=True)
    back, notes = quiet_convert(xml, urdf)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        again = zrp.load(urdf, floating_base=True)
    links, joints = urdf_names(src)
    links2, joints2 = urdf_names(urdf)
    assert links <= links2
    moving = {e.get("name") for e in ET.parse(src).getroot().findall("joint")
              if e.get("type") != "fixed"}
    assert moving <= joints2 and moving == set(again.joint_names)
    assert again.joint_names == robot.joint_names and again.link_names == robot.link_names
    assert {f.name for f in again.frames} | set(again.links) == \
        {f.name for f in robot.frames} | set(robot.links)
    kept = [g for g in robot.geometry
            if g.kind != "mesh" or Path(g.mesh).suffix.lower() in MUJOCO_MESHES]
    assert shape_counts(again) == shape_counts(robot.replace(geometry=tuple(kept)))
    if len(kept) < len(robot.geometry):  # go2's COLLADA visuals: MuJoCo reads none
        assert name == "go2"
    for path in (xml, urdf):  # every mesh named is found from the file's folder
        for el in ET.parse(path).getroot().iter("mesh"):
            file = el.get("file") or el.get("filename")
            if file:
                assert (path.parent / file).is_file(), file
    q, v, a = (x[0] for x in states(robot, 1, seed=4))
    assert rel(zrp.inverse_dynamics(again, q, v, a), zrp.inverse_dynamics(robot, q, v, a)) \
        <= RTOL
    for g, h in zip(again.geometry, kept, strict=True):
        assert g.link == h.link and g.kind == h.kind and g.mesh == h.mesh
        assert np.allclose(g.position, h.position, atol=1e-12)
        assert np.allclose(g.rotation, h.rotation, atol=1e-12)
        assert np.allclose(g.size, h.size, rtol=1e-14)


def test_command_line_whole_robot_and_bad_input(tmp_path, capsys):
    src = robots_dir() / FILES["solo12"]
    out = tmp_path / "solo12.xml"
    assert main(["convert", str(src), str(out), "--floating-base"]) == 0
    line = capsys.readouterr().out
    assert line.count("\n") == 1 and "whole robot (floating base" in line
    assert out.is_file()
    bad = tmp_path / "bad.xml"
    code = main(["convert", str(src), str(bad), "--floating-base", "--tip-link", "FL_FOOT"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "--floating-base" in err
    assert not bad.exists()
    # a chain asked for is a chain, as before
    code = main(["convert", f"{src}::base_link..", str(bad)])
    err = capsys.readouterr().err
    assert code == 2 and "ambiguous tip" in err and not bad.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["solo12.xml"]


def test_shapes_are_checked_by_the_model():
    robot = zrp.Robot.from_arm(zrp.examples.puma_type())
    box = Geom(robot.base_link, "box", [0.1, 0.2, 0.3])
    assert len(robot.replace(geometry=(box,)).geometry) == 1
    with pytest.raises(zrp.ModelError, match="link 'nowhere' is not a link"):
        robot.replace(geometry=(Geom("nowhere", "box", [0.1, 0.2, 0.3]),))
    with pytest.raises(zrp.ModelError, match="a sphere needs 1 positive sizes"):
        robot.replace(geometry=(Geom(robot.base_link, "sphere", [0.0]),))
    with pytest.raises(zrp.ModelError, match="a mesh file"):
        robot.replace(geometry=(Geom(robot.base_link, "mesh"),))
    mm = zrp.Units("mm", "N")
    scaled = robot.replace(geometry=(box,)).to_units(mm)
    factor = robot.units.length_to_si / mm.length_to_si
    assert np.allclose(scaled.geometry[0].size, factor * np.array([0.1, 0.2, 0.3]))


def test_mimic_joints_become_joint_equalities_and_back(tmp_path):
    """panda's second finger mimics the first: an MJCF joint equality, a URDF <mimic> again."""
    src = robots_dir() / "panda_description/urdf/panda.urdf"
    robot, _ = quiet_convert(src, tmp_path / "panda.xml")
    assert [(m.joint, m.leader) for m in robot.mimics] == [("panda_finger_joint2",
                                                            "panda_finger_joint1")]
    m = mujoco.MjModel.from_xml_path(str(tmp_path / "panda.xml"))
    assert m.neq == 1 and int(m.eq_type[0]) == int(mujoco.mjtEq.mjEQ_JOINT)
    back, _ = quiet_convert(tmp_path / "panda.xml", tmp_path / "panda.urdf")
    assert back.mimics == robot.mimics
    mimic = ET.parse(tmp_path / "panda.urdf").getroot().find("joint[@name='panda_finger_joint2']"
                                                             "/mimic")
    assert mimic.get("joint") == "panda_finger_joint1"


def test_fixed_frames_stay_bodies_so_a_serial_arm_converts_whole_both_ways(tmp_path):
    """UR10's fixed links (base, ee_link, tool0) are MJCF bodies without joints, so the MJCF
    is a tree again and converts back whole, every frame kept; its COLLADA visuals, which
    MuJoCo cannot read, are said to be left out."""
    src = robots_dir() / "ur_description/urdf/ur10_robot.urdf"
    robot, notes = quiet_convert(src, tmp_path / "ur10.xml")
    assert any("MuJoCo cannot read" in n for n in notes)
    back, _ = quiet_convert(tmp_path / "ur10.xml", tmp_path / "ur10.urdf")
    assert isinstance(back, zrp.Robot)
    assert {f.name for f in back.frames} - {"world"} == {f.name for f in robot.frames}
    links, _ = urdf_names(src)
    assert links <= urdf_names(tmp_path / "ur10.urdf")[0]


HUMANOID = """<mujoco model="little">
  <option gravity="0 0 -9.81"/>
  <compiler angle="radian"/>
  <worldbody>
    <body name="pelvis" pos="0 0 1">
      <freejoint/>
      <geom type="box" size="0.1 0.15 0.05" rgba="0.2 0.3 0.4 1"/>
      <site name="imu" pos="0 0 0.05"/>
      <body name="thigh" pos="0 0.1 -0.05" euler="0.1 0 0">
        <joint name="hip" axis="0 1 0" pos="0 0 0.02" range="-1 1" damping="0.5" armature="0.01"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.05"/>
        <body name="shin" pos="0 0 -0.4">
          <joint name="knee" axis="0 1 0"/>
          <geom type="cylinder" size="0.04 0.2" pos="0 0 -0.2" contype="0" conaffinity="0"/>
          <body name="foot" pos="0 0 -0.4"><geom type="sphere" size="0.05"/></body>
        </body>
      </body>
      <body name="arm" pos="0 -0.2 0.1">
        <joint name="shoulder" axis="1 0 0"/>
        <joint name="elbow_twist" axis="0 0 1"/>
        <geom type="capsule" size="0.03 0.15" pos="0 0 -0.15"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_small_humanoid_mjcf_to_urdf_shapes_and_dynamics(tmp_path):
    """An MJCF humanoid written here (a joint off its body's origin, a body with two joints,
    capsules from ``fromto``, a site): Pinocchio's dynamics of the URDF are MuJoCo's of the
    MJCF, and every shape arrives on its link."""
    src = tmp_path / "little.xml"
    src.write_text(HUMANOID)
    out = tmp_path / "little.urdf"
    robot, notes = quiet_convert(src, out)
    assert robot.floating and robot.joint_names == ("hip", "knee", "shoulder", "elbow_twist")
    assert any("capsule" in n for n in notes) and any("off its joint's axis" in n for n in notes)
    m = rigid_body_only(mujoco.MjModel.from_xml_path(str(src)))
    worst = engines_difference(m, out, robot, seed=5)
    assert worst <= RTOL, worst
    again = zrp.load(out, floating_base=True)
    assert [(g.link, g.role) for g in again.geometry] == [(g.link, g.role) for g in robot.geometry]
    assert [g.kind for g in robot.geometry] == ["box", "capsule", "cylinder", "sphere", "capsule"]
    assert {f.name for f in again.frames} >= {"imu", "foot"}
    xml = tmp_path / "little_again.xml"
    _, notes = quiet_convert(out, xml, floating_base=True)
    assert not any("placeholder" in n for n in notes)  # the two-joint body is one again
    m2 = mujoco.MjModel.from_xml_path(str(xml))
    assert m2.ngeom == m.ngeom and m2.dof_damping[6] == 0.5 and m2.dof_armature[6] == 0.01
    assert m2.nbody == m.nbody + 1  # the site is a body without joints
    rigid_body_only(m2)
    q, v, a = (x[0] for x in states(robot, 1, seed=6))
    for x, y in zip(mujoco_terms(m, q, v, a), mujoco_terms(m2, q, v, a), strict=True):
        assert rel(x, y) <= RTOL


@pytest.mark.parametrize("edit, why", [
    (lambda t: t.replace('name="imu"', 'name="imu2"'), "other frames"),
    (lambda t: t.replace('mass="', 'mass="1', 1), "other dynamics"),
    (lambda t: t.replace('size="0.1 ', 'size="0.2 ', 1), "elsewhere or of another size"),
])
def test_a_writer_that_loses_something_writes_nothing(tmp_path, capsys, monkeypatch, edit, why):
    import zrp.converters.mjcf as mjcf

    writer = mjcf.robot_to_mjcf
    monkeypatch.setattr(mjcf, "robot_to_mjcf", lambda robot, **kw: edit(writer(robot, **kw)))
    src = tmp_path / "little.xml"
    src.write_text(HUMANOID)
    out = tmp_path / "out.xml"
    assert main(["convert", str(src), str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "not written" in err and why in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["little.xml"]
