"""``zrp diff``: each perturbation of the table is named with its joint and quantity.

Every perturbation of :mod:`perturbations` is applied to a real robot (example-robot-data's
Panda, whose inertias have products) and to hypothesis arms (prismatic joints and both collars
included), the original written as URDF and the perturbed arm written both as URDF and as MJCF;
``zrp diff`` must name exactly that (joint, quantity), and nothing for a 1e-13 change.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import mujoco
import numpy as np
import pytest
import zrp.converters
from hypothesis import given, settings
from perturbations import TABLE, TINY, generic, named, round_file
from zrp.converters.robots import load_robot
from zrp.validation.strategies import arms

from zrp.cli import main
from zrp.diff import ROUNDING_RTOL, diff_arms, diff_files, passive_terms

FORMATS = ("urdf", "xml")


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


def zrp_diff(capsys, a, b, *extra) -> tuple[int, list[str]]:
    rc = main(["diff", str(a), str(b), *extra])
    captured = capsys.readouterr()
    return rc, captured.out.splitlines() + captured.err.splitlines()


def check_named(arm, perturbation, directory: Path) -> None:
    a = directory / "a.urdf"
    zrp.converters.save_model(arm, a)
    changed = perturbation.apply(arm, perturbation.joint(arm))
    want = {(perturbation.where(arm), perturbation.quantity)} if perturbation.quantity else set()
    for fmt in FORMATS:
        b = directory / f"b.{fmt}"
        zrp.converters.save_model(changed, b)
        result = diff_files(a, b)
        assert named(result.lines()) == want, (perturbation.name, fmt, result.lines())
        assert result.same == (not want)


@pytest.mark.parametrize("perturbation", [*TABLE, TINY], ids=lambda p: p.name)
def test_each_perturbation_of_a_real_robot_is_named(panda, perturbation, tmp_path):
    check_named(panda, perturbation, tmp_path)


@pytest.mark.parametrize("perturbation", [*TABLE, TINY], ids=lambda p: p.name)
@settings(max_examples=5)
@given(arm=arms(min_joints=2, max_joints=6).filter(generic))
def test_each_perturbation_of_random_arms_is_named(arm, perturbation):
    with tempfile.TemporaryDirectory() as d:
        check_named(arm, perturbation, Path(d))


@pytest.mark.slow
@pytest.mark.parametrize("perturbation", [*TABLE, TINY], ids=lambda p: p.name)
@settings(max_examples=200)
@given(arm=arms(min_joints=2, max_joints=8).filter(generic))
def test_each_perturbation_of_many_random_arms_is_named(arm, perturbation):
    with tempfile.TemporaryDirectory() as d:
        check_named(arm, perturbation, Path(d))


def test_the_first_line_is_the_largest_effect(panda, capsys, tmp_path):
    mass, _, _, _, axis = TABLE[:5]
    changed = axis.apply(mass.apply(panda, mass.joint(panda)), axis.joint(panda))
    zrp.converters.save_model(panda, tmp_path / "a.urdf")
    zrp.converters.save_model(changed, tmp_path / "b.xml")
    rc, lines = zrp_diff(capsys, tmp_path / "a.urdf", tmp_path / "b.xml")
    assert rc == 1
    # a flipped axis moves tau by ~10%, 1% of one link's mass by ~0.1%
    assert lines[0].startswith(f"{axis.where(panda)}: axis: ")
    assert lines[1].startswith(f"{mass.where(panda)}: mass: ")
    assert "(1% relative); observable; alone it moves tau by" in lines[1]
    assert lines[-1].startswith("2 differences between")


def test_rounding_is_one_line(panda, capsys, tmp_path):
    for fmt in FORMATS:
        a = tmp_path / f"a.{fmt}"
        zrp.converters.save_model(panda, a)
        rc, lines = zrp_diff(capsys, tmp_path / "a.urdf" if fmt == "xml" else a, round_file(a))
        assert rc == 1
        assert len(lines) == 2 and lines[0].startswith("rounding: ")
        assert "agrees to ~6 significant digits" in lines[0]


@settings(max_examples=10)
@given(arm=arms(min_joints=2, max_joints=6))
def test_rounding_of_random_arms(arm):
    with tempfile.TemporaryDirectory() as d:
        a = Path(d) / "a.xml"
        zrp.converters.save_model(arm, a)
        result = diff_files(a, round_file(a))
    assert all(x.relative <= ROUNDING_RTOL for x in result.differences)
    if len(result.differences) >= 3:
        assert result.lines() == [result.rounding]


def test_an_inertia_mujoco_balances(panda, tmp_path):
    """MuJoCo's importer, asked to balance an inertia that violates the triangle inequality,
    saves another inertia: ``zrp diff`` names that link's inertia (beside the rounding of
    mj_saveLastXML's 6 digits)."""
    j = 3
    moments, axes = np.linalg.eigh(panda.inertia[j])
    moments[2] = 1.3 * (moments[0] + moments[1])  # no rigid body has it
    inertia = panda.inertia.copy()
    inertia[j] = axes @ np.diag(moments) @ axes.T
    bad = panda.replace(inertia=0.5 * (inertia + inertia.transpose(0, 2, 1)))
    zrp.converters.save_model(bad, tmp_path / "a.urdf")
    zrp.converters.save_model(bad, tmp_path / "a.xml")  # written with balanceinertia
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "a.xml"))
    mujoco.mj_saveLastXML(str(tmp_path / "saved.xml"), model)
    result = diff_files(tmp_path / "a.urdf", tmp_path / "saved.xml")
    assert named(result.lines()) == {(f"joint {j + 1} {panda.joint_names[j]!r}", "inertia"),
                                     ("", "rounding")}
    assert result.lines()[0].startswith(f"joint {j + 1} {panda.joint_names[j]!r}: inertia: ")


def test_passive_terms_from_urdf_and_mjcf(panda, tmp_path):
    urdf = zrp.converters.to_urdf(panda).replace(
        '<joint name="panda_joint2" type="revolute">',
        '<joint name="panda_joint2" type="revolute"><dynamics damping="0.5" friction="0.1"/>')
    (tmp_path / "a.urdf").write_text(urdf)
    mjcf = zrp.converters.to_mjcf(panda).replace('<joint armature="0"', '<joint armature="0.2"', 1)
    assert 'armature="0.2"' in mjcf  # a default class: every joint has it
    (tmp_path / "b.xml").write_text(mjcf)
    assert passive_terms(tmp_path / "a.urdf")["panda_joint2"] == {"damping": 0.5,
                                                                  "friction": 0.1,
                                                                  "armature": 0.0}
    assert passive_terms(tmp_path / "b.xml")["panda_joint5"]["armature"] == 0.2
    got = named(diff_files(tmp_path / "a.urdf", tmp_path / "b.xml").lines())
    armature = {(f"joint {k + 1} {n!r}", "armature") for k, n in enumerate(panda.joint_names)}
    assert got == {("joint 2 'panda_joint2'", "damping"),
                   ("joint 2 'panda_joint2'", "friction")} | armature


def test_exit_status(panda, capsys, tmp_path):
    zrp.converters.save_model(panda, tmp_path / "a.urdf")
    zrp.converters.save_model(panda, tmp_path / "a.xml")
    rc, lines = zrp_diff(capsys, tmp_path / "a.urdf", tmp_path / "a.xml")
    assert rc == 0 and lines[0].startswith("same: ")
    rc, lines = zrp_diff(capsys, tmp_path / "a.urdf", tmp_path / "missing.xml")
    assert rc == 2 and len(lines) == 1 and "missing.xml" in lines[0]
    rc, lines = zrp_diff(capsys, tmp_path / "a.urdf", tmp_path / "a.xml", "--tolerance", "-1")
    assert rc == 2 and "--tolerance" in lines[0]
    (tmp_path / "bad.urdf").write_text("<robot")
    rc, lines = zrp_diff(capsys, tmp_path / "a.urdf", tmp_path / "bad.urdf")
    assert rc == 2 and len(lines) == 1 and "bad.urdf" in lines[0]


def test_unobservable_difference_is_called_so(puma):
    """Link 2 turns about joint 1's axis u only: only u^T I u of its inertia is seen, so adding
    a thin rod along u (inertia t (1 - u u^T)) changes no torque, and the line says so."""
    inertia = puma.inertia.copy()
    u = puma.axes[0]
    inertia[0] = inertia[0] + 0.1 * np.trace(inertia[0]) * (np.eye(3) - np.outer(u, u))
    result = diff_arms(puma, puma.replace(inertia=inertia))
    (d,) = result.differences
    assert d.quantity == "inertia" and d.observable is False and d.effect == 0.0
    assert "not observable in the torques" in d.line()


def test_a_prismatic_joint_with_a_distal_collar_against_a_revolute_one(puma):
    """Joint 3 prismatic with a distal collar in one arm, revolute in the other: the joint
    type is named (applying it alone used to carry the collar to a revolute joint, which
    the Arm refuses)."""
    slide = puma.replace(prismatic=np.r_[False, False, True, False, False, False],
                         distal=np.r_[False, False, True, False, False, False])
    for a, b in ((slide, puma), (puma, slide)):
        kinds = {(d.quantity, d.joint) for d in diff_arms(a, b).differences}
        assert ("joint type", 2) in kinds, kinds
