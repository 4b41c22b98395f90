"""The engine adapters: each one's conventions checked against the engine itself.

Each adapter must give zrp's conventions (SI, tool frame, Jacobian rows (v_h; omega), full
symmetric mass matrix, arm joint order). Checked here without zrp: an adapter's Jacobian
against finite differences of its own hand pose, its mass matrix and bias forces against its
own inverse dynamics, its forward dynamics against its inverse dynamics; and two engines, or one
engine on two spellings of the same model, against each other (Pinocchio's two-entry continuous
joints, MuJoCo's joint ``ref``, a rotated base link, everything that is not rigid-body dynamics
switched off).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pin_direct
import pytest
from zrp.converters.robots import robots_dir
from zrp.validation import mujoco_engine, pinocchio_engine, registry
from zrp.validation.compare import QUANTITIES, QUANTITY_INPUTS
from zrp.validation.engine import Engine
from zrp.validation.mujoco_engine import MujocoEngine
from zrp.validation.pinocchio_engine import PinocchioEngine
from zrp.validation.quantities import DERIVATIVES, TABLE
from zrp.validation.registry import MUJOCO_FD_TOLERANCE
from zrp.validation.zrp_engine import ZrpEngine

from zrp.examples import puma_type

# Central differences with step 1e-6: truncation ~ h^2 = 1e-12, round-off ~ eps / h = 2e-10
# relative to the pose; 1e-7 leaves a margin of hundreds either way.
FD_STEP = 1e-6
FD_TOL = 1e-7
# Inverse dynamics is linear in qdd: differences of O(1) torques, a few roundings.
LINEAR_TOL = 1e-12
# Forward then inverse dynamics: one linear solve with the mass matrix (condition numbers of
# these arms stay below 1e4).
ROUND_TRIP_TOL = 1e-11
# Two engines' double-precision algorithms on the same model, or one engine on two spellings.
AGREE_TOL = 1e-12

STATES = 20

UR5_JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
              "wrist_2_joint", "wrist_3_joint"]


def _robot(name: str) -> Path:
    """A URDF of example-robot-data (installed with the test extra)."""
    files = {"ur5": "ur_description/urdf/ur5_robot.urdf",
             "panda": "panda_description/urdf/panda.urdf",
             "double_pendulum_continuous":
                 "double_pendulum_description/urdf/double_pendulum_continuous.urdf"}
    return robots_dir() / files[name]


@pytest.fixture(scope="module")
def ur5():
    return _robot("ur5")


def _ur5_mjcf(tmp_path_factory) -> Path:
    """The UR5's chain written as MJCF by zrp's converter (read back by each MJCF parser)."""
    import zrp.converters
    path = tmp_path_factory.mktemp("ur5") / "ur5.xml"
    zrp.converters.save_model(zrp.converters.load_model(_robot("ur5"), base_link="base_link",
                                                tip_link="ee_link"), path)
    return path


#: MJCF of the UR5 by zrp: its joints and links keep their names, the tool frame too
MJCF_KW = {"joint_names": UR5_JOINTS, "tip_link": "ee_link"}


def _builders(ur5, mjcf) -> dict:
    """Engine name -> builder: every adapter, on the paper's arm (through zrp's converters),
    on the UR5's URDF and on an MJCF of it, each read by the library's own parser."""
    from zrp.validation.registry import get

    def arm(kind):
        return lambda: get(kind).from_arm(puma_type(), name=kind, model_name="puma-type")

    def urdf(kind):
        return lambda: get(kind).from_file(ur5, joint_names=UR5_JOINTS, tip_link="ee_link",
                                           gravity=(0.0, 0.0, -9.80665), name=kind)

    def xml(kind):
        return lambda: get(kind).from_file(mjcf, name=kind, **MJCF_KW)

    def direct():
        model, _, hand = pin_direct.build(puma_type().to_si())
        return PinocchioEngine(model, hand)

    out = {"zrp": lambda: ZrpEngine(puma_type()), "pinocchio-direct": direct}
    for kind in ENGINES:
        spec = get(kind)
        if kind != "zrp":
            out[f"{kind}-arm"] = arm(kind)
        if spec.reads("urdf"):
            out[f"{kind}-urdf"] = urdf(kind)
        if spec.reads("mjcf"):
            out[f"{kind}-mjcf"] = xml(kind)
    return out


def _engines(ur5) -> dict[str, Engine]:
    return {
        "pinocchio-urdf": pinocchio_engine.from_urdf(ur5, joint_names=UR5_JOINTS,
                                                     tip_link="ee_link"),
        "mujoco-urdf": mujoco_engine.from_file(ur5, joint_names=UR5_JOINTS, tip_link="ee_link",
                                               gravity=(0.0, 0.0, -9.80665)),
    }


ENGINES = [s.name for s in registry.engines()[0]]
ADAPTERS = list(_builders(None, None))


@pytest.fixture(scope="module")
def mjcf(tmp_path_factory):
    return _ur5_mjcf(tmp_path_factory)


@pytest.fixture(scope="module", params=ADAPTERS)
def engine(request, ur5, mjcf):
    return _builders(ur5, mjcf)[request.param]()


def _states(engine, count=STATES, seed=11):
    rng = np.random.default_rng(seed)
    n = engine.n
    return {"q": rng.uniform(-np.pi, np.pi, (count, n)), "qd": rng.standard_normal((count, n)),
            "qdd": rng.standard_normal((count, n)), "tau": 10 * rng.standard_normal((count, n))}


def _rel(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return float(np.abs(a - b).max() / max(np.abs(a).max(), np.abs(b).max(), 1e-300))


def test_is_an_engine(engine):
    assert isinstance(engine, Engine)
    assert engine.n == 6 and engine.version


def test_shapes(engine):
    s = _states(engine, 3)
    n = engine.n
    assert engine.inverse_dynamics(s["q"], s["qd"], s["qdd"]).shape == (3, n)
    assert engine.forward_dynamics(s["q"], s["qd"], s["tau"]).shape == (3, n)
    assert engine.mass_matrix(s["q"]).shape == (3, n, n)
    assert engine.bias_forces(s["q"], s["qd"]).shape == (3, n)
    R, p = engine.hand_pose(s["q"])
    assert R.shape == (3, 3, 3) and p.shape == (3, 3)
    assert engine.hand_jacobian(s["q"]).shape == (3, 6, n)


def test_jacobian_is_the_derivative_of_the_hand_pose(engine):
    s = _states(engine)
    q = s["q"]
    J = engine.hand_jacobian(q)
    R, _ = engine.hand_pose(q)
    # PyBullet reports poses in single precision (6e-8): a larger step, a looser bar
    # (truncation h^2 / 6 = 2e-5, round-off 6e-8 / h = 6e-6)
    single = engine.name.startswith("pybullet")
    h, tol, ortho = (1e-2, 1e-4, 1e-6) if single else (FD_STEP, FD_TOL, 1e-14)
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape),
                               atol=ortho)
    fd = np.empty_like(J)
    for i in range(engine.n):
        step = np.zeros(engine.n)
        step[i] = h
        Rp, pp = engine.hand_pose(q + step)
        Rm, pm = engine.hand_pose(q - step)
        fd[:, :3, i] = (pp - pm) / (2 * h)
        # [omega] = dR/dq R^T
        W = (Rp - Rm) / (2 * h) @ R.transpose(0, 2, 1)
        fd[:, 3:, i] = 0.5 * np.stack([W[:, 2, 1] - W[:, 1, 2], W[:, 0, 2] - W[:, 2, 0],
                                       W[:, 1, 0] - W[:, 0, 1]], axis=1)
    assert _rel(J, fd) < tol


def test_mass_matrix_and_bias_are_inverse_dynamics_terms(engine):
    s = _states(engine)
    q, qd = s["q"], s["qd"]
    zero = np.zeros_like(q)
    M = engine.mass_matrix(q)
    assert np.array_equal(M, M.transpose(0, 2, 1))
    h = engine.bias_forces(q, qd)
    assert _rel(h, engine.inverse_dynamics(q, qd, zero)) < LINEAR_TOL
    g = engine.inverse_dynamics(q, zero, zero)
    for i in range(engine.n):
        e = np.zeros_like(q)
        e[:, i] = 1.0
        # tau(q, 0, e_i) = M e_i + g(q), compared as torques (the column can be small)
        assert _rel(M[:, :, i] + g, engine.inverse_dynamics(q, zero, e)) < LINEAR_TOL


def test_forward_dynamics_inverts_inverse_dynamics(engine):
    s = _states(engine)
    qdd = engine.forward_dynamics(s["q"], s["qd"], s["tau"])
    assert _rel(engine.inverse_dynamics(s["q"], s["qd"], qdd), s["tau"]) < ROUND_TRIP_TOL


def _agree(a: Engine, b: Engine, states: dict, tol: float = AGREE_TOL) -> None:
    for q in QUANTITIES:
        args = [states[k] for k in QUANTITY_INPUTS[q]]
        va, vb = getattr(a, q)(*args), getattr(b, q)(*args)
        va, vb = TABLE[q].flatten(va), TABLE[q].flatten(vb)
        # MuJoCo's derivatives are finite differences: held to the registry's tolerance
        fd = any(isinstance(e, MujocoEngine) for e in (a, b)) and q in DERIVATIVES
        assert _rel(va, vb) < (MUJOCO_FD_TOLERANCE if fd else tol), q


def test_ur5_urdf_pinocchio_and_mujoco_agree(ur5):
    e = _engines(ur5)
    _agree(e["pinocchio-urdf"], e["mujoco-urdf"], _states(e["mujoco-urdf"], 200))


def test_continuous_joints_are_angles():
    # Pinocchio keeps a URDF continuous joint as (cos q, sin q); MuJoCo as q
    path = _robot("double_pendulum_continuous")
    pin_e = pinocchio_engine.from_urdf(path, joint_names=["joint1", "joint2"], tip_link="link2")
    assert pin_e.pin_model.nq == 4 and pin_e.n == 2
    mj_e = mujoco_engine.from_file(path, joint_names=["joint1", "joint2"], tip_link="link2",
                                   gravity=(0.0, 0.0, -9.80665))
    # the file has joint damping: a note, and no damping in the comparison
    assert any("joint damping" in n for n in mj_e.notes)
    _agree(pin_e, mj_e, _states(pin_e, 200))


def test_locked_branch_joints(tmp_path):
    # the Panda's fingers (one a mimic joint) are locked by both engines, each its own way
    path = _robot("panda")
    joints = [f"panda_joint{k}" for k in range(1, 8)]
    pin_e = pinocchio_engine.from_urdf(path, joint_names=joints, tip_link="panda_hand_tcp")
    mj_e = mujoco_engine.from_file(path, joint_names=joints, tip_link="panda_hand_tcp",
                                   gravity=(0.0, 0.0, -9.80665))
    assert any("panda_finger_joint1" in n for n in pin_e.notes)
    assert any("panda_finger_joint2" in n for n in mj_e.notes)
    _agree(pin_e, mj_e, _states(pin_e, 200))


ROTATED_BASE = """<robot name="r">
  <link name="world"/>
  <joint name="mount" type="fixed">
    <parent link="world"/><child link="base"/>
    <origin xyz="0.3 -0.2 0.5" rpy="0.4 -0.7 1.1"/>
  </joint>
  <link name="base"><inertial><mass value="2"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="l1"><inertial><origin xyz="0.1 0 0.05" rpy="0.3 0.2 0.1"/><mass value="1.5"/>
    <inertia ixx="0.02" iyy="0.03" izz="0.025" ixy="0.001" ixz="0" iyz="0.002"/></inertial>
  </link>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.2 0 0.05" rpy="0 0.5 0"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-0.2" upper="0.2" effort="1" velocity="1"/></joint>
  <link name="l2"><inertial><origin xyz="0 0.05 0"/><mass value="0.7"/>
    <inertia ixx="0.004" iyy="0.005" izz="0.006" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tool" type="fixed"><parent link="l2"/><child link="tip"/>
    <origin xyz="0 0.1 0" rpy="0 0 1.5707963267948966"/></joint>
  <link name="tip"/>
</robot>
"""


def test_rotated_base_link(tmp_path):
    # engines put their world at the URDF root; with base_link the results are in the base
    # link's axes: at q = 0 the tip sits at (0.2, 0.1, 0.15) rotated by 0.5 about y, in base axes
    path = tmp_path / "rotated.urdf"
    path.write_text(ROTATED_BASE)
    g = np.array([0.0, -9.80665, 0.0])  # base axes
    kw = {"joint_names": ["j1", "j2"], "tip_link": "tip", "gravity": g}
    pin_e = pinocchio_engine.from_urdf(path, base_link="base", **kw)
    mj_e = mujoco_engine.from_file(path, base_link="base", **kw)
    for e in (pin_e, mj_e):
        R, p = e.hand_pose(np.zeros((1, 2)))
        np.testing.assert_allclose(p[0], [0.2, 0.1, 0.15], atol=1e-15)
        c, s = np.cos(0.5), np.sin(0.5)
        Ry = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
        np.testing.assert_allclose(R[0], Ry @ np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]]),
                                   atol=1e-15)
        # joint 1 turns about the base's z: the first Jacobian column's angular part
        np.testing.assert_allclose(e.hand_jacobian(np.zeros((1, 2)))[0, 3:, 0], [0, 0, 1],
                                   atol=1e-15)
    _agree(pin_e, mj_e, _states(pin_e, 100) | {"q": np.random.default_rng(2).uniform(
        -0.2, 0.2, (100, 2))})


DAMPED = """<mujoco>
  <compiler angle="radian" inertiafromgeom="false"/>
  <option gravity="0 0 -9.81" density="1.2" viscosity="0.001"/>
  <worldbody>
    <body name="a" pos="0 0 0.1">
      <joint name="j1" type="hinge" axis="0 0 1" {extra1}/>
      <inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.02 0.025"/>
      <body name="b" pos="0.3 0 0">
        <joint name="j2" type="hinge" axis="0 1 0" {extra2}/>
        <inertial pos="0.1 0 0.02" mass="0.5" fullinertia="0.004 0.005 0.006 0.0001 0 0"/>
        <body name="tip" pos="0.2 0 0"/>
      </body>
    </body>
  </worldbody>
  {actuators}
</mujoco>
"""


def _mjcf(tmp_path, name, **kw):
    text = DAMPED.format(**{"extra1": "", "extra2": "", "actuators": "", **kw})
    path = tmp_path / name
    path.write_text(text)
    return mujoco_engine.from_file(path, joint_names=["j1", "j2"], tip_link="tip")


def test_mujoco_ref_is_the_zero_position(tmp_path):
    # a joint's ref is the qpos at which the body is as written: the same arm either way
    plain = _mjcf(tmp_path, "plain.xml")
    ref = _mjcf(tmp_path, "ref.xml", extra1='ref="0.7"', extra2='ref="-1.2"')
    _agree(plain, ref, _states(plain, 100))


def test_mujoco_non_rigid_body_forces_are_switched_off(tmp_path):
    plain = _mjcf(tmp_path, "plain.xml")
    assert [n for n in plain.notes if "set to zero" in n] == [
        "mujoco: the model has fluid forces (density 1.2, viscosity 0.001); set to zero for "
        "the comparison"]
    busy = _mjcf(tmp_path, "busy.xml",
                 extra1='damping="0.3" armature="0.05" frictionloss="0.2" stiffness="4" '
                        'range="-0.1 0.1" limited="true"',
                 extra2='damping="0.1"',
                 actuators='<actuator><position joint="j1" kp="50"/></actuator>')
    notes = " ".join(busy.notes)
    for what in ("armature", "joint damping", "friction loss", "joint stiffness"):
        assert what in notes
    _agree(plain, busy, _states(plain, 100))


def test_mujoco_warnings_are_kept_not_printed_or_logged(tmp_path, monkeypatch, capfd):
    """A massless last link makes MuJoCo's mass matrix singular, and MuJoCo warns; the engine
    keeps the warning (zrp.validation.run reports it with the model's notes) instead of printing
    it and appending it to MUJOCO_LOG.TXT in the working directory."""
    arm = puma_type().to_si()
    mass, inertia = arm.mass.copy(), arm.inertia.copy()
    mass[-1], inertia[-1] = 0.0, 0.0
    arm = arm.replace(mass=mass, inertia=inertia)
    monkeypatch.chdir(tmp_path)
    engine = mujoco_engine.from_arm(arm)
    q = np.zeros((2, arm.n))
    engine.forward_dynamics(q, q, q)
    assert any("singular" in w for w in engine.warnings)
    assert list(tmp_path.iterdir()) == []
    assert "WARNING" not in capfd.readouterr().out
