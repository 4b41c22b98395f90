"""``zrp validate`` on whole robots: example-robot-data's humanoid and quadrupeds read whole by
every engine's own parser (floating and fixed bases), the whole-robot quantities compared,
``--json``'s ``models``, the coverage of each engine on each quantity, a changed base mass
seen, and an engine that compares chains only left out in the open.

Few states each: the engines agree to round-off on every state, and a change is seen on any.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from test_validate_cli import QUADRUPED
from zrp.converters.robots import robots_dir
from zrp.validation.quantities import CHAIN, DERIVATIVES, ROBOT
from zrp.validation.run import validate

from zrp.cli import main

FILES = {
    "talos": "talos_data/robots/talos_reduced.urdf",
    "solo12": "solo_description/robots/solo12.urdf",
    "go2": "go2_description/urdf/go2.urdf",
}
ENGINES = ("zrp", "pinocchio", "mujoco", "drake")
#: the whole-robot quantities every one of ENGINES computes
COMPARED = tuple(q for q in ROBOT if q not in DERIVATIVES)


def path(name: str) -> str:
    return str(robots_dir() / FILES[name])


def run_cli(tmp_path: Path, *args: str) -> tuple[int, dict]:
    out = tmp_path / "run.json"
    code = main(["validate", *args, "--states", "4", "--report", str(tmp_path / "report"),
                 "--json", str(out), "--no-progress", "--quiet"])
    return code, json.loads(out.read_text()) if out.exists() else {}


@pytest.mark.parametrize(("name", "flag", "nq", "nv"), [
    ("talos", "--floating-base", 39, 38),
    ("solo12", "::floating", 19, 18),
    ("go2", "", 12, 12),
])
def test_whole_robot_agrees(tmp_path, name, flag, nq, nv):
    """The file without a chain is the whole robot; every engine reads it itself and all agree
    on every whole-robot quantity; the JSON's ``models`` gives its sizes and joints."""
    arg = path(name) + (flag if flag.startswith("::") else "")
    extra = [flag] if flag.startswith("--") else []
    code, summary = run_cli(tmp_path, arg, *extra, "--engines", ",".join(ENGINES))
    assert code == 0, summary.get("incomplete")
    [model] = summary["models"]
    assert (model["nq"], model["nv"], model["floating_base"], model["whole"]) == (
        nq, nv, nq != nv, True)
    assert model["path"] == path(name) and len(model["joints"]) == nv - 6 * (nq != nv)
    compared = summary["coverage"]["compared"]
    for q in COMPARED:
        assert sorted(compared[q]) == sorted(f"{e}[{Path(path(name)).name}]" for e in ENGINES), q
    assert not set(compared) & {"hand_pose", "hand_jacobian"}
    assert {c["quantity"] for c in summary["comparisons"]} == set(COMPARED)
    assert all(c["max_rel"] < 1e-12 for c in summary["comparisons"])


def test_changed_base_mass_is_seen(tmp_path):
    """Two descriptions of solo12, one with its base 1 kg heavier: the whole-robot dynamics
    disagree across the files (the base link's mass moves every effort, the mass centre and the
    momentum, no frame), each file's engines agree among themselves, and no wrong cause is
    named."""
    text = Path(path("solo12")).read_text()
    heavier, k = re.subn(r'(<link name="base_link">.*?<mass value=")([0-9.eE+-]+)',
                         lambda m: m.group(1) + repr(float(m.group(2)) + 1.0), text, count=1,
                         flags=re.S)
    assert k == 1
    changed = tmp_path / "solo12_heavy.urdf"
    changed.write_text(heavier)
    code, summary = run_cli(tmp_path, path("solo12"), str(changed), "--floating-base",
                               "--engines", "zrp,pinocchio")
    assert code == 1
    across = {c["quantity"] for c in summary["comparisons"]
              if " vs " in c["model"] and not c["passed"]}
    assert {"inverse_dynamics", "mass_matrix", "bias_forces", "center_of_mass",
            "centroidal_momentum_matrix"} <= across
    assert "frame_poses" not in across and "frame_jacobians" not in across
    assert all(c["passed"] for c in summary["comparisons"] if " vs " not in c["model"])
    [cause] = summary["causes"]  # none named, and said to be not looked for
    assert cause.startswith("cause: not found: ") and "not looked for" in cause


def test_chain_only_engine_left_out_in_the_open():
    """An engine without a whole-robot adapter (iDynTree's compares chains) is not built for
    a whole robot: a note says so and the coverage lists it as a gap on every quantity (the
    run is incomplete unless it is allowed missing)."""
    engines = ["zrp", "mujoco", "idyntree"]
    run = validate([path("solo12")], states=2, progress=False, floating_base=True,
                   engines=engines)
    assert run.exit_code == 3
    assert any("idyntree[solo12.urdf]: NOT COMPARED (whole robot)" in n
               for n in run.models[0].notes)
    assert any(g.engine == "idyntree[solo12.urdf]" for g in run.coverage.gaps)
    assert "idyntree[solo12.urdf]" not in run.coverage.compared["inverse_dynamics"]
    allowed = validate([path("solo12")], states=2, progress=False, floating_base=True,
                       engines=engines, allow_missing=["idyntree"])
    assert allowed.exit_code == 0


def test_chain_of_a_tree_is_compared_as_before(tmp_path):
    """``PATH::BASE..TIP`` still compares that chain, with the chain's quantities; a floating
    base with a chain is bad input."""
    code, summary = run_cli(tmp_path, path("solo12") + "::base_link..FL_FOOT",
                               "--engines", "zrp,pinocchio")
    assert code == 0
    assert {c["quantity"] for c in summary["comparisons"]} <= set(CHAIN)
    assert "hand_pose" in {c["quantity"] for c in summary["comparisons"]}
    assert summary["models"][0]["whole"] is False
    assert main(["validate", path("solo12") + "::base_link..FL_FOOT", "--floating-base",
                 "--report", str(tmp_path / "r2"), "--no-progress", "--quiet"]) == 2


def test_mjcf_tree_without_a_chain_is_the_whole_robot(tmp_path):
    """An MJCF tree without a chain (once "ambiguous tip") is the whole robot; its free joint
    is the floating base, read as such by Pinocchio's and MuJoCo's own MJCF parsers."""
    path = tmp_path / "quad.xml"
    path.write_text(QUADRUPED)
    code, summary = run_cli(tmp_path, str(path), "--engines", ",".join(ENGINES))
    assert code == 0, summary.get("incomplete")
    [model] = summary["models"]
    assert (model["nq"], model["nv"], model["floating_base"]) == (11, 10, True)


def test_whole_robot_on_dask_workers_is_the_run_of_one_process():
    """A whole-robot run of two chunks on two workers: the workers read the robot as the run
    does (its floating base, its shared frames), so the results are the single process's."""
    from zrp.validation.states import CHUNK

    kw = {"states": CHUNK + 2, "progress": False, "floating_base": True,
          "engines": ["zrp", "pinocchio"]}
    one = validate([path("solo12")], workers=1, **kw)
    two = validate([path("solo12")], workers=2, **kw)
    assert one.exit_code == two.exit_code == 0
    assert [(c.quantity, c.max_rel, c.worst_index) for c in one.comparisons] == [
        (c.quantity, c.max_rel, c.worst_index) for c in two.comparisons]
