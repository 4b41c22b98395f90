"""``zrp survey``: the chains found in real and hand-written files, a survey on a real Dask
cluster, its index page in headless Chromium."""

from __future__ import annotations

import json
from pathlib import Path

import browser
import pytest
from zrp.converters.robots import robot_path, robots_dir
from zrp.validation.compare import ValidationRun
from zrp.validation.survey import ChainResult, ChainSpec, Survey, file_chains

from zrp.cli import main

# States per chain in the survey test: the verdicts here do not depend on the count.
STATES = 30
# Workers of the test's LocalCluster (the machine has two cores).
WORKERS = 2
# The engines of the survey tests (the rows below name them; every installed one is the default)
ENGINES = "zrp,pinocchio,mujoco"
# MuJoCo's URDF importer refuses this file's <mujoco> extension element
FINGER = Path(__file__).parent / "data" / "mujoco_extension.urdf"


def _inertial(mass: float = 1.0) -> str:
    return (f'<inertial><origin xyz="0.05 0 0"/><mass value="{mass}"/>'
            '<inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>')


def _joint(name: str, parent: str, child: str, xyz: str, axis: str = "0 0 1",
           kind: str = "revolute") -> str:
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}"/><axis xyz="{axis}"/>'
            '<limit lower="-2" upper="2" effort="1" velocity="1"/></joint>')


# An arm with a two-fingered hand: base -> shoulder -> elbow -> palm, two fingers of two joints
# from the palm; an IMU fixed to the upper arm, a flange and a TCP fixed to the palm.
HAND = ("<robot name='hand'><link name='base'>" + _inertial(5) + "</link>"
        + "".join(f"<link name='{n}'>{_inertial()}</link>"
                  for n in ("upper", "fore", "palm", "f1a", "f1b", "f2a", "f2b"))
        + "<link name='imu'/><link name='flange'/><link name='tcp'/>"
        + "<link name='f1_tip'/><link name='f2_tip'/>"
        + _joint("shoulder", "base", "upper", "0 0 0.2")
        + _joint("elbow", "upper", "fore", "0 0 0.4", "0 1 0")
        + _joint("wrist", "fore", "palm", "0.3 0 0", "1 0 0")
        + _joint("imu_mount", "upper", "imu", "0 0 0.1", kind="fixed")
        + _joint("flange_mount", "palm", "flange", "0.1 0 0", kind="fixed")
        + _joint("tcp_mount", "flange", "tcp", "0.05 0 0", kind="fixed")
        + _joint("f1_base", "palm", "f1a", "0.1 0.02 0", "0 1 0")
        + _joint("f1_mid", "f1a", "f1b", "0.05 0 0", "0 1 0")
        + _joint("f1_tip_mount", "f1b", "f1_tip", "0.03 0 0", kind="fixed")
        + _joint("f2_base", "palm", "f2a", "0.1 -0.02 0", "0 1 0")
        + _joint("f2_mid", "f2a", "f2b", "0.05 0 0", "0 1 0")
        + _joint("f2_tip_mount", "f2b", "f2_tip", "0.03 0 0", kind="fixed")
        + "</robot>")


def _chains(path) -> list[tuple[str, str, int]]:
    return [(c.base, c.tip, len(c.joints)) for c in file_chains(Path(path))]


def test_chains_arm_to_palm_and_each_finger_from_the_palm(tmp_path):
    path = tmp_path / "hand.urdf"
    path.write_text(HAND)
    # the palm is where two branches with moving joints split; the IMU, flange and TCP are
    # fixed frames, one chain each way; the palm itself ends the arm's chain
    assert _chains(path) == [("base", "palm", 3), ("palm", "f1_tip", 2), ("palm", "f2_tip", 2)]
    assert file_chains(path)[1].joints == ("f1_base", "f1_mid")


def test_chains_of_real_robots():
    home = robots_dir()
    # each leg from the trunk
    assert _chains(home / "go1_description/urdf/go1.urdf") == [
        ("trunk", f"{leg}_foot", 3) for leg in ("FR", "FL", "RR", "RL")]
    # each finger from the palm
    assert _chains(home / "allegro_hand_description/urdf/allegro_right_hand.urdf") == [
        ("palm_link", f"link_{k}.0_tip", 4) for k in (3, 7, 11, 15)]
    # the end effector from the root, the leaf named as a tool (ee_link is also a leaf there)
    assert _chains(robot_path("ur5")) == [("world", "tool0", 6)]
    # the Panda's TCP (fingers locked) and, past the hand, the one finger that mimics no other
    assert _chains(robot_path("panda")) == [("panda_link0", "panda_hand_tcp", 7),
                                            ("panda_link0", "panda_leftfinger", 8)]
    # a humanoid: legs from the pelvis, the waist, arms and head from the torso
    assert _chains(home / "simple_humanoid_description/urdf/simple_humanoid.urdf") == [
        ("BODY", "torso", 3), ("BODY", "r_ankle", 6), ("BODY", "l_ankle", 6),
        ("torso", "r_wrist", 7), ("torso", "l_wrist", 7)]
    # a file zrp cannot read (ur3.urdf: an empty <robot>) is one chain, refused with the
    # reader's message
    (bad,) = file_chains(home / "ur_description/urdf/ur3.urdf")
    assert bad.base is None and "no <link>" in bad.error and not bad.empty
    # a drone (rotors fixed to the body): it reads, but there is nothing to compare
    (drone,) = file_chains(home / "hector_description/robots/quadrotor_base.urdf")
    assert drone.base is None and drone.empty
    assert drone.error.endswith("quadrotor_base.urdf: no moving joint, so no chain to compare")


def test_survey_verdict_precedence():
    def survey(*verdicts):
        return Survey([ChainResult(ChainSpec("a.urdf", "b", "t"), v) for v in verdicts],
                      1.0, 1, 10, 0, 1e-9)

    assert survey("agree", "agree").exit_code == 0
    assert survey("agree", "incomplete").exit_code == 3
    assert survey("agree", "refused").exit_code == 3  # a chain not compared is not agree
    assert survey("refused", "disagree", "incomplete").exit_code == 1
    assert survey().exit_code == 3
    # a file with no moving joint is listed but misses no comparison; nothing compared at all
    # is incomplete
    assert survey("agree", "empty").exit_code == 0
    assert survey("empty", "incomplete").exit_code == 3
    assert survey("empty").exit_code == 3


@pytest.fixture(scope="module")
def surveyed(tmp_path_factory):
    """A survey of a folder (the hand and a malformed file), the UR5 of
    example-robot-data (MuJoCo refuses a body of its chain), on a LocalCluster of two worker
    processes."""
    import contextlib
    import io

    folder = tmp_path_factory.mktemp("robots")
    (folder / "hand.urdf").write_text(HAND)
    (folder / "broken.urdf").write_text("<robot name='x'><link name='a'>")
    # a drone: rotors fixed to the body, no moving joint
    (folder / "drone.urdf").write_text(
        "<robot name='drone'><link name='body'>" + _inertial() + "</link>"
        "<link name='rotor'>" + _inertial(0.1) + "</link>"
        + _joint("fix", "body", "rotor", "0.2 0 0", kind="fixed") + "</robot>")
    (folder / "notes.txt").write_text("not a model")
    out = tmp_path_factory.mktemp("survey")
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = main(["survey", str(folder), str(robot_path("ur5")), str(FINGER), "--out", str(out),
                     "--states", str(STATES), "--workers", str(WORKERS), "--engines", ENGINES,
                     "--no-progress"])
    return code, stdout.getvalue(), out, folder


def test_survey_rows_verdicts_links_and_exit_code(surveyed):
    code, text, out, folder = surveyed
    # incomplete (MuJoCo refuses mujoco_extension.urdf) and refused (the broken file): exit 3;
    # the drone is listed with nothing to check
    assert code == 3, text
    lines = text.strip().splitlines()
    assert lines[-2].startswith("survey: 7 chains in 5 files: 4 agree, 1 INCOMPLETE, "
                                "1 refused, 1 nothing to check (")
    gap = ("INCOMPLETE: mujoco_extension.urdf: base -> tip: mujoco[mujoco_extension.urdf] "
           "was not compared")
    assert any(x.startswith(gap) for x in lines), text
    assert any(x.startswith("refused: broken.urdf: ") for x in lines), text
    empty = "drone.urdf: no moving joint, so no chain to compare"
    assert any(x.startswith("nothing to check: drone.urdf: ") and x.endswith(empty)
               for x in lines), text

    data = json.loads((out / "survey.json").read_text())
    assert data["verdict"] == "incomplete" and len(data["chains"]) == 7
    assert data["counts"] == {"agree": 4, "disagree": 0, "incomplete": 1, "refused": 1,
                              "empty": 1}

    _require_chromium()
    root = browser.parse(browser.dump_dom(out / "index.html"))
    assert "INCOMPLETE" in root.find("p", class_="banner").text()
    rows = root.find("table", class_="chains").find("tbody").find_all("tr")
    got = {}
    for r in rows:
        cells = r.find_all("td")
        got[(Path(cells[0].text()).name, cells[1].text().strip())] = r
    verdicts = {k: r.find("td", class_="verdict").text() for k, r in got.items()}
    assert verdicts == {
        ("broken.urdf", "\u2014"): "\u2717 refused",
        ("drone.urdf", "\u2014"): "\u2013 nothing to check",
        ("hand.urdf", "base \u2192 palm 3 joints"): "\u2713 agree",
        ("hand.urdf", "palm \u2192 f1_tip 2 joints"): "\u2713 agree",
        ("hand.urdf", "palm \u2192 f2_tip 2 joints"): "\u2713 agree",
        ("mujoco_extension.urdf", "base \u2192 tip 2 joints"): "? INCOMPLETE",
        ("ur5_robot.urdf", "world \u2192 tool0 6 joints"): "\u2713 agree",
    }
    for key, r in got.items():
        cells = r.find_all("td")
        engines = cells[4].text()
        links = [a.attrs["href"] for a in r.find_all("a")]
        if key[0] in ("broken.urdf", "drone.urdf"):
            assert engines == "none" and links == []
            assert key[0] in cells[6].text()
            continue
        assert engines == ("zrp, pinocchio" if key[0] == "mujoco_extension.urdf"
                           else "zrp, pinocchio, mujoco"), key
        # the worst error is a number, the link leads to the chain's own report and run.json
        assert cells[3].text() != "\u2014"
        (link,) = links
        page = out / link
        assert page.is_file(), link
        run = ValidationRun.from_json((page.parent / "run.json").read_text())
        assert run.verdict == ("incomplete" if key[0] == "mujoco_extension.urdf" else "agree")
        assert run.states == STATES
        for w in run.models[0].warnings:
            assert w in cells[5].text()
        if key[0] == "mujoco_extension.urdf":
            assert "mujoco[mujoco_extension.urdf] was not compared" in cells[6].text()
    # a chain's page renders too, with the verdict the index gave it
    ur5 = next(r for k, r in got.items() if k[0] == "ur5_robot.urdf")
    page = browser.parse(browser.dump_dom(out / ur5.find("a").attrs["href"]))
    assert "AGREE" in page.find("p", class_="banner").text()
    assert any(a.attrs.get("href", "").endswith("index.html") for a in page.find_all("a"))
    # no scripts, nothing remote
    assert not root.find_all("script")
    assert all(not a.attrs.get("href", "").startswith("http") for a in root.find_all("a"))


def test_survey_bad_input_exits_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    for args in (["--out", str(out)], [str(tmp_path / "nowhere.urdf"), "--out", str(out)],
                 [str(tmp_path), "--out", str(out)], ["--robots", "example-robot-data",
                                                      "--out", str(out), "--states", "0"]):
        code = main(["survey", *args, "--no-progress"])
        captured = capsys.readouterr()
        assert code == 2 and captured.out == "", args
        (line,) = captured.err.strip().splitlines()
        assert line.startswith("zrp survey: error: ")
        assert not out.exists()


def _require_chromium() -> None:
    try:
        browser.find_chromium()
    except browser.BrowserMissing as exc:
        pytest.fail(str(exc), pytrace=False)


def test_survey_on_an_existing_scheduler(tmp_path, capsys):
    """--scheduler sends the chains to a running Dask cluster (here one in this process); a ZRP
    file is one chain, the arm itself; the engines are those zrp's own dependencies install
    (zrp, Pinocchio, MuJoCo and the paper's method) unless named."""
    from distributed import LocalCluster

    import zrp

    arm = tmp_path / "puma.toml"
    zrp.dump(zrp.examples.puma_type(), arm)
    out = tmp_path / "out"
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=":0") as cluster:
        code = main(["survey", str(arm), "--out", str(out), "--states", str(STATES),
                     "--scheduler", cluster.scheduler_address, "--no-progress"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert text.splitlines()[-2].startswith("survey: 1 chain in 1 file: 1 agree (")
    data = json.loads((out / "survey.json").read_text())
    (row,) = data["chains"]
    assert row["verdict"] == "agree" and row["spec"]["base"] is None
    assert row["engines"] == ["zrp", "pinocchio", "mujoco", "zrp-paper"]
    run = ValidationRun.from_json((out / row["report"]).with_name("run.json").read_text())
    assert run.models[0].name == "puma.toml" and run.verdict == "agree"


def test_survey_names_every_engine_it_compared(tmp_path, capsys):
    """--engines with Drake, which computes no derivatives: its row still names it (it was
    compared on everything it computes), as the run's own coverage says."""
    out = tmp_path / "out"
    code = main(["survey", str(robot_path("ur5")), "--out", str(out), "--states", str(STATES),
                 "--workers", "1", "--engines", "zrp,pinocchio,drake", "--no-progress"])
    text = capsys.readouterr().out
    assert code == 0, text
    (row,) = json.loads((out / "survey.json").read_text())["chains"]
    assert row["engines"] == ["zrp", "pinocchio", "drake"] and row["missing"] == []
    run = ValidationRun.from_json((out / row["report"]).with_name("run.json").read_text())
    assert any(e.startswith("drake") for e in run.coverage.compared["mass_matrix"])
    assert not any(e.startswith("drake")
                   for e in run.coverage.compared["inverse_dynamics_derivatives"])
