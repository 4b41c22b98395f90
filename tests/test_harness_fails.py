"""The harness can fail: descriptions that really differ are caught, quantity by quantity.

Each test writes two descriptions of the paper's arm, one of them changed, and runs
``zrp validate A B``: every engine of each model is compared with every engine of the other.
The change must show in exactly the quantities it affects, between the two models only (each
model's own three engines still agree), and the run must exit 1 naming them; a change below the
tolerance must pass.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from zrp.converters.mjcf import to_mjcf
from zrp.converters.urdf import to_urdf
from zrp.validation.compare import QUANTITIES, ValidationRun
from zrp.validation.run import arm_difference, validate, worked_example_checks
from zrp.validation.states import state_set
from zrp.validation.zrp_engine import ZrpEngine

import zrp
from zrp.cli import main
from zrp.rotation import rotation_matrix

STATES = 200
# the harness's logic is the same for any engines: these runs use the three core ones (the
# other engines are run through the same paths in test_more_engines.py)
CORE = ["zrp", "pinocchio", "mujoco"]
DYNAMICS = {"inverse_dynamics", "forward_dynamics", "mass_matrix", "bias_forces",
            "inverse_dynamics_derivatives", "forward_dynamics_derivatives"}
KINEMATICS = {"hand_pose", "hand_jacobian"}


@pytest.fixture(autouse=True)
def _no_html(monkeypatch):
    """Skip rendering the HTML report (rendered and checked in test_report.py; for two models
    it would add 5 to 10 s to each of these runs); run.json is still written beside it."""
    import zrp.validation.report

    monkeypatch.setattr(zrp.validation.report, "render_pages", lambda run: {"index.html": ""})


def _validate(tmp_path, capsys, a_name, a_text, b_name, b_text):
    a, b = tmp_path / a_name, tmp_path / b_name
    a.write_text(a_text)
    b.write_text(b_text)
    report = tmp_path / "report"
    code = main(["validate", str(a), str(b), "--states", str(STATES), "--report", str(report),
                 "--no-progress", "--engines", ",".join(CORE)])
    out = capsys.readouterr().out
    return code, out, ValidationRun.from_json((report / "run.json").read_text())


def _failing(run: ValidationRun) -> set[str]:
    return {c.quantity for c in run.failures}


def _cross_model_only(run: ValidationRun) -> bool:
    """Every failure is between the two models, never within one."""
    models = [m.name for m in run.models]
    return all(c.model == f"{models[0]} vs {models[1]}" for c in run.failures)


def _changed(puma, **fields) -> str:
    return zrp.dumps(puma.replace(**fields))


def test_one_mass_changed_by_one_percent(tmp_path, capsys, puma):
    mass = puma.mass.copy()
    mass[1] *= 1.01  # link 3, the upper arm
    code, out, run = _validate(tmp_path, capsys, "a.toml", zrp.dumps(puma),
                               "b.toml", _changed(puma, mass=mass))
    assert code == 1
    assert _failing(run) == DYNAMICS
    assert _cross_model_only(run)
    assert all(c.passed for c in run.comparisons if c.quantity in KINEMATICS)
    # 3 x 3 cross-model pairs for each of the six dynamics quantities
    assert len(run.failures) == 6 * 9
    # one line per disagreeing quantity: its worst pair, the other eight folded
    lines = [x for x in out.splitlines() if x.startswith("disagree: ")]
    assert [x.split(":")[1].strip() for x in lines] == [
        "inverse_dynamics", "forward_dynamics", "mass_matrix", "bias_forces",
        "inverse_dynamics_derivatives", "forward_dynamics_derivatives"]
    pair = r"\w+\[a\.toml\] vs \w+\[b\.toml\]"
    assert all(re.match(rf"disagree: \w+: {pair} \(and 8 more pairs\) on model a\.toml vs "
                        r"b\.toml: max relative error", x) for x in lines), lines
    found = re.search(r"worst state: seed 0, index (\d+): q=\[(.*)\], qd=\[.*\], qdd=\[.*\]",
                      lines[0])
    assert found, lines[0]
    # printed in full: the very state, as state_at draws it again (SI)
    from zrp.validation.states import state_at

    q = [float(x) for x in found.group(2).split(", ")]
    assert q == state_at(puma.to_si(), run.states, 0, int(found.group(1)))["q"]
    assert f"54 of {15 * len(QUANTITIES)} comparisons disagree" in out


def test_worst_state_can_be_rerun(puma):
    mass = puma.mass.copy()
    mass[1] *= 1.01
    changed = puma.replace(mass=mass)
    run = validate([puma, changed.replace(name="changed")], states=STATES, seed=4, engines=CORE,
                   progress=False, worked=False)
    c = next(c for c in run.failures if c.quantity == "inverse_dynamics"
             and c.pair == "zrp[puma-type] vs zrp[changed]")
    # the seed and index give the state back, and the two arms' torques there differ by
    # exactly the recorded relative error
    s = state_set(puma.to_si(), STATES, c.seed)
    assert c.seed == 4
    assert s.q[c.worst_index].tolist() == c.worst_state["q"]
    i = c.worst_index
    args = (s.q[i:i + 1], s.qd[i:i + 1], s.qdd[i:i + 1])
    ta = ZrpEngine(puma).inverse_dynamics(*args)[0]
    tb = ZrpEngine(changed).inverse_dynamics(*args)[0]
    size = max(np.abs(ta).max(), np.abs(tb).max(), c.floor)
    assert np.abs(ta - tb).max() / size == pytest.approx(c.max_rel, rel=1e-12)


def test_inertial_frame_rotated(tmp_path, capsys, puma):
    inertia = puma.inertia.copy()
    R = rotation_matrix(np.radians(30.0), np.array([1.0, 0.0, 0.0]))
    inertia[1] = R @ inertia[1] @ R.T  # link 3's principal axes turned by 30 degrees
    code, out, run = _validate(tmp_path, capsys, "a.toml", zrp.dumps(puma),
                               "b.toml", _changed(puma, inertia=inertia))
    assert code == 1
    assert _failing(run) == DYNAMICS
    assert _cross_model_only(run)
    assert "disagree: mass_matrix:" in out


def test_axis_flipped(tmp_path, capsys, puma):
    axes = puma.axes.copy()
    axes[1] = -axes[1]  # the shoulder turns the other way
    code, out, run = _validate(tmp_path, capsys, "a.toml", zrp.dumps(puma),
                               "b.toml", _changed(puma, axes=axes))
    assert code == 1
    assert KINEMATICS <= _failing(run)
    assert _cross_model_only(run)
    assert re.search(r"^disagree: hand_pose: \w+\[a\.toml\] vs \w+\[b\.toml\] \(and 8 more",
                     out, re.M)


def test_urdf_with_lengths_in_millimetres(tmp_path, capsys, puma):
    # a vendor wrote millimetres where URDF means metres: every length x 1000. (Link 4 made
    # physical: MuJoCo, reading the URDF itself, would refuse the paper's inertia.)
    inertia = puma.inertia.copy()
    inertia[2] = np.diag([1.405, 1.585, 0.2])
    puma = puma.replace(inertia=inertia)
    si = puma.to_si()
    mm = si.replace(c=si.c * 1000, d=si.d * 1000, origin=si.origin * 1000)
    code, out, run = _validate(tmp_path, capsys, "a.toml", zrp.dumps(puma),
                               "b.urdf", to_urdf(mm))
    assert code == 1
    assert KINEMATICS <= _failing(run)
    assert "mass_matrix" in _failing(run)
    # within the millimetre model only the forward-dynamics derivatives may disagree: they
    # depend on qdd, which M's condition number (5e9) leaves with ~8 digits, more than the
    # backward measure absorbs (zrp.validation.compare)
    within = {c.quantity for c in run.failures if c.model == "b.urdf"}
    assert within <= {"forward_dynamics_derivatives"}
    assert all(c.model != "a.toml" for c in run.failures)
    assert re.search(r"^disagree: hand_pose: \w+\[a\.toml\] vs \w+\[b\.urdf\] \(and 8 more",
                     out, re.M)
    # the URDF is read by all three engines directly, and they agree among themselves
    assert {e.name for e in run.engines} >= {"zrp[b.urdf]", "pinocchio[b.urdf]",
                                             "mujoco[b.urdf]"}


def test_difference_below_tolerance_passes(tmp_path, capsys, puma):
    mass = puma.mass.copy()
    mass[1] *= 1 + 1e-13
    code, out, run = _validate(tmp_path, capsys, "a.toml", zrp.dumps(puma),
                               "b.toml", _changed(puma, mass=mass))
    assert code == 0, out
    assert run.passed and len(run.comparisons) == len(QUANTITIES) * 15
    assert f"all {15 * len(QUANTITIES)} comparisons agree within 1e-09" in out


def _physical(puma):
    """The paper's arm with link 4's inertia made physical, so that MuJoCo reading a URDF or
    MJCF of it directly gets the same numbers (its compiler refuses the printed ones)."""
    inertia = puma.inertia.copy()
    inertia[2] = np.diag([1.405, 1.585, 0.2])
    return puma.replace(inertia=inertia)


def test_same_arm_in_three_formats_agrees(tmp_path, capsys, puma):
    arm = _physical(puma)
    files = {"a.toml": zrp.dumps(arm), "b.urdf": to_urdf(arm), "c.xml": to_mjcf(arm)}
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    report = tmp_path / "report"
    code = main(["validate", *(str(tmp_path / n) for n in files), "--states", "100",
                 "--engines", ",".join(CORE),
                 "--report", str(report), "--no-progress"])
    out = capsys.readouterr().out
    assert code == 0, out
    run = ValidationRun.from_json((report / "run.json").read_text())
    assert [m.kind for m in run.models] == ["zrp", "urdf", "mjcf"]
    # 9 engines, every pair, every quantity
    assert len(run.engines) == 9 and len(run.comparisons) == 36 * len(QUANTITIES)
    notes = " ".join(run.models[2].notes)
    assert "c.xml loaded directly by MuJoCo's MJCF compiler" in notes
    readers = {e.name: e.reader for e in run.engines}
    assert readers["mujoco[c.xml]"] == "MuJoCo's MJCF compiler on c.xml"
    assert readers["mujoco[b.urdf]"] == "MuJoCo's URDF importer on b.urdf"
    assert readers["pinocchio[b.urdf]"] == "pinocchio.buildModelFromUrdf on b.urdf"
    assert readers["pinocchio[c.xml]"] == "pinocchio.buildModelFromMJCF on c.xml"
    assert "Pinocchio reads no MJCF" not in " ".join(run.models[2].notes)
    assert len(run.round_trips) == 6 and all(t.passed for t in run.round_trips)


MJCF = """<mujoco model="two-link">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="upper" pos="0 0 0.3" euler="0.2 0 0">
      <joint name="shoulder" type="hinge" axis="0 1 0" ref="0.4" damping="0.5"
             armature="0.01"/>
      <inertial pos="0.2 0 0" mass="2" fullinertia="0.01 0.05 0.05 0.001 0 0"/>
      <body name="fore" pos="0.4 0 0" quat="0.9 0 0.3 0.1">
        <joint name="slide" type="slide" axis="1 0 0"/>
        <joint name="elbow" type="hinge" axis="0 0 1" pos="0.05 0 0"/>
        <inertial pos="0.15 0.01 0" mass="1" diaginertia="0.003 0.02 0.021"/>
        <site name="tcp" pos="0.3 0 0" euler="0 1.5707963267948966 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_mjcf_with_ref_site_and_two_joints_in_one_body(tmp_path, capsys):
    # MJCF features a URDF has not: joint ref (the zero position is qpos0), a site as the hand,
    # two joints in one body (a massless link between them), damping and armature (off)
    path = tmp_path / "two-link.xml"
    path.write_text(MJCF)
    report = tmp_path / "report"
    code = main(["validate", str(path), "--tip-link", "tcp", "--states", "300", "--report",
                 str(report), "--no-progress"])
    out = capsys.readouterr().out
    assert code == 0, out
    run = ValidationRun.from_json((report / "run.json").read_text())
    assert run.models[0].joint_types == "RPR"
    notes = " ".join(run.models[0].notes)
    assert "armature" in notes and "joint damping" in notes


def test_round_trip_comparison_names_the_field(puma):
    mass = puma.mass.copy()
    mass[4] *= 1 + 1e-9
    err, where = arm_difference(puma, puma.replace(mass=mass))
    assert where == "mass" and err == pytest.approx(1e-9 * mass[4] / mass.max(), rel=1e-6)
    assert arm_difference(puma, puma) == (0.0, "every field")
    flipped = puma.replace(prismatic=[True] + [False] * 5)
    assert arm_difference(puma, flipped)[0] == np.inf


def test_worked_example_checks_can_fail():
    # a path where q4 turns by 2 pi and the rest stays put passes; moving q3, stopping q4
    # short of a turn, a torque off its static value or the load on the wrong joints fails
    T = 50
    q = np.zeros((T, 6))
    q[:, 3] = np.linspace(0.0, 2 * np.pi, T)
    qd = np.zeros((T, 6))
    gravity = np.tile([0.0, 600.0, 250.0, 8.0, 7.0, 0.0], (T, 1))
    tau = gravity.copy()

    def failed(q=q, tau=tau, gravity=gravity):
        return [c["name"] for c in worked_example_checks(q, qd, qd, tau, gravity)
                if not c["passed"]]

    assert failed() == []
    moved = q.copy()
    moved[T // 2, 2] = 1e-6
    assert failed(q=moved) == ["q3 stays constant"]
    short = q.copy()
    short[-1, 3] -= 1e-6
    assert failed(q=short) == [
        "q4 makes one full turn, the other joints return to their start"]
    off = tau.copy()
    off[-1, 1] += 1e-3
    assert failed(tau=off) == ["torques at the start and the end are the static ones"]
    wrong = gravity[:, ::-1].copy()
    assert failed(tau=wrong, gravity=wrong) == [
        "actuators 2 and 3 carry most of the gravity load"]
