"""Outputs are whole or absent, never written onto an input (zrp.files and its callers)."""

from __future__ import annotations

import json
import os
import re
import signal
import stat
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest
import zrp.converters

import zrp
from zrp import files
from zrp.cli import main

PUMA = Path(zrp.examples.__file__).parent / "puma_type.toml"


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


# -- one file ------------------------------------------------------------------------------


def test_new_outputs_follow_the_umask_and_replaced_ones_keep_their_mode(tmp_path, capsys,
                                                                       umask_022):
    out = tmp_path / "puma.urdf"
    assert main(["convert", str(PUMA), str(out)]) == 0
    assert _mode(out) == 0o644  # mkstemp would make it 0600
    out.chmod(0o640)
    assert main(["convert", str(PUMA), str(out)]) == 0
    assert _mode(out) == 0o640
    os.umask(0o077)
    files.write_atomically(tmp_path / "private.txt", "x")
    assert _mode(tmp_path / "private.txt") == 0o600
    capsys.readouterr()


@pytest.mark.parametrize("length", [242, 250, 255])
def test_long_output_names_work(tmp_path, capsys, length):
    out = tmp_path / ("a" * (length - len(".urdf")) + ".urdf")
    assert main(["convert", str(PUMA), str(out)]) == 0
    assert out.read_text().startswith("<?xml")
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]
    capsys.readouterr()


def test_too_long_a_name_is_reported_under_its_own_name(tmp_path, capsys):
    out = tmp_path / ("a" * 260 + ".toml")
    assert main(["convert", str(PUMA), str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "File name too long" in err
    assert "a" * 260 in err and ".tmp" not in err and ".zrp-" not in err
    assert list(tmp_path.iterdir()) == []


# -- writing onto an input -------------------------------------------------------------------


@pytest.mark.parametrize("how", ["same", "symlink", "hardlink", "dotted"])
@pytest.mark.parametrize("suffix", [".toml", ".urdf"])
def test_convert_onto_its_input_is_refused_and_the_input_unchanged(tmp_path, capsys, how,
                                                                   suffix):
    src = tmp_path / f"arm{suffix}"
    puma = zrp.examples.puma_type()
    text = PUMA.read_text() if suffix == ".toml" else zrp.converters.to_urdf(puma)
    src.write_text("# vendor comment\n" + text if suffix == ".toml" else text + "<!-- c -->")
    before = src.read_bytes()
    dst = {"same": src, "symlink": tmp_path / f"link{suffix}",
           "hardlink": tmp_path / f"hard{suffix}", "dotted": tmp_path / "." / src.name}[how]
    if how == "symlink":
        dst.symlink_to(src)
    elif how == "hardlink":
        os.link(src, dst)
    code = main(["convert", str(src), str(dst)])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and f"is the input {src}" in err
    assert src.read_bytes() == before


def test_an_existing_output_that_is_not_an_input_is_replaced(tmp_path, capsys):
    out = tmp_path / "out.toml"
    out.write_text("old")
    assert main(["convert", str(PUMA), str(out)]) == 0
    with pytest.warns(zrp.NonPhysicalInertiaWarning):
        assert zrp.load(out).isclose(zrp.examples.puma_type())
    capsys.readouterr()


def test_simulate_onto_its_input_is_refused(tmp_path, capsys):
    src = tmp_path / "arm.toml"
    src.write_bytes(PUMA.read_bytes())
    link = tmp_path / "arm.csv"
    link.symlink_to(src)
    code = main(["simulate", str(src), "--t-end", "0.01", "--dt", "0.001", "--out", str(link),
                 "--no-progress"])
    assert code == 2 and "is the input" in capsys.readouterr().err
    assert src.read_bytes() == PUMA.read_bytes()


# -- several files in a shared directory -----------------------------------------------------


def test_sigint_during_the_renames_leaves_every_example_output(tmp_path, capsys, monkeypatch):
    """A SIGINT right after the first rename used to leave trajectory.csv alone."""
    import zrp.example as module

    real_replace = os.replace
    calls = {"n": 0}

    def replace_then_interrupt(src, dst):
        real_replace(src, dst)
        if Path(dst).parent == out:  # not numba's cache files
            calls["n"] += 1
            if calls["n"] == 1:
                os.kill(os.getpid(), signal.SIGINT)

    out = tmp_path / "out"
    monkeypatch.setattr(module.os, "replace", replace_then_interrupt)
    assert main(["example", "--out", str(out)]) == 130
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted([module.CSV_NAME, *module.FIGURES])
    capsys.readouterr()


def test_a_failed_rename_puts_the_earlier_files_back(tmp_path, monkeypatch):
    (tmp_path / "a.txt").write_text("old a")
    (tmp_path / "b.txt").write_text("old b")
    real_replace = os.replace

    def failing_replace(src, dst):
        if Path(dst).name == "b.txt":
            raise OSError(28, "No space left on device")
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(OSError, match="No space left") as info:
        files.write_files(tmp_path, {"a.txt": "new a", "b.txt": "new b", "c.txt": "new c"})
    assert info.value.filename == str(tmp_path / "b.txt")
    monkeypatch.undo()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]
    assert (tmp_path / "a.txt").read_text() == "old a"


# -- the report directory --------------------------------------------------------------------


def _snapshot(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


def test_replacing_a_report_clears_stale_pages_and_keeps_other_files(tmp_path, umask_022):
    report = tmp_path / "r"
    report.mkdir()
    for name in ("index.html", "other-model.html", "run.json"):
        (report / name).write_text("stale")
    (report / "README.md").write_text("mine")
    files.replace_directory(report, {"index.html": "new", "run.json": "{}"})
    assert _snapshot(report) == {"README.md": b"mine", "index.html": b"new", "run.json": b"{}"}
    assert _mode(report) == 0o755 and _mode(report / "index.html") == 0o644
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]  # no sibling left behind


def test_a_killed_runs_leftovers_are_removed_an_hour_later(tmp_path):
    report = tmp_path / "report"
    stale, fresh = tmp_path / ".report.old1.zrp-new", tmp_path / ".report.now1.zrp-new"
    for d in (stale, fresh):
        d.mkdir()
        (d / "index.html").write_text("x")
    old = time.time() - files.ABANDONED_AFTER_S - 60
    os.utime(stale, (old, old))
    files.replace_directory(report, {"index.html": "new"})
    assert sorted(p.name for p in tmp_path.iterdir()) == [fresh.name, "report"]


_KILL_AT = textwrap.dedent("""
    import json, os, sys
    import zrp.files as f
    kill_at, target, blob = int(sys.argv[1]), sys.argv[2], sys.argv[3]
    count = [0]
    def step(name, real):
        def wrapped(*args, **kwargs):
            count[0] += 1
            if count[0] == kill_at:
                os._exit(9)
            out = real(*args, **kwargs)
            count[0] += 1
            if count[0] == kill_at:
                os._exit(9)
            return out
        setattr(f, name, wrapped)
    for name in ("_create", "_keep", "_swap_in"):
        step(name, getattr(f, name))
    step("replace_directory", f.replace_directory)  # the last step: after removing the old
    with open(blob) as fh:
        f.replace_directory(target, json.load(fh))
    print(count[0])
""")


def test_a_kill_at_any_write_leaves_the_old_report_or_the_new_one(tmp_path):
    report = tmp_path / "report"
    old = {"index.html": "old index " * 1000, "a.html": "old a", "run.json": '{"seed": 11}'}
    new = {"index.html": "new index " * 1000, "b.html": "new b", "run.json": '{"seed": 22}'}
    blob = tmp_path / "new.json"
    blob.write_text(json.dumps(new))
    script = [sys.executable, "-c", _KILL_AT]
    outcomes = set()
    for kill_at in range(1, 40):
        files.replace_directory(report, old)
        (report / "README.md").write_text("kept")
        proc = subprocess.run([*script, str(kill_at), str(report), str(blob)],
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode in (0, 9), proc.stderr
        seen = {k: v.decode() for k, v in _snapshot(report).items()}
        assert seen in ({**old, "README.md": "kept"}, {**new, "README.md": "kept"}), kill_at
        outcomes.add(seen["run.json"])
        if proc.returncode == 0:
            break
    assert proc.returncode == 0 and kill_at > 5  # every step was interrupted once
    assert outcomes == {old["run.json"], new["run.json"]}


_WRITER = textwrap.dedent("""
    import sys
    import zrp.files as f
    target, seed = sys.argv[1], sys.argv[2]
    for i in range(40):
        tag = f"{seed}-{i}"
        f.replace_directory(target, {"index.html": f"seed {tag} " * 5000,
                                     "model.html": f"seed {tag}", "run.json": f"{tag}"})
""")


def test_concurrent_writers_never_mix_their_reports(tmp_path):
    report = tmp_path / "report"
    files.replace_directory(report, {"index.html": "seed 0-0 ", "model.html": "seed 0-0",
                                     "run.json": "0-0"})
    writers = [subprocess.Popen([sys.executable, "-c", _WRITER, str(report), seed])
               for seed in ("11", "22")]
    mixed: list[str] = []
    done = threading.Event()

    def read(name: str, fd: int) -> str:
        with open(name, opener=lambda path, flags: os.open(path, flags, dir_fd=fd)) as fh:
            return fh.read()

    def watch():
        while not done.is_set():
            try:  # one directory, pinned by its descriptor: one report
                fd = os.open(report, os.O_RDONLY | os.O_DIRECTORY)
            except FileNotFoundError:
                mixed.append("no report at all")
                continue
            try:
                tag, index, model = (read(n, fd) for n in ("run.json", "index.html",
                                                           "model.html"))
            except FileNotFoundError:
                continue  # an old report being removed after its swap
            finally:
                os.close(fd)
            if not (index.startswith(f"seed {tag} ") and model == f"seed {tag}"):
                mixed.append(tag)

    watcher = threading.Thread(target=watch)
    watcher.start()
    for w in writers:
        assert w.wait(timeout=120) == 0
    done.set()
    watcher.join()
    assert mixed == []
    tag = (report / "run.json").read_text()
    assert (report / "index.html").read_text().startswith(f"seed {tag} ")
    assert (report / "model.html").read_text() == f"seed {tag}"
    assert tag in ("11-39", "22-39")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def _seed_of(index: Path) -> int:
    return int(re.search(r"--seed (\d+)", index.read_text()).group(1))


_KILLED_AT_RUN_JSON = textwrap.dedent("""
    import os, sys
    import zrp.files as f
    real = f._create
    def create(path, data, mode=None):
        if path.name == "run.json":  # the issue's case: a new index.html, a 0-byte run.json
            os.close(os.open(path, os.O_WRONLY | os.O_CREAT))
            os._exit(9)
        real(path, data, mode)
    f._create = create
    from zrp.cli import main
    sys.exit(main(sys.argv[1:]))
""")


def test_validate_runs_concurrent_or_killed_leave_one_whole_report(tmp_path):
    report = tmp_path / "report"
    argv = ["validate", "--states", "20", "--report", str(report), "--no-progress"]
    runs = [subprocess.Popen([sys.executable, "-m", "zrp.cli", *argv, "--seed", seed],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            for seed in ("11", "22")]
    for r in runs:
        assert r.wait(timeout=600) == 0, r.stderr.read()
    data = json.loads((report / "run.json").read_text())
    assert data["seed"] in (11, 22)
    assert int(re.search(r"--seed (\d+)", (report / "index.html").read_text()).group(1)) \
        == data["seed"]
    old = _snapshot(report)
    proc = subprocess.run([sys.executable, "-c", _KILLED_AT_RUN_JSON, *argv, "--seed", "33"],
                          capture_output=True, text=True)
    assert proc.returncode == 9, proc.stderr
    assert _snapshot(report) == old


@pytest.mark.parametrize("where", ["under_file", "proc"])
def test_an_unwritable_report_directory_is_refused_before_the_run(tmp_path, capsys, where):
    blocker = tmp_path / "plain.txt"
    blocker.write_text("x")
    report = blocker / "report" if where == "under_file" else Path("/proc/zrp-report")
    code = main(["validate", "--report", str(report), "--no-progress"])
    captured = capsys.readouterr()
    assert code == 2 and captured.out == ""  # nothing computed: the summary is not printed
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"zrp validate: error: --report {report}: ")


def test_the_working_directory_is_not_a_report_directory(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["validate", "--report", ".", "--no-progress"]) == 2
    assert "working directory" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_without_an_atomic_exchange_a_report_is_made_and_replaced(tmp_path, monkeypatch):
    """Where renameat2's exchange is missing (another kernel or file system), two renames
    stand in: a first report (no old one to move aside) and a replaced one both come out
    whole, with nothing left beside them."""
    import errno

    def no_exchange(a, b):
        raise OSError(errno.ENOSYS, "renameat2 is not available")

    monkeypatch.setattr(files, "_exchange", no_exchange)
    report = tmp_path / "report"
    files.replace_directory(report, {"index.html": "first", "run.json": "{}"})
    assert (report / "index.html").read_text() == "first"
    (report / "notes.txt").write_text("mine")
    files.replace_directory(report, {"index.html": "second", "run.json": "{}"})
    assert {p.name for p in report.iterdir()} == {"index.html", "run.json", "notes.txt"}
    assert (report / "index.html").read_text() == "second"
    assert [p.name for p in tmp_path.iterdir()] == ["report"]
