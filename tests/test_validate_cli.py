"""``zrp validate`` end to end: the default run, a vendor URDF, bad input."""

from __future__ import annotations

import itertools
import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from zrp.converters.robots import robot_path, robots_dir
from zrp.validation.compare import QUANTITIES, ValidationRun
from zrp.validation.quantities import DERIVATIVES
from zrp.validation.registry import engines, get

from zrp.cli import main

#: every engine installed here (CI installs them all); a run without --engines uses them all
INSTALLED = [s.name for s in engines()[0]]


def pairs(q: str, kinds=INSTALLED) -> int:
    """Engine pairs of a run of these engines compared on ``q``: those that both compute it."""
    return sum(q in get(a).quantities and q in get(b).quantities
               for a, b in itertools.combinations(kinds, 2))


def comparisons(kinds=INSTALLED) -> int:
    """Comparisons of a run of these engines: every pair on every quantity both compute."""
    return sum(pairs(q, kinds) for q in QUANTITIES)


def test_default_run_agrees(tmp_path, capsys):
    """The default run: the paper's arm, 10,000 states (its time: benchmarks/bench_validate.py)."""
    report = tmp_path / "report"
    code = main(["validate", "--report", str(report), "--no-progress"])
    captured = capsys.readouterr()
    out = captured.out.splitlines()
    assert code == 0, captured.out
    # the digest: one line per quantity, the engine pairs folded as they agree
    for q in QUANTITIES:
        line = next(x for x in out if x.startswith(q))
        assert re.fullmatch(rf"{q} +agree +{pairs(q)} pairs, max \d\.\d\de-\d+", line), line
    # then the engines compared (the derivatives by those that compute them, the paper's
    # method on the quantities of eq 39), the round trips, the report and the verdict
    deriv = [k for k in INSTALLED if "forward_dynamics_derivatives" in get(k).quantities]
    assert deriv[:3] == ["zrp", "pinocchio", "mujoco"]
    rigid = [k for k in INSTALLED if k != "zrp-paper"]
    assert len(out) == 2 + len(QUANTITIES) + 6, captured.out
    assert out[-6:-3] == [
        "compared on inverse_dynamics, hand_pose, hand_jacobian: "
        + ", ".join(f"{k}[puma-type]" for k in rigid),
        "compared on forward_dynamics, mass_matrix, bias_forces: "
        + ", ".join(f"{k}[puma-type]" for k in [*rigid, "zrp-paper"]),
        "compared on inverse_dynamics_derivatives, forward_dynamics_derivatives: "
        + ", ".join(f"{k}[puma-type]" for k in deriv)]
    # (the looser tolerances named: PyBullet's single precision, MuJoCo's finite differences)
    looser = ("; pairs with pybullet: 1e-08, 1e-06 on hand_pose" if "pybullet" in INSTALLED
              else "") + ("; pairs with mujoco: 0.001 on inverse_dynamics_derivatives, "
                          "forward_dynamics_derivatives")
    assert out[-1].startswith(f"all {comparisons()} comparisons agree within 1e-09{looser} ("), \
        out[-1]
    # notes and the model check's findings on stderr, not in the digest
    assert "warning: puma-type: link 4 (joint 3 'elbow'): principal moments" in captured.err
    assert "note: puma-type:" in captured.err and "note:" not in captured.out
    assert (report / "index.html").is_file()
    run = ValidationRun.from_json((report / "run.json").read_text())
    assert run.passed and run.states == 10_000 and run.seed == 0
    assert [e.name for e in run.engines] == [f"{k}[puma-type]" for k in INSTALLED]
    assert [t.name for t in run.round_trips] == [
        "puma-type: ZRP -> URDF -> ZRP", "puma-type: ZRP -> MJCF -> ZRP"]
    assert all(t.passed for t in run.round_trips)
    checks = run.worked_example["checks"]
    assert len(checks) == 4 and all(c["passed"] for c in checks)
    assert {t.engine for t in run.throughput} == {e.name for e in run.engines}


def test_vendor_urdf_loaded_directly_by_every_engine(tmp_path, capsys):
    # example-robot-data's own file, its chain given with the model (the file alone has three
    # leaves; the built-in robot table is for --robot only, so the bare path is ambiguous)
    ur5 = robot_path("ur5")
    report = tmp_path / "report"
    assert main(["validate", str(ur5), "--report", str(report), "--no-progress"]) == 2
    assert "ambiguous tip" in capsys.readouterr().err
    code = main(["validate", f"{ur5}::base_link..tool0", "--states", "1000", "--report",
                 str(report), "--no-progress"])
    out = capsys.readouterr().out
    assert code == 0, out
    run = ValidationRun.from_json((report / "run.json").read_text())
    assert [m.kind for m in run.models] == ["urdf"]
    assert [e.name for e in run.engines] == [f"{k}[ur5_robot.urdf]" for k in INSTALLED]
    notes = " ".join(run.models[0].notes)
    assert "loaded directly by pinocchio.buildModelFromUrdf" in notes
    assert "loaded directly by MuJoCo's URDF importer" in notes
    assert "imported by zrp.converters.from_urdf: chain from 'base_link' to 'tool0'" in notes
    assert len(run.comparisons) == comparisons() and run.passed
    # the UR5's wrist inertias are far too large for its links
    assert any("radius of gyration" in w for w in run.models[0].warnings)
    assert run.worked_example is None


def test_robot_by_name_with_locked_fingers(tmp_path, capsys):
    report = tmp_path / "report"
    code = main(["validate", "--robot", "panda", "--states", "500", "--report", str(report),
                 "--no-progress"])
    out = capsys.readouterr().out
    assert code == 0, out
    run = ValidationRun.from_json((report / "run.json").read_text())
    assert run.models[0].n == 7 and run.passed
    assert run.command.startswith("zrp validate --robot panda --states 500")
    notes = " ".join(run.models[0].notes)
    assert "locked at zero with buildReducedModel: panda_finger_joint1, panda_finger_joint2" \
        in notes
    assert "removed (locked at zero): panda_finger_joint1, panda_finger_joint2" in notes
    # the Panda's URDF has joint damping, which the comparison switches off
    assert "joint damping" in notes


@pytest.mark.parametrize("case", ["missing", "malformed-urdf", "malformed-toml", "suffix",
                                  "states", "seed", "tolerance", "robot", "links", "report",
                                  "fraction", "json", "junit"])
def test_bad_input_exits_2_with_one_line_and_no_report(tmp_path, capsys, case):
    report = tmp_path / "report"
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    toml = tmp_path / "bad.toml"
    toml.write_text("name = 'x'\n[[joint]]\ntype = 'Q'\n")
    (tmp_path / "arm.step").write_text("")
    args = {
        "missing": [str(tmp_path / "nowhere.urdf")],
        "malformed-urdf": [str(bad)],
        "malformed-toml": [str(toml)],
        "suffix": [str(tmp_path / "arm.step")],
        "states": ["--states", "0"],
        "seed": ["--seed=-1"],
        "tolerance": ["--tolerance=-1e-9"],
        "robot": ["--robot", "r2d2"],
        "links": ["--tip-link", "hand"],
        "report": [],
        "fraction": ["--states", "1.5e0"],
        "json": ["--json", str(tmp_path / "nowhere" / "s.json")],
        "junit": ["--junit", str(tmp_path)],
    }[case]
    if case == "report":
        report = tmp_path / "report.html"
        report.write_text("")
    try:
        code = main(["validate", *args, "--report", str(report), "--no-progress"])
    except SystemExit as exc:  # a usage error, from the argument parser
        code = exc.code
    captured = capsys.readouterr()
    assert code == 2
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("zrp validate: error: ")
    expected = {"missing": "nowhere.urdf: no such file", "malformed-urdf": "bad.urdf",
                "malformed-toml": "bad.toml", "suffix": "'.step'",
                "states": "--states must be at least 1, got 0",
                "seed": "--seed must be a non-negative integer, got -1",
                "tolerance": "--tolerance must be a finite number >= 0",
                "robot": "unknown robot 'r2d2'; valid: ur3, ur5",
                "links": "--base-link and --tip-link apply to model files only",
                "report": "report.html: exists and is not a directory",
                "fraction": "argument --states: not a whole number: '1.5e0'",
                "json": "--json", "junit": "is a directory"}[case]
    assert expected in lines[0]
    assert not report.exists() or report.read_text() == ""


def test_run_json_is_plain_json(tmp_path, capsys):
    report = tmp_path / "r"
    assert main(["validate", "--states", "20", "--seed", "3", "--report", str(report),
                 "--no-progress"]) == 0
    capsys.readouterr()
    d = json.loads((report / "run.json").read_text())
    assert d["command"] == "zrp validate --states 20 --seed 3 --tolerance 1e-09"
    assert d["seed"] == 3 and d["states"] == 20 and d["passed"] is True
    h = d["comparisons"][0]["histogram"]
    assert sum(h["counts"]) + h["zeros"] + h["nonfinite"] == 20


#: two links, the first massless; a fixed flange as the tip
MASSLESS = (Path(__file__).parent / "data" / "massless_link.urdf").read_text()


def test_massless_moving_link_is_compiled_by_mujoco_with_a_placeholder(tmp_path, capsys):
    # MuJoCo's compiler refuses a massless moving body: a placeholder is compiled and the
    # exact (zero) mass properties set in the compiled model, so all three engines compare
    path = tmp_path / "massless.urdf"
    path.write_text(MASSLESS)
    report = tmp_path / "report"
    code = main(["validate", str(path), "--states", "100", "--report", str(report),
                 "--no-progress"])
    captured = capsys.readouterr()
    out, err = captured.out, captured.err
    assert code == 0, out
    assert ("note: massless.urdf: mujoco[massless.urdf]: massless.urdf loaded directly by "
            "MuJoCo's URDF importer (visual and collision elements dropped, fusestatic off); "
            "MuJoCo refuses massless.urdf as it is (Error: mass and inertia of moving bodies "
            "must be larger than mjMINVAL") in err
    assert "l1: mass properties the compiler refuses for a moving body (massless" in err
    assert "warning: massless.urdf: link 2 (joint 1 'j1'): moving link with mass 0 kg" in err
    run = ValidationRun.from_json((report / "run.json").read_text())
    assert [e.name for e in run.engines] == [f"{k}[massless.urdf]" for k in INSTALLED]
    assert len(run.comparisons) == comparisons()


def test_engine_left_out_makes_the_run_incomplete(tmp_path, capsys):
    # MuJoCo's URDF importer refuses the file's <mujoco> extension element (Pinocchio and zrp
    # ignore it): zrp and Pinocchio agree, but a requested engine was not compared, so the run
    # is incomplete, never "agree"
    finger = Path(__file__).parent / "data" / "mujoco_extension.urdf"
    report = tmp_path / "report"
    code = main(["validate", str(finger), "--states", "100", "--report", str(report),
                 "--no-progress", "--engines", "zrp,pinocchio,mujoco"])
    out = capsys.readouterr().out
    refusal = ("MuJoCo refuses mujoco_extension.urdf: XML Error: invalid keyword: 'gradians'; "
               "Element 'compiler'")
    assert code == 3, out
    last = out.strip().splitlines()[-2:]
    assert last[0].startswith("incomplete: mujoco[mujoco_extension.urdf] was not compared on any "
                              f"quantity: {refusal}"), last
    assert last[1].startswith(f"INCOMPLETE: the {len(QUANTITIES)} comparisons made agree")
    assert ("compared on every quantity: zrp[mujoco_extension.urdf], "
            "pinocchio[mujoco_extension.urdf]") in out
    run = ValidationRun.from_json((report / "run.json").read_text())
    assert len(run.comparisons) == len(QUANTITIES) and not run.failures
    assert run.verdict == "incomplete" and not run.passed and run.exit_code == 3
    d = json.loads((report / "run.json").read_text())
    assert d["verdict"] == "incomplete" and d["passed"] is False
    assert d["coverage"]["compared"] == {
        q: ["zrp[mujoco_extension.urdf]", "pinocchio[mujoco_extension.urdf]"] for q in QUANTITIES}
    assert [(g["engine"], g["allowed"]) for g in d["coverage"]["gaps"]] == [
        ("mujoco[mujoco_extension.urdf]", False)]

    # the gap accepted explicitly: exit 0, and still stated in the last lines and run.json
    code = main(["validate", str(finger), "--states", "100", "--report", str(report),
                 "--no-progress", "--allow-missing", "mujoco", "--engines",
                 "zrp,pinocchio,mujoco"])
    out = capsys.readouterr().out
    assert code == 0, out
    last = out.strip().splitlines()[-2:]
    assert last[0].startswith("missing: mujoco[mujoco_extension.urdf] was not compared on any "
                              f"quantity: {refusal}")
    assert last[0].endswith(" (accepted: --allow-missing)")
    assert last[1].startswith(f"all {len(QUANTITIES)} comparisons agree")
    run = ValidationRun.from_json((report / "run.json").read_text())
    assert run.verdict == "agree" and run.coverage.allowed == ("mujoco",)
    assert run.command.endswith("--allow-missing mujoco")


def test_anymal_leg_is_compared_by_every_engine(tmp_path, capsys):
    # anymal_c (base -> RH_FOOT) once printed "all 0 comparisons agree" with both libraries
    # refusing the file; now each loads what the chain needs, and coverage names all three
    anymal = robots_dir() / "anymal_c_simple_description/urdf/anymal.urdf"
    report = tmp_path / "report"
    code = main(["validate", str(anymal), "--base-link", "base", "--tip-link", "RH_FOOT",
                 "--states", "100", "--report", str(report), "--no-progress",
                 "--engines", "zrp,pinocchio,mujoco"])
    out = capsys.readouterr().out
    assert code == 0, out
    engines = ["zrp[anymal.urdf]", "pinocchio[anymal.urdf]", "mujoco[anymal.urdf]"]
    assert f"compared on every quantity: {', '.join(engines)}" in out
    assert out.strip().splitlines()[-1].startswith(
        f"all {3 * len(QUANTITIES)} comparisons agree")
    run = ValidationRun.from_json((report / "run.json").read_text())
    assert run.verdict == "agree" and run.coverage.gaps == ()
    assert run.coverage.compared == {q: tuple(engines) for q in QUANTITIES}


def test_one_engine_is_never_agreement(tmp_path, capsys):
    # zrp alone compares nothing: exit 3, even with the other engines' absence accepted
    report = tmp_path / "report"
    for allow in ([], ["--allow-missing", "pinocchio", "--allow-missing", "mujoco"]):
        code = main(["validate", "--engines", "zrp", "--states", "20", "--report", str(report),
                     "--no-progress", *allow])
        out = capsys.readouterr().out
        assert code == 3, out
        assert "comparisons agree" not in out
        last = out.strip().splitlines()[-2:]
        # (the derivatives, which no other engine of the run computes, are left out)
        core = [q for q in QUANTITIES if q not in DERIVATIVES]
        assert last[0] == ("incomplete: only 1 engine compared on " + ", ".join(core)
                           + " (zrp[puma-type]): at least two are needed")
        assert last[1].startswith("INCOMPLETE: nothing was compared (above)")
        d = json.loads((report / "run.json").read_text())
        assert d["verdict"] == "incomplete" and d["passed"] is False and d["comparisons"] == []


def test_allow_missing_needs_a_known_engine(tmp_path, capsys):
    report = tmp_path / "report"
    code = main(["validate", "--allow-missing", "bullet", "--report", str(report),
                 "--no-progress"])
    captured = capsys.readouterr()
    assert code == 2 and captured.out == "" and not report.exists()
    assert captured.err.strip().startswith(
        "zrp validate: error: --allow-missing: unknown engine 'bullet'; registered: zrp, "
        "pinocchio, mujoco")


def _disagreeing_models(tmp_path):
    import warnings

    import zrp

    arm = zrp.examples.puma_type()
    mass = arm.mass.copy()
    mass[1] *= 1.01
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", zrp.NonPhysicalInertiaWarning)
        zrp.dump(arm, a)
        zrp.dump(arm.replace(mass=mass), b)
    return [str(a), str(b)]


def test_ci_outputs_of_a_disagreeing_run(tmp_path, capsys):
    """--json and --junit as CI reads them, --quiet printing only failures and the verdict,
    --save-states keeping the raw arrays; two descriptions 1% apart in one link's mass."""
    models = _disagreeing_models(tmp_path)
    summary, junit, raw = tmp_path / "s.json", tmp_path / "j.xml", tmp_path / "states.npz"
    code = main(["validate", *models, "--states", "2e2", "--report", str(tmp_path / "r"),
                 "--json", str(summary), "--junit", str(junit), "--save-states", str(raw),
                 "--quiet", "--engines", "zrp,pinocchio,mujoco"])
    captured = capsys.readouterr()
    assert code == 1
    out = captured.out.splitlines()
    # the cause (the mass that differs), one line per disagreeing quantity (its 9 pairs
    # folded), then the verdict
    causes = [x for x in out if x.startswith("cause: ")]
    assert causes and out[:len(causes)] == causes
    assert causes[0].startswith("cause: a.toml vs b.toml: joint 2 ") and "mass" in causes[0]
    failing = out[len(causes):-1]
    assert [x.split(":")[1].strip() for x in failing] == [
        "inverse_dynamics", "forward_dynamics", "mass_matrix", "bias_forces",
        "inverse_dynamics_derivatives", "forward_dynamics_derivatives"]
    assert all(x.startswith("disagree: ") and "(and 8 more pairs) on model a.toml vs b.toml"
               in x and "worst state: seed 0, index " in x for x in failing)
    assert out[-1] == "54 of 120 comparisons disagree"
    assert captured.err == ""

    d = json.loads(summary.read_text())
    assert (d["schema"], d["verdict"], d["exit_code"], d["passed"]) == (1, "disagree", 1, False)
    assert d["states"] == 200 and d["tolerance"] == 1e-9 and d["causes"] == causes
    assert d["incomplete"] == [] and d["coverage"]["gaps"] == []
    assert len(d["coverage"]["compared"]["mass_matrix"]) == 6
    assert len(d["comparisons"]) == 120  # 15 pairs on 6 quantities, 15 on the 2 derivatives
    run = ValidationRun.from_json((tmp_path / "r" / "run.json").read_text())
    for c, r in zip(d["comparisons"], run.comparisons, strict=True):
        assert (c["quantity"], c["engine_a"], c["engine_b"]) == (r.quantity, r.engine_a,
                                                                 r.engine_b)
        assert c["max_rel"] == r.max_rel and c["passed"] == r.passed
        assert c["worst"] == {"index": r.worst_index, "state": r.worst_state}
    failing = {(c["quantity"], c["engine_a"], c["engine_b"]) for c in d["comparisons"]
               if not c["passed"]}
    assert len(failing) == 54 and {q for q, _, _ in failing} == {
        "inverse_dynamics", "forward_dynamics", "mass_matrix", "bias_forces",
        "inverse_dynamics_derivatives", "forward_dynamics_derivatives"}

    root = ET.parse(junit).getroot()
    assert root.tag == "testsuites" and root.get("tests") == "125" and root.get("failures") == "54"
    cases = root.findall("testsuite/testcase")
    assert len(cases) == 125  # 120 comparisons, 4 round trips, the coverage
    failed = [c for c in cases if c.find("failure") is not None]
    assert {(c.get("classname").split(".")[-1], c.get("name").split(" on ")[0]) for c in failed} \
        == {(q, f"{a} vs {b}") for q, a, b in failing}
    worst = next(r for r in run.failures)
    case = next(c for c in failed if c.get("name") == f"{worst.pair} on {worst.model}"
                and c.get("classname") == f"zrp.validate.{worst.quantity}")
    assert f"index {worst.worst_index}" in case.find("failure").text
    assert "q=[" in case.find("failure").text

    with np.load(raw) as a:
        assert a["q"].shape == (200, 6) and a["rel_errors"].shape == (200, 120)
        assert a["rel_errors"].max(axis=0).tolist() == [c.max_rel for c in run.comparisons]
        assert str(a["comparisons"][0]) == f"inverse_dynamics: {run.comparisons[0].pair}"


def test_states_in_exponent_form(tmp_path, capsys):
    assert main(["validate", "--states", "1e2", "--report", str(tmp_path / "r"), "--quiet",
                 "--engines", "zrp,pinocchio,mujoco"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 1 and out[0].startswith("all 24 comparisons agree within 1e-09")
    assert ValidationRun.from_json((tmp_path / "r" / "run.json").read_text()).states == 100


def test_command_of_a_python_run_reproduces_its_chain(tmp_path, capsys):
    """validate() from Python records a command line; run again, it checks the same chain
    (the file's path alone would have been the whole arm) with the same gaps allowed."""
    from zrp.validation import validate
    from zrp.validation.run import ModelFile

    path = robots_dir() / "ur_description/urdf/ur5_robot.urdf"
    run = validate([ModelFile(path, "shoulder_link", "wrist_2_link")], states=5,
                   progress=False, worked=False, engines=["zrp", "pinocchio"],
                   allow_missing=["mujoco"])
    assert f"{path}::shoulder_link..wrist_2_link" in run.command
    assert run.command.endswith("--engines zrp,pinocchio --allow-missing mujoco")
    argv = run.command.split()[1:] + ["--report", str(tmp_path / "again"), "--no-progress"]
    assert main(argv) == 0, capsys.readouterr().err
    again = ValidationRun.from_json((tmp_path / "again" / "run.json").read_text())
    assert [m.n for m in again.models] == [m.n for m in run.models] == [4]


#: a quadruped's trunk on a free joint, one leg of three joints and a stub of another
QUADRUPED = """<mujoco model="quad">
  <worldbody>
    <body name="base" pos="0 0 0.4">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="6" diaginertia="0.1 0.2 0.2"/>
      <body name="FL_hip" pos="0.2 0.05 0">
        <joint name="FL_hip_joint" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="0.6" diaginertia="0.001 0.001 0.001"/>
        <body name="FL_thigh" pos="0 0.08 0">
          <joint name="FL_thigh_joint" axis="0 1 0"/>
          <inertial pos="0 0 -0.1" mass="1" diaginertia="0.005 0.005 0.001"/>
          <body name="FL_calf" pos="0 0 -0.2">
            <joint name="FL_calf_joint" axis="0 1 0"/>
            <inertial pos="0 0 -0.1" mass="0.2" diaginertia="0.002 0.002 0.0001"/>
          </body>
        </body>
      </body>
      <body name="FR_hip" pos="0.2 -0.05 0">
        <joint name="FR_hip_joint" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="0.6" diaginertia="0.001 0.001 0.001"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.mark.parametrize("extra, message", [
    (["--tip-link", "FL_calf"], "joint 'root' (in body 'base'): a free joint on the chain; zrp "
     "describes serial chains of revolute and prismatic joints from a fixed base: start the "
     "chain below it, e.g. {path}::base..FL_calf"),
    # (the file without a chain is the whole robot: tests/test_validate_robots.py)
    (["--tip-link", "FL_foot"], "--tip-link: no body named 'FL_foot'; bodies: 'world', "
     "'base', 'FL_hip', 'FL_thigh', 'FL_calf', 'FR_hip'"),
    (["--base-link", "FL_calf", "--tip-link", "base"],
     "--tip-link 'base' does not hang below --base-link 'FL_calf'"),
])
def test_a_chain_the_file_does_not_have_is_named_in_the_command_lines_words(
        tmp_path, capsys, extra, message):
    """Messages name the options (--tip-link, PATH::BASE..TIP), not Python's parameters; a
    chain through a free joint is offered the chain below it with the file's own names, and
    that chain is one zrp reads."""
    path = tmp_path / "quad.xml"
    path.write_text(QUADRUPED)
    code = main(["validate", str(path), *extra, "--report", str(tmp_path / "r"),
                 "--no-progress"])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and not (tmp_path / "r").exists()
    assert err.splitlines() == [f"zrp validate: error: {path}: {message.format(path=path)}"]
    if "e.g." in message:
        assert main(["show", message.format(path=path).rsplit("e.g. ", 1)[1]]) == 0
        assert capsys.readouterr().out.startswith("quad: 3 joints (RRR)")


def test_each_engines_notes_are_one_line_on_the_terminal(tmp_path, capsys):
    """Drake's MJCF parser warns once per attribute it ignores: on the terminal each engine's
    notes are one line, its library's warnings counted; run.json keeps every note."""
    import zrp.converters

    path = tmp_path / "arm.xml"
    zrp.converters.save_model(zrp.examples.random_chain(4, seed=1), path)
    report = tmp_path / "r"
    assert main(["validate", str(path), "--engines", "zrp,mujoco,drake", "--states", "10",
                 "--report", str(report), "--no-progress"]) == 0
    err = capsys.readouterr().err.splitlines()
    notes = ValidationRun.from_json((report / "run.json").read_text()).models[0].notes
    drake = [n for n in notes if n.startswith("drake[arm.xml]: ")]
    warned = [n for n in drake if n.startswith("drake[arm.xml]: Drake's parser warned: ")]
    assert len(warned) >= 10 and len(drake) == len(warned) + 1
    lines = [x for x in err if x.startswith("note: arm.xml: drake[arm.xml]: ")]
    assert lines == [f"note: arm.xml: {drake[0] if drake[0] not in warned else ''}; Drake's "
                     f"parser warned {len(warned)} times (in the report)"]
    for kind in ("zrp", "mujoco"):  # one note each, as they made it
        mine = [n for n in notes if n.startswith(f"{kind}[arm.xml]: ")]
        assert [x for x in err if x.startswith(f"note: arm.xml: {kind}[")] == [
            f"note: arm.xml: {'; '.join(mine).replace(f'; {kind}[arm.xml]: ', '; ')}"]
