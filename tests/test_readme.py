"""The README's examples are literally true."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np

import zrp

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_python_api_block_runs_and_its_comments_hold():
    block = _blocks("python")[0]
    env: dict = {}
    exec(compile(block, "README.md", "exec"), env)
    np.testing.assert_allclose(env["p"], [17.0, 10.0, -22.0], atol=1e-12)
    np.testing.assert_allclose(env["R"], np.eye(3), atol=1e-12)
    assert env["J"].shape == (6, 6) and env["H"].shape == (1000, 6, 6)
    assert env["tau"].shape == (6,)


def test_third_party_engine_example_is_a_working_engine():
    """The README's third-party engine module, as written, compared with zrp in a run."""
    from zrp.validation import validate

    (block,) = re.findall(r"<!-- engine-example -->\n```python\n(.*?)```", README, flags=re.S)
    env: dict = {}
    exec(compile(block, "README.md", "exec"), env)
    run = validate([], states=5, progress=False, worked=False, engines=["zrp", env["SPEC"]])
    assert [e.kind for e in run.engines] == ["zrp", "rnea"]
    assert sorted(c.quantity for c in run.comparisons) == [
        "bias_forces", "inverse_dynamics", "mass_matrix"]
    assert not run.failures
    # the quantities only zrp computed were checked against nothing: incomplete, not agree
    assert run.verdict == "incomplete" and run.incomplete == [
        "only 1 engine compared on forward_dynamics, hand_pose, hand_jacobian "
        "(zrp[puma-type]): at least two are needed"]


def test_file_format_block_is_the_shipped_arm():
    """The TOML shown in the README loads, and its joints equal the shipped file's first two."""
    (block,) = _blocks("toml")
    shown = zrp.loads(block)
    shipped = zrp.examples.puma_type()
    assert shown.n == 2
    for field in ("axes", "c", "d", "mass", "inertia"):
        np.testing.assert_array_equal(getattr(shown, field), getattr(shipped, field)[:2])
    np.testing.assert_array_equal(shown.gravity, shipped.gravity)
    np.testing.assert_array_equal(shown.hand_axial, shipped.hand_axial)


def test_quick_start_is_two_commands_and_ci_runs_the_second():
    commands = [line for block in _blocks("bash") for line in block.splitlines()
                if line.strip() and not line.startswith("#")]
    assert len(commands) == 2
    assert commands[0].endswith("zrp validate")
    assert commands[1].endswith("pytest")
    assert "README.md" in (ROOT / ".ci" / "run").read_text()


def test_every_command_in_the_readme_table_exists():
    out = subprocess.run([sys.executable, "-m", "zrp.cli", "--help"], capture_output=True,
                         text=True, check=True).stdout
    for command in re.findall(r"^\| `zrp (\w+)", README, flags=re.M):
        assert command in out, command


def test_whole_robot_block_runs_and_its_comments_hold():
    """The README's whole-robot example, on example-robot-data's talos_reduced."""
    import warnings

    (block,) = re.findall(r"<!-- robot-example -->\n```python\n(.*?)```", README, flags=re.S)
    env: dict = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the file's own notes (massless links, mimic joints)
        exec(compile(block, "README.md", "exec"), env)
    robot = env["robot"]
    assert (robot.nq, robot.nv, robot.floating) == (39, 38, True)
    assert env["tau"].shape == (38,) and env["H"].shape == (38, 38)
    assert env["J"].shape == (6, 38) and env["Ag"].shape == (6, 38)
    # held at rest: the base carries the whole weight, and nothing accelerates under it
    np.testing.assert_allclose(env["tau"][:3], -robot.total_mass() * robot.gravity, rtol=1e-12)
    np.testing.assert_allclose(env["qdd"], 0.0, atol=1e-9)


def test_every_subpackage_is_installed():
    """pyproject.toml lists every package of the source tree (``pip install .`` installs only
    those: a new subpackage left out imports from a checkout and fails once installed)."""
    from zrp.io import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(project["packages"])
    mapped = {name: ROOT / path for name, path in project["package-dir"].items()}
    found = {".".join(p.relative_to(ROOT).parent.parts) for p in (ROOT / "zrp").rglob("__init__.py")
             if "__pycache__" not in p.parts}
    for name, path in mapped.items():
        found |= {".".join((name, *p.relative_to(path).parent.parts)).rstrip(".")
                  for p in path.rglob("__init__.py") if "__pycache__" not in p.parts}
    assert found <= listed, f"not installed: {sorted(found - listed)}"
