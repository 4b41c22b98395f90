"""zrp.testing and the pytest plugin, as a robot-description repository uses them: a test file
in a temporary project, run by pytest in a subprocess (pytester; in its own process, since an
in-process run unloads the modules it imported, and Pinocchio's extension aborts when imported
again)."""

from __future__ import annotations

import sys
import warnings
from importlib.metadata import entry_points
from pathlib import Path

import pytest

import zrp
from zrp.testing import assert_dynamics_agree

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

# States per run: a 1% mass change shows on every state, so a few suffice.
STATES = 100
# The mass of link 3 (the upper arm) is changed by this factor.
MASS_FACTOR = 1.01

TEST_FILE = """
def test_descriptions_agree(zrp_agree):
    zrp_agree("arm.toml", "other.toml", states={states}, engines=["zrp", "pinocchio", "mujoco"])
"""


def _plugin_args() -> list[str]:
    """Load the plugin by name where zrp's installed metadata does not register it yet (an
    editable install older than the entry point); an install from pyproject.toml does."""
    installed = any(e.value == "zrp.pytest_plugin" for e in entry_points(group="pytest11"))
    return [] if installed else ["-p", "zrp.pytest_plugin"]


def _project(pytester: pytest.Pytester, factor: float) -> None:
    arm = zrp.examples.puma_type()
    mass = arm.mass.copy()
    mass[1] *= factor
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", zrp.NonPhysicalInertiaWarning)  # Table 2's link 4
        zrp.dump(arm, pytester.path / "arm.toml")
        zrp.dump(arm.replace(mass=mass), pytester.path / "other.toml")
    pytester.makepyfile(test_arm=TEST_FILE.format(states=STATES))


def test_plugin_is_registered_as_a_pytest11_entry_point():
    pyproject = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    assert pyproject["project"]["entry-points"]["pytest11"] == {"zrp": "zrp.pytest_plugin"}


def test_matching_descriptions_pass_and_write_the_report(pytester):
    _project(pytester, 1.0)
    result = pytester.runpytest_subprocess(*_plugin_args(), "--zrp-report", "reports", "-p",
                                "no:cacheprovider")
    result.assert_outcomes(passed=1)
    report = pytester.path / "reports" / "test_descriptions_agree"
    assert (report / "index.html").is_file() and (report / "run.json").is_file()
    result.stdout.fnmatch_lines(["zrp: reports in reports"])
    # passed because the engines agreed, all of them, on everything: the same 120
    # comparisons the 1% mass change below fails 54 of
    from zrp.validation.compare import ValidationRun

    run = ValidationRun.from_json((report / "run.json").read_text())
    assert run.verdict == "agree" and len(run.comparisons) == 120 and not run.incomplete
    assert sorted({e.kind for e in run.engines}) == ["mujoco", "pinocchio", "zrp"]


def test_a_one_percent_mass_change_fails_naming_the_quantities(pytester):
    _project(pytester, MASS_FACTOR)
    result = pytester.runpytest_subprocess(*_plugin_args(), "-p", "no:cacheprovider")
    result.assert_outcomes(failed=1)
    # the digest is the message: the dynamic quantities disagree, the kinematic ones agree
    result.stdout.fnmatch_lines([
        "*inverse_dynamics  *DISAGREE  arm.toml, other.toml: 6 pairs agree*; "
        "arm.toml vs other.toml: 9 of 9 pairs disagree*",
        "*hand_pose  *agree *",
        "*forward_dynamics_derivatives  DISAGREE  *",
        "*disagree: mass_matrix: * on model arm.toml vs other.toml*worst state: seed 0*",
        "*54 of 120 comparisons disagree",
    ])
    assert not (pytester.path / "reports").exists()


def test_assert_dynamics_agree_on_chosen_engines():
    run = assert_dynamics_agree(states=50, engines=["zrp", "pinocchio"])
    assert {e.name for e in run.engines} == {"zrp[puma-type]", "pinocchio[puma-type]"}
    assert len(run.comparisons) == 8 and run.passed  # the derivatives too: both compute them
    with pytest.raises(ValueError, match="unknown engine 'nosuch'"):
        assert_dynamics_agree(states=5, engines=["nosuch"])
