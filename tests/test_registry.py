"""The engine registry: engines by name, a third-party engine through the entry point, and
``--engines``; the file-format table behind ``zrp.load`` / ``zrp.save``."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
from zrp.converters.robots import robot_path
from zrp.validation import registry, validate
from zrp.validation.compare import QUANTITIES
from zrp.validation.quantities import DERIVATIVES
from zrp.validation.report import render_pages

import zrp
from zrp.cli import main

# A third-party engine: Pinocchio under another name, registered by an installed distribution's
# entry point. Its values are Pinocchio's, computed for real; only the registry knows its name.
TWIN = '''
from zrp.validation import pinocchio_engine
from zrp.validation.registry import EngineSpec


def from_arm(arm, *, name, model_name):
    return pinocchio_engine.from_arm(arm, name=name, model_name=model_name)


SPEC = EngineSpec(name="twin", library="Twin", distribution="zrp-twin", from_arm=from_arm,
                  arm_reader="zrp.converters.to_urdf, then Pinocchio (under another name)",
                  tolerances={"forward_dynamics": 1e-8}, tolerance_note="for the test")
'''


def install(where, monkeypatch, dist: str, entry: str) -> None:
    """A distribution ``dist`` 1.0 on sys.path whose entry point in ``zrp.engines`` is
    ``entry`` (``"name = module:attribute"``), as pip would install it."""
    info = where / f"{dist.replace('-', '_')}-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[zrp.engines]\n{entry}\n")
    monkeypatch.syspath_prepend(str(where))
    importlib.invalidate_caches()


@pytest.fixture
def twin(tmp_path, monkeypatch):
    """Install a distribution ``zrp-twin`` whose entry point registers the engine ``twin``."""
    (tmp_path / "twin_engine.py").write_text(TWIN)
    install(tmp_path, monkeypatch, "zrp-twin", "twin = twin_engine:SPEC")
    yield "twin"


def test_builtin_engines():
    usable, _ = registry.engines()
    names = [s.name for s in usable]
    assert names[:3] == ["zrp", "pinocchio", "mujoco"]
    assert registry.get("mujoco").reads("mjcf") and not registry.get("zrp").reads("urdf")
    with pytest.raises(ValueError, match="unknown engine 'nope'; registered: zrp, pinocchio"):
        registry.select(["zrp", "nope"])
    with pytest.raises(ValueError, match="requested twice"):
        registry.select(["zrp", "zrp"])


def test_entry_point_engine_appears_in_the_run_and_the_report(twin):
    run = validate([], states=30, progress=False)
    names = [e.name for e in run.engines]
    assert "twin[puma-type]" in names and twin in run.requested
    info = next(e for e in run.engines if e.kind == "twin")
    import pinocchio

    assert info.version == pinocchio.__version__ and info.library == "Twin"  # what it runs
    # an entry computes the derivatives only when it lists them
    core = [q for q in QUANTITIES if q not in DERIVATIVES]
    assert info.quantities == core
    # compared with every other engine on every quantity both compute (zrp-paper computes
    # three), and it agrees (it is Pinocchio)
    mine = [c for c in run.comparisons if "twin[puma-type]" in (c.engine_a, c.engine_b)]
    assert len(mine) == sum(q in e.quantities for e in run.engines if e.kind != "twin"
                            for q in core) and run.passed
    assert all(c.max_rel < 1e-12 for c in mine if c.pair.startswith("pinocchio")
               or c.pair.endswith("pinocchio[puma-type]"))
    # its tolerance class holds its forward dynamics comparisons, and only those (against
    # engines without a tolerance class of their own)
    exact = [c for c in mine if "pybullet" not in c.pair]
    assert {c.tolerance for c in exact if c.quantity == "forward_dynamics"} == {1e-8}
    assert {c.tolerance for c in exact if c.quantity != "forward_dynamics"} == {1e-9}
    # the worked example's torques
    assert run.worked_example["labels"]["twin"] == "Twin"
    assert run.worked_example["max_rel"]["twin"] < 1e-12
    page = render_pages(run)["index.html"]
    assert "twin[puma-type]" in page and "Twin (" in page  # setup table, figure legend
    assert "forward_dynamics 1e-8 (for the test)" in page
    throughput = page[page.index('id="throughput"'):]
    assert "<th colspan=\"2\">twin</th>" in throughput
    # a run asking for it by name
    run = validate([], states=5, progress=False, worked=False, engines=["zrp", twin])
    assert [e.kind for e in run.engines] == ["zrp", "twin"] and run.passed


def test_engine_passed_through_the_python_api():
    spec = registry.EngineSpec(
        "pin2", "Pinocchio", "pin", registry.get("pinocchio").from_arm, "zrp.converters.to_urdf")
    run = validate([], states=5, progress=False, worked=False, engines=["zrp", spec])
    assert [e.name for e in run.engines] == ["zrp[puma-type]", "pin2[puma-type]"]
    assert run.passed and len(run.comparisons) == len(QUANTITIES) - len(DERIVATIVES)


def test_zrp_engines_lists_them(twin, capsys):
    assert main(["engines"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0].split() == ["engine", "library", "version", "reads", "quantities",
                                "tolerance"]
    assert any(line.split()[:3] == ["mujoco", "MuJoCo", registry.get("mujoco")
                                    .library_version()] for line in lines)
    assert any(line.startswith("twin ") and "forward_dynamics 1e-08" in line for line in lines)


def test_the_papers_method_is_an_engine_of_every_run(tmp_path, capsys):
    """zrp-paper: H and C + g by eqs 39-44 and qdd by LDL^T, listed by ``zrp engines`` and
    compared in a default run against every other engine on forward dynamics, the mass matrix
    and the bias forces (zrp's own engine takes the articulated-body and composite-rigid-body
    recursions for the first two), with no library to install and nothing missing."""
    import json

    assert main(["engines"]) == 0
    row = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("zrp-paper "))
    assert row.split()[:4] == ["zrp-paper", "zrp", zrp.__version__, "-"]
    assert "forward_dynamics, mass_matrix, bias_forces" in row
    spec = registry.get("zrp-paper")
    assert spec.distribution is None and spec.extra is None
    out = tmp_path / "run.json"
    assert main(["validate", "--states", "50", "--json", str(out), "--report",
                 str(tmp_path / "r"), "--no-progress"]) == 0
    capsys.readouterr()
    run = json.loads(out.read_text())
    assert run["verdict"] == "agree" and not run["coverage"]["gaps"]
    others = [e for e in run["coverage"]["requested"] if e != "zrp-paper[puma-type]"]
    for q in spec.quantities:
        mine = {c["engine_a"] for c in run["comparisons"] if c["quantity"] == q
                and c["engine_b"] == "zrp-paper[puma-type]"}
        assert mine == set(others), q  # every other engine, zrp's own included
    # the paper's recursion, not a copy of zrp's: round-off apart from the other recursions
    arm = zrp.examples.puma_type()
    q, qd = np.random.default_rng(1).standard_normal((2, 4, 6))
    tau = np.ones_like(q)
    paper = spec.from_arm(arm, name="zrp-paper", model_name=arm.name)
    mine = registry.get("zrp").from_arm(arm, name="zrp", model_name=arm.name)
    H = paper.mass_matrix(q)
    assert not np.array_equal(H, mine.mass_matrix(q))
    np.testing.assert_allclose(H, mine.mass_matrix(q), rtol=0, atol=1e-14 * np.abs(H).max())
    assert not np.array_equal(paper.forward_dynamics(q, qd, tau), mine.forward_dynamics(q, qd, tau))
    np.testing.assert_array_equal(
        paper.forward_dynamics(q, qd, tau),
        zrp.forward_dynamics(arm.to_si(), q, qd, tau, method="paper"))


def test_validate_names_engines_it_cannot_use(tmp_path, capsys):
    code = main(["validate", "--engines", "zrp,nosuch", "--report", str(tmp_path / "r"),
                 "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "--engines: unknown engine 'nosuch'" in err[0]
    assert not (tmp_path / "r").exists()


def test_broken_entry_point_is_named_not_fatal(tmp_path, monkeypatch):
    install(tmp_path, monkeypatch, "zrp-broken", "broken = no_such_module:SPEC")
    usable, unavailable = registry.engines()
    assert "broken" not in [s.name for s in usable]
    assert "no_such_module" in unavailable["broken"]
    with pytest.raises(ValueError, match="engine 'broken' cannot be used: its entry point"):
        registry.select(["broken"])


# -- file formats by suffix ---------------------------------------------------------------------


def test_load_and_save_every_format_by_suffix(tmp_path):
    ur5 = zrp.load(robot_path("ur5"), base_link="base_link", tip_link="tool0")
    assert ur5.n == 6 and ur5.joint_names[0] == "shoulder_pan_joint"
    for suffix in (".toml", ".urdf", ".xml", ".MJCF"):
        path = tmp_path / f"ur5{suffix}"
        zrp.save(ur5, path)
        back = zrp.load(path)
        np.testing.assert_allclose(back.to_si().inertia, ur5.to_si().inertia, rtol=0,
                                   atol=1e-15)
    with pytest.raises(zrp.ModelError, match=r"arm\.step: unknown file type '\.step'; valid: "
                                             r"\.toml, \.urdf, \.xml, \.mjcf"):
        zrp.load(tmp_path / "arm.step")
    with pytest.raises(zrp.ModelError, match="unknown file type"):
        zrp.save(ur5, tmp_path / "arm.step")
    assert not (tmp_path / "arm.step").exists()
    assert zrp.load(tmp_path / "ur5.toml", tip_link="tool0").tip_link == "tool0"  # its own
    with pytest.raises(zrp.ModelError, match="a ZRP file is one chain, from 'base_link' to "
                                             "'tool0'; it has no tip link 'flange'"):
        zrp.load(tmp_path / "ur5.toml", tip_link="flange")
    with pytest.raises(zrp.ModelError, match="no such file"):
        zrp.load(tmp_path / "nowhere.urdf")


def test_strict_applies_to_every_format(tmp_path):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        arm = zrp.examples.puma_type()
        zrp.save(arm, tmp_path / "puma.urdf")
    with pytest.raises(zrp.ModelError, match="triangle inequality.*strict"):
        zrp.load(tmp_path / "puma.urdf", strict=True)



def test_save_writes_nothing_that_would_not_read_back(tmp_path, monkeypatch):
    """zrp.save reads its text back before the rename, as zrp convert does: a writer that lost
    a value (here the joint limits) leaves no file."""
    import zrp.io

    arm = zrp.examples.puma_type().replace(limits=np.tile([-1.0, 1.0], (6, 1)))
    real = zrp.io.dumps
    monkeypatch.setattr(zrp.io, "dumps", lambda a, *k, **kw: real(a.replace(limits=None)))
    with pytest.raises(zrp.ModelError, match=r"puma\.toml: not written: ZRP that reads back as "
                                             r"another arm"):
        zrp.save(arm, tmp_path / "puma.toml")
    assert list(tmp_path.iterdir()) == []


class LibraryError(Exception):
    """An engine library's own error type (as pybullet.error is)."""


def test_an_engine_whose_library_fails_leaves_the_run_standing():
    """Pinocchio with its inverse dynamics failing in the library's own way: the run goes on
    (comparisons, causes, the worked example), says the engine was not compared on it, and
    is INCOMPLETE, never a traceback."""
    def from_arm(arm, *, name, model_name):
        engine = registry.get("pinocchio").from_arm(arm, name=name, model_name=model_name)

        def inverse_dynamics(q, qd, qdd):
            raise LibraryError("calculateInverseDynamics failed.")

        engine.inverse_dynamics = inverse_dynamics
        return engine

    spec = registry.EngineSpec("failing", "Pinocchio", "pin", from_arm, "zrp.converters.to_urdf")
    mass = zrp.examples.puma_type().mass * 1.01
    run = validate([zrp.examples.puma_type(), zrp.examples.puma_type().replace(
        mass=mass, name="heavier")], states=20, progress=False, engines=["zrp", "mujoco", spec])
    assert run.verdict == "disagree"  # the masses differ, and the engines that ran say so
    gaps = " ".join(run.incomplete)
    assert "failing[puma-type] was not compared on inverse_dynamics" in gaps, gaps
    assert "LibraryError: calculateInverseDynamics failed." in gaps, gaps
    assert any("mass" in c for c in run.causes), run.causes
