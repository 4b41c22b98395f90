"""Drake, iDynTree, PyBullet and Pinocchio's MJCF parser in the harness: every pair of the six
engines agrees on the paper's arm and on example-robot-data's UR5 and Panda, each library
reading the URDF (and an MJCF of it) with its own parser; and on random arms.
"""

from __future__ import annotations

import html
import itertools

import numpy as np
import zrp.converters
from hypothesis import given, settings
from hypothesis import strategies as st
from zrp.converters.robots import robot, robot_path
from zrp.validation import registry
from zrp.validation.compare import QUANTITIES, ValidationRun
from zrp.validation.quantities import DERIVATIVES
from zrp.validation.run import arm_effort_scale, compare_pair, evaluate
from zrp.validation.states import state_set
from zrp.validation.strategies import arms
from zrp.validation.zrp_engine import ZrpEngine

from zrp.cli import main

SIX = ["zrp", "pinocchio", "mujoco", "drake", "idyntree", "pybullet"]
# few states: the libraries are called once per state from Python
STATES = 40
TOLERANCE = 1e-9


def _run(tmp_path, capsys, *args) -> tuple[ValidationRun, str]:
    report = tmp_path / "report"
    code = main(["validate", *args, "--states", str(STATES), "--report", str(report),
                 "--no-progress"])
    out = capsys.readouterr().out
    assert code == 0, out
    return ValidationRun.from_json((report / "run.json").read_text()), \
        html.unescape((report / "index.html").read_text())


#: the engines that differentiate their dynamics (the others compute no derivatives)
DIFFERENTIATE = {"zrp", "pinocchio", "mujoco"}


def _all_pairs_agree(run: ValidationRun, kinds: list[str]) -> None:
    assert [e.kind for e in run.engines] == kinds
    # each engine compared on what it computes, stated here rather than read from the registry
    for q, names in run.coverage.compared.items():
        want = set(kinds) & DIFFERENTIATE if q in DERIVATIVES else set(kinds)
        assert sorted(n.split("[")[0] for n in names) == sorted(want), q
    assert set(run.coverage.compared) == set(QUANTITIES) and not run.incomplete
    # every pair of engines on every quantity both compute (the derivatives: those that list
    # them in the registry)
    assert len(run.comparisons) == sum(
        q in registry.get(a).quantities and q in registry.get(b).quantities
        for q in QUANTITIES for a, b in itertools.combinations(kinds, 2))
    assert run.passed, [f"{c.quantity} {c.pair} {c.max_rel:.3g}" for c in run.failures]
    # the run's tolerance, or the engine's tolerance class, never anything looser
    for c in run.comparisons:
        kinds_of = {e.name: e.kind for e in run.engines}
        allowed = max(registry.get(kinds_of[n]).tolerance(c.quantity, TOLERANCE)
                      for n in (c.engine_a, c.engine_b))
        assert c.tolerance == allowed and c.max_rel <= allowed


def _readers_shown(run: ValidationRun, page: str) -> None:
    """The report's setup table: every engine with its library, version and reader."""
    setup = page[page.index('<section id="setup">'):page.index('<section id="errors">')]
    for e in run.engines:
        assert e.version == registry.get(e.kind).library_version() or e.kind == "zrp"
        row = f"<tr><td>{e.name}</td><td>{e.library}</td><td class=\"mono\">{e.version}</td>"
        assert row in setup and e.reader in setup


def test_six_engines_on_the_papers_arm(tmp_path, capsys):
    run, page = _run(tmp_path, capsys, "--engines", ",".join(SIX))
    _all_pairs_agree(run, SIX)
    _readers_shown(run, page)
    readers = {e.kind: e.reader for e in run.engines}
    assert readers["drake"].startswith("zrp.converters.to_urdf, then Drake's URDF parser")
    notes = " ".join(run.models[0].notes)
    # the conventions, stated: Drake's floating root and the inertia its parser replaced,
    # Bullet's zeroed inertia written back, iDynTree's floating base held still
    assert "welded to the world (Drake would let them float): base" in notes
    assert "Drake's parser replaced the inertia of link4" in notes
    assert "Bullet zeroed the inertia of link4" in notes
    assert "floating base held still" in notes
    # the worked example overlays every other engine's torques
    assert sorted(run.worked_example["tau_of"]) == sorted(SIX[1:])
    assert max(run.worked_example["max_rel"].values()) < 1e-12
    for label in ("Drake (", "iDynTree (", "PyBullet ("):
        assert label in page


def test_six_engines_read_the_ur5_and_panda_urdfs_themselves(tmp_path, capsys):
    for name in ("ur5", "panda"):
        run, page = _run(tmp_path / name, capsys, "--robot", name, "--engines", ",".join(SIX))
        _all_pairs_agree(run, SIX)
        _readers_shown(run, page)
        file = robot_path(name).name
        for e in run.engines[1:]:
            assert e.reader == f"{registry.get(e.kind).readers['urdf']} on {file}", e.reader
        notes = " ".join(run.models[0].notes)
        if name == "panda":  # fingers locked by every engine, each its own way
            assert "drake[panda.urdf]: locked at zero (the chain's block of the full model): " \
                "panda_finger_joint1, panda_finger_joint2" in notes
            assert "made fixed (locked at zero): panda_finger_joint1, panda_finger_joint2" \
                in notes
            assert "drake[panda.urdf]: joint damping (N m s/rad) set to zero" in notes


def test_mjcf_of_the_ur5_and_panda_read_by_three_mjcf_parsers(tmp_path, capsys):
    # MuJoCo, Drake and Pinocchio each parse the MJCF zrp writes of the robot's chain
    for name in ("ur5", "panda"):
        r = robot(name)
        path = tmp_path / f"{name}.xml"
        zrp.converters.save_model(zrp.converters.load_model(robot_path(name), base_link=r.base_link,
                                                    tip_link=r.tip_link), path)
        kinds = ["zrp", "mujoco", "drake", "pinocchio"]
        run, _ = _run(tmp_path / name, capsys, str(path), "--engines", ",".join(kinds))
        _all_pairs_agree(run, kinds)
        readers = {e.kind: e.reader for e in run.engines}
        assert readers == {
            "zrp": "zrp.converters.from_mjcf import, then zrp's own algorithms on the arm, "
                   "converted to SI",
            "mujoco": f"MuJoCo's MJCF compiler on {name}.xml",
            "drake": f"Drake's MJCF parser on {name}.xml",
            "pinocchio": f"pinocchio.buildModelFromMJCF on {name}.xml"}
        # and the adapters said so as they loaded it, each with its own parser
        notes = run.models[0].notes
        for said in (f"pinocchio[{name}.xml]: {name}.xml loaded directly by "
                     "pinocchio.buildModelFromMJCF",
                     f"drake[{name}.xml]: {name}.xml parsed by Drake's MJCF parser",
                     f"mujoco[{name}.xml]: {name}.xml loaded directly by MuJoCo's"):
            assert any(n.startswith(said) for n in notes), (said, notes)


def _disagreements(arm, seed: int) -> list[str]:
    specs = [registry.get(k) for k in ("drake", "idyntree")]
    engines = [ZrpEngine(arm, name="zrp")] + [s.from_arm(arm, name=s.name, model_name=arm.name)
                                               for s in specs]
    s = state_set(arm.to_si(), 20, seed)
    common = specs[0].quantities  # not the derivatives, which these libraries do not list
    values = {e.name: evaluate(e, s, quantities=common)[0] for e in engines}
    out = []
    for q, (a, b) in itertools.product(common, itertools.combinations(values, 2)):
        tol = max([TOLERANCE] + [x.tolerance(q, TOLERANCE) for x in specs if x.name in (a, b)])
        c = compare_pair(q, a, b, values[a], values[b], model=arm.name, tolerance=tol,
                         states=s, arm_scale=arm_effort_scale(arm))
        if not c.passed:
            out.append(f"{q} {c.pair}: {c.max_rel:.3g} > {tol:g}")
    return out


@settings(max_examples=15)
@given(arm=arms(), seed=st.integers(0, 2**32 - 1))
def test_drake_and_idyntree_agree_with_zrp_on_random_arms(arm, seed):
    # revolute and prismatic joints, collars on either link, any axes, written as URDF
    # (PyBullet is held to its tolerance class on the real robots above; on degenerate random
    # arms, stacked prismatic joints with isotropic inertias, its efforts differ by 3e-8)
    assert _disagreements(arm, seed) == []


def test_not_installed_engines_are_named(monkeypatch, tmp_path, capsys):
    from importlib import metadata

    real = metadata.version

    def version(dist):
        if dist == "drake":
            raise metadata.PackageNotFoundError(dist)
        return real(dist)

    monkeypatch.setattr(metadata, "version", version)
    code = main(["validate", "--engines", "zrp,drake", "--report", str(tmp_path / "r"),
                 "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and "engine 'drake' cannot be used: Drake is not installed " \
        "(pip install 'zrp[drake]')" in err
    # the default run names what it leaves out
    report = tmp_path / "d"
    assert main(["validate", "--states", "5", "--report", str(report), "--no-progress"]) == 0
    err = capsys.readouterr().err  # notes go to stderr
    assert "note: engine drake not compared: Drake is not installed (pip install 'zrp[drake]')" \
        in err
    run = ValidationRun.from_json((report / "run.json").read_text())
    assert "drake" not in run.requested and "drake" in run.unavailable
    assert np.all([e.kind != "drake" for e in run.engines])


def test_tip_with_its_mass_centre_off_its_frame():
    # so100's gripper link: its mass centre is 3 cm off its frame; PyBullet's Jacobian point is
    # in the link's URDF frame (a point taken in its mass-centre frame, as documented, misses
    # by 3 cm: 3e-2 relative); iDynTree and Drake locate the frame through their own parsers
    from zrp.converters.robots import robots_dir
    from zrp.validation import ModelFile, validate

    path = robots_dir() / "so_arm_description/urdf/so100.urdf"
    run = validate([ModelFile(path, "base", "gripper")], states=STATES, progress=False,
                   worked=False, engines=["zrp", "pinocchio", "drake", "idyntree", "pybullet"])
    assert run.passed, [f"{c.quantity} {c.pair} {c.max_rel:.3g}" for c in run.failures]
    jac = [c for c in run.comparisons if c.quantity == "hand_jacobian"]
    assert len(jac) == 10 and max(c.max_rel for c in jac) < 1e-12


def _hyq_leg():
    from zrp.converters.robots import robots_dir
    from zrp.validation.run import ModelFile

    path = robots_dir() / "hyq_description" / "robots" / "hyq_no_sensors.urdf"
    return ModelFile(path, base_link="base_link", tip_link="lf_foot")


def test_drake_computes_with_the_file_inertia_it_replaces_on_hyq():
    """hyq's feet have inertia [[1e-6] * 3] * 3 (principal moments 0, 0, 3e-6: beyond the
    triangle inequality); Drake's parser replaces it, the adapter writes the file's back."""
    from zrp.validation.run import validate

    run = validate([_hyq_leg()], states=4, progress=False, worked=False,
                   engines=["zrp", "pinocchio", "drake"])
    assert run.passed, [(c.quantity, c.pair, c.max_rel) for c in run.comparisons]


def test_pybullet_zeroed_inertia_on_hyq_is_a_cause():
    """Bullet zeroes hyq's foot inertias (not diagonal, so not restorable): the run's
    disagreement is said to be that, not left bare."""
    from zrp.validation.run import validate

    run = validate([_hyq_leg()], states=4, progress=False, worked=False,
                   engines=["zrp", "pinocchio", "pybullet"])
    assert not run.passed
    assert any(c.startswith("cause: pybullet[hyq_no_sensors.urdf]: Bullet zeroed the inertia "
                            "of lf_foot") for c in run.causes), run.causes
    assert not any(c.startswith("cause: not found") for c in run.causes), run.causes


def _engine_on_chain(kind: str, path, base: str, tip: str):
    """zrp's import of a file's chain, and the engine ``kind`` reading the file itself."""
    arm = zrp.load(path, base_link=base, tip_link=tip)
    engine = registry.select([kind])[0].from_file(
        path, gravity=arm.to_si().gravity, name=kind, joint_names=list(arm.joint_names),
        tip_link=tip, base_link=base)
    return arm, engine


def test_pybullet_reads_a_urdf_with_transmissions_and_refuses_128_joints():
    """talos_full_v2.urdf: its <transmission> elements name joints of their own (an XML
    search for every <joint> took them for robot joints and failed). tiago_dual.urdf has 129
    joints, and PyBullet's state requests fail from 128: refused at load, with the count, and
    the run says PyBullet was not compared instead of stopping."""
    from zrp.converters.robots import robots_dir
    from zrp.validation.run import ModelFile, validate

    talos = robots_dir() / "talos_data/robots/talos_full_v2.urdf"
    arm, engine = _engine_on_chain("pybullet", talos, "base_link", "imu_link")
    assert engine.n == 2
    s = state_set(arm.to_si(), 20, seed=1)
    ours = ZrpEngine(arm.to_si()).mass_matrix(s.q)
    assert np.abs(engine.mass_matrix(s.q) - ours).max() <= 1e-8 * np.abs(ours).max()

    tiago = robots_dir() / "tiago_description/robots/tiago_dual.urdf"
    run = validate([ModelFile(tiago, "base_footprint", "wheel_right_link")], states=20,
                   progress=False, worked=False, engines=["zrp", "pinocchio", "pybullet"])
    assert run.verdict == "incomplete"
    (gap,) = run.incomplete
    assert "pybullet" in gap and "PyBullet cannot read the joint states of a body with 129 " \
                                 "joints" in gap, gap


def test_drake_massless_foot_with_inertia_is_zeroed_and_said(tmp_path):
    """bolt.urdf's feet: mass 0 with principal moments up to 8.4e-7 kg m^2. Drake holds an
    inertia as mass times a unit inertia, and its parser gave them 1 kg (zrp vs Drake: 160%).
    The adapter sets no mass and no inertia and says so; Drake then agrees with zrp's import
    of the same file with the feet's inertia zeroed."""
    import re

    from zrp.converters.robots import robots_dir

    bolt = robots_dir() / "bolt_description/robots/bolt.urdf"
    arm, engine = _engine_on_chain("drake", bolt, "base_link", "FL_FOOT")
    (note,) = [n for n in engine.notes if "holds no rotational inertia without mass" in n]
    assert "FL_FOOT (mass 0, principal moments up to 8.4e-07 kg m^2)" in note
    assert "NOT the file's" in note
    footless = tmp_path / "bolt.urdf"
    footless.write_text(re.sub(r'(<link name="F[LR]_FOOT">.*?<inertia )[^/]*/>',
                               r'\1ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>',
                               bolt.read_text(), flags=re.S))
    ours = ZrpEngine(zrp.load(footless, base_link="base_link", tip_link="FL_FOOT").to_si())
    s = state_set(arm.to_si(), 20, seed=2)
    for theirs, mine in ((engine.mass_matrix(s.q), ours.mass_matrix(s.q)),
                         (engine.inverse_dynamics(s.q, s.qd, s.qdd),
                          ours.inverse_dynamics(s.q, s.qd, s.qdd))):
        assert np.abs(theirs - mine).max() <= 1e-9 * np.abs(mine).max()
