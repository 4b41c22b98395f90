"""``cause:`` lines of ``zrp validate``: each perturbation named with its joint and quantity.

The perturbations of :mod:`perturbations`, applied to example-robot-data's Panda and to a
hypothesis arm, written as URDF (original) and MJCF (perturbed), are validated together by
zrp, Pinocchio and MuJoCo: the run must disagree and a ``cause:`` line must name exactly the
perturbed (joint, quantity); a 1e-13 change must agree and have no cause. An inertia MuJoCo's
compiler balances is read back from MuJoCo's own model, and a disagreement nothing explains says
``cause: not found``.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
import zrp.converters
from hypothesis import given, settings
from perturbations import TABLE, TINY, generic, named, round_file
from zrp.converters.robots import load_robot
from zrp.validation.compare import ValidationRun
from zrp.validation.run import validate
from zrp.validation.strategies import arms

from zrp.cli import main
from zrp.diff import diff_arms, vector_text

ENGINES = ["zrp", "pinocchio", "mujoco"]
STATES = 16


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


def run_pair(arm, perturbation, directory: Path) -> tuple[ValidationRun, set, set]:
    zrp.converters.save_model(arm, directory / "a.urdf")
    changed = perturbation.apply(arm, perturbation.joint(arm))
    zrp.converters.save_model(changed, directory / "b.xml")
    run = validate([directory / "a.urdf", directory / "b.xml"], states=STATES, progress=False,
                   engines=ENGINES)
    # every engine on both descriptions, every quantity: a cause found with an engine missing
    # would prove less than it says
    assert sorted(e.kind for e in run.engines) == sorted(ENGINES * 2)
    assert not run.incomplete, run.incomplete
    # a change that moves neither torque nor pose (a mass centre of an arm that only
    # translates) leaves every engine agreeing: then there is nothing to explain
    moves = any(d.size > 0 for d in diff_arms(arm, changed).differences)
    want = {(perturbation.where(arm), perturbation.quantity)} if moves else set()
    return run, named(run.causes), want


@pytest.mark.parametrize("perturbation", [*TABLE, TINY], ids=lambda p: p.name)
def test_validate_names_each_perturbation_of_a_real_robot(panda, perturbation, tmp_path):
    run, got, want = run_pair(panda, perturbation, tmp_path)
    assert got == want, run.causes
    assert run.passed == (not want)
    assert all(c.startswith("cause: a.urdf vs b.xml: ") for c in run.causes)


@pytest.mark.parametrize("perturbation", TABLE, ids=lambda p: p.name)
@settings(max_examples=1)
@given(arm=arms(min_joints=2, max_joints=5, gravity=True).filter(generic))
def test_validate_names_each_perturbation_of_a_random_arm(arm, perturbation):
    with tempfile.TemporaryDirectory() as d:
        run, got, want = run_pair(arm, perturbation, Path(d))
    assert got == want, run.causes
    assert run.passed == (not want)


@pytest.mark.slow
@pytest.mark.parametrize("perturbation", [*TABLE, TINY], ids=lambda p: p.name)
@settings(max_examples=30)
@given(arm=arms(min_joints=2, max_joints=7, gravity=True).filter(generic))
def test_validate_names_each_perturbation_of_many_random_arms(arm, perturbation):
    with tempfile.TemporaryDirectory() as d:
        run, got, want = run_pair(arm, perturbation, Path(d))
    assert got == want, run.causes


def test_rounded_file_is_one_cause(panda, tmp_path):
    zrp.converters.save_model(panda, tmp_path / "a.urdf")
    zrp.converters.save_model(panda, tmp_path / "a.xml")
    run = validate([tmp_path / "a.urdf", round_file(tmp_path / "a.xml")], states=STATES,
                   progress=False, engines=ENGINES)
    assert not run.passed
    assert named(run.causes) == {("", "rounding")}, run.causes


def test_an_inertia_mujoco_balances_is_read_back_from_its_model(panda, tmp_path):
    """The description keeps an inertia that violates the triangle inequality; MuJoCo's
    compiler balances it: MuJoCo's model read back holds another inertia of that very link,
    the balanced one, within the triangle inequality."""
    j = 3
    moments, axes = np.linalg.eigh(panda.inertia[j])
    moments[2] = 1.3 * (moments[0] + moments[1])
    inertia = panda.inertia.copy()
    inertia[j] = axes @ np.diag(moments) @ axes.T
    bad = panda.replace(inertia=0.5 * (inertia + inertia.transpose(0, 2, 1)))
    zrp.converters.save_model(bad, tmp_path / "bad.urdf")
    run = validate([tmp_path / "bad.urdf"], states=STATES, progress=False, engines=ENGINES)
    assert not run.passed
    fitted = [c for c in run.causes if c.startswith("cause: mujoco[bad.urdf]: joint ")]
    assert named(fitted) == {(f"joint {j + 1} {panda.joint_names[j]!r}", "inertia")}
    assert "least squares" not in fitted[0]
    assert f"inertia: {vector_text(bad.inertia[j][np.triu_indices(3)])} vs " in fitted[0]
    # the description's moments violate the triangle inequality, MuJoCo's balanced ones not
    said = re.search(r"principal moments \[([^]]*)\] vs \[([^]]*)\]", fitted[0])
    (a, b, c), (x, y, z) = ([float(v) for v in said.group(k).split(", ")] for k in (1, 2))
    assert a + b < c and x + y >= z * (1 - 1e-9)
    # the loader's own note says it balanced
    assert any("balanceinertia" in c for c in run.causes)


def test_unexplained_disagreement_says_not_found(panda, tmp_path):
    """At tolerance 0 the engines' round-off (1e-15) disagrees, and nothing explains it."""
    zrp.converters.save_model(panda, tmp_path / "a.urdf")
    run = validate([tmp_path / "a.urdf"], states=4, progress=False, engines=ENGINES,
                   tolerance=0.0)
    assert not run.passed
    assert len(run.causes) == 1 and run.causes[0].startswith("cause: not found: ")


def test_causes_in_terminal_report_and_run_json(panda, tmp_path, capsys):
    mass = TABLE[0]
    zrp.converters.save_model(panda, tmp_path / "a.urdf")
    zrp.converters.save_model(mass.apply(panda, mass.joint(panda)), tmp_path / "b.xml")
    rc = main(["validate", str(tmp_path / "a.urdf"), str(tmp_path / "b.xml"), "--states",
               str(STATES), "--report", str(tmp_path / "report"), "--no-progress",
               "--engines", ",".join(ENGINES)])
    out = capsys.readouterr().out.splitlines()
    assert rc == 1
    causes = [x for x in out if x.startswith("cause: ")]
    assert named(causes) == {(mass.where(panda), "mass")}
    # before the digest
    assert out.index(causes[0]) < min(k for k, x in enumerate(out)
                                      if x.startswith("inverse_dynamics"))
    html = (tmp_path / "report" / "index.html").read_text()
    assert "Why they differ" in html and "panda_joint" in html
    run = ValidationRun.from_json((tmp_path / "report" / "run.json").read_text())
    assert run.causes == causes


@pytest.mark.parametrize("chain, states, said, fails", [
    # icub's neck: point masses, the condition number of M ~1e11
    (("icub_description/robots/icub.urdf", "chest", "imu_frame"), 50, "ill-conditioned",
     "forward_dynamics"),
    # romeo_laas_small's gripper: a massless last link, M singular (Pinocchio: NaN)
    (("romeo_description/urdf/romeo_laas_small.urdf", "torso", "r_gripper"), 50, "singular",
     "forward_dynamics"),
    # the human's head on two massless neck links: cond(M) 1e6 near q_2 = pi/2 (state 768 of
    # 1000, zrp vs Pinocchio 2.3e-9): within cond eps on qdd, not within it on the derivatives
    (("human_description/robots/human.urdf", "middle_thorax", "middle_head"), 1000,
     "ill-conditioned", "forward_dynamics_derivatives"),
], ids=["icub-neck", "romeo-gripper", "human-head"])
def test_forward_dynamics_of_an_ill_conditioned_mass_matrix_is_named(chain, states, said, fails):
    from zrp.converters.robots import robots_dir
    from zrp.validation.causes import SOLVES_WITH_M
    from zrp.validation.run import ModelFile

    path, base, tip = chain
    run = validate([ModelFile(robots_dir() / path, base, tip)], states=states, progress=False,
                   worked=False, engines=["zrp", "pinocchio", "mujoco"])
    # only what solves with M: the accelerations and their derivatives (H^-1 in both)
    failed = {c.quantity for c in run.failures}
    assert fails in failed, failed
    assert failed <= set(SOLVES_WITH_M), failed
    assert any(f"the mass matrix is {said}" in c for c in run.causes), run.causes
    assert not any("not found" in c for c in run.causes), run.causes


def test_an_engine_whose_model_was_restored_is_no_cause(puma):
    """MuJoCo compiles the paper's arm with balanceinertia (link 4 is beyond the triangle
    inequality), and the exact inertia is set back; its note says both. A 1% mass change
    against that arm is named as the mass, not as MuJoCo's balancing."""
    mass = puma.mass.copy()
    mass[1] *= 1.01
    run = validate([puma, puma.replace(mass=mass, name="heavier")], states=STATES,
                   progress=False, worked=False, engines=["zrp", "mujoco"])
    assert any("balanceinertia" in n for m in run.models for n in m.notes)
    assert not any("balanceinertia" in c for c in run.causes), run.causes
    assert any("mass" in c and "joint 2" in c for c in run.causes), run.causes
    assert not any("not found" in c for c in run.causes), run.causes
