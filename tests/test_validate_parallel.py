"""``zrp validate`` over worker processes and on a Dask cluster: the same results as one process.

The runs are of two chunks and a state (20,001 states: chunk 0 in the run's process, the others
on workers) of the paper's arm from a file (no worked example), with zrp and Pinocchio, so that
each takes seconds; every engine, on more chunks: the slow test at the end.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest
from zrp.validation import cluster
from zrp.validation.run import validate

from zrp.cli import main

STATES = 20_001
ENGINES = "zrp,pinocchio"
#: what differs between two runs of the same states: when and how fast they ran
TIMING = ("duration_s", "started", "throughput")


def _run(arm, directory, name: str, *where: str) -> tuple[dict, dict]:
    """``zrp validate`` of ``arm`` (a file) with ``where`` (--workers or --scheduler): its JSON
    summary without the duration, and its run.json without the timings."""
    report = directory / name
    summary = directory / f"{name}.json"
    proc = subprocess.run([sys.executable, "-m", "zrp.cli", "validate", str(arm), "--states",
                           str(STATES), "--seed", "3", "--engines", ENGINES, "--report",
                           str(report), "--json", str(summary), "--no-progress", *where],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "distributed" not in proc.stderr  # Dask's own log messages are not the run's
    s = json.loads(summary.read_text())
    assert s["duration_s"] > 0
    del s["duration_s"]
    full = json.loads((report / "run.json").read_text())
    for k in TIMING:
        del full[k]
    return s, full


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    """The paper's arm as a ZRP file, the model of every run here."""
    import zrp

    path = tmp_path_factory.mktemp("arm") / "puma.toml"
    zrp.dump(zrp.examples.puma_type(), path)
    return path


@pytest.fixture(scope="module")
def embedded(tmp_path_factory, arm):
    """The run on an embedded LocalCluster of two workers (the default on two cores)."""
    return _run(arm, tmp_path_factory.mktemp("runs"), "embedded", "--workers", "2")


def test_results_do_not_depend_on_the_workers(tmp_path, arm, embedded):
    """--workers 1 (every chunk in the run's process) and --workers 2 (an embedded
    LocalCluster): the same summary and the same run.json, every histogram, maximum and worst
    state, bit for bit."""
    s1, full1 = _run(arm, tmp_path, "one", "--workers", "1")
    s2, full2 = embedded
    assert s1 == s2
    assert full1 == full2
    assert s1["states"] == STATES and len(s1["comparisons"]) == 8
    # the worst states lie in more than one chunk: the merge found them
    assert len({c["worst"]["index"] // 10_000 for c in s1["comparisons"]}) > 1


@pytest.fixture
def dask_cluster(tmp_path):
    """A Dask scheduler and one single-threaded worker on 127.0.0.1, started as ``dask
    scheduler`` and ``dask worker`` processes; their address. Stopped afterwards."""
    info = tmp_path / "scheduler.json"
    started = []
    try:
        started.append(subprocess.Popen(
            [sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
             "--no-dashboard", "--scheduler-file", str(info)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + 60
        while not info.exists() or not info.read_text().strip():
            assert time.monotonic() < deadline, "the scheduler did not start"
            time.sleep(0.1)
        started.append(subprocess.Popen(
            [sys.executable, "-m", "dask", "worker", "--scheduler-file", str(info),
             "--nthreads", "1", "--nworkers", "1", "--no-dashboard"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        yield json.loads(info.read_text())["address"]
    finally:
        for p in reversed(started):
            p.terminate()
            p.wait(30)


def test_scheduler_gives_the_embedded_runs_summary(tmp_path, arm, dask_cluster, embedded):
    """--scheduler ADDRESS sends the chunks to the test's own scheduler and worker processes:
    the same JSON summary and run.json as the embedded cluster's."""
    remote, full_remote = _run(arm, tmp_path, "remote", "--scheduler", dask_cluster)
    assert remote == embedded[0]
    assert full_remote == embedded[1]


def test_python_api_takes_a_client(puma):
    """validate(client=...) on a cluster of the caller's: the run of one process, and the
    caller's cluster left running."""
    from distributed import Client, LocalCluster

    alone = validate([puma], states=STATES, seed=1, progress=False, worked=False,
                     engines=["zrp", "pinocchio"])
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=":0") as c, Client(c) as client:
        spread = validate([puma], states=STATES, seed=1, progress=False, worked=False,
                          engines=["zrp", "pinocchio"], client=client)
        assert client.submit(len, "still up").result() == 8
    assert spread.passed
    a, b = alone.to_dict(), spread.to_dict()
    for k in TIMING:
        del a[k], b[k]
    assert a == b
    with pytest.raises(ValueError, match="workers must be a whole number >= 1, got 0"):
        validate([puma], states=5, progress=False, workers=0)


@pytest.mark.parametrize("case", ["zero", "word", "both", "address", "refused", "no-worker"])
def test_bad_workers_or_scheduler_exit_2_with_one_line(tmp_path, capsys, monkeypatch, case):
    """A bad --workers or --scheduler: one line naming the option and the value, exit 2,
    nothing printed on stdout and no report written."""
    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT_S", 1 if case == "refused" else 30)
    monkeypatch.setattr(cluster, "WORKER_TIMEOUT_S", 1)
    report = tmp_path / "report"
    stack = None
    if case == "no-worker":
        from distributed import LocalCluster

        stack = LocalCluster(n_workers=0, processes=False, dashboard_address=":0")
    args = {"zero": ["--workers", "0"], "word": ["--workers", "two"],
            "both": ["--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"],
            "address": ["--scheduler", "nonsense"],
            "refused": ["--scheduler", "tcp://127.0.0.1:9"],
            "no-worker": ["--scheduler", stack.scheduler_address if stack else ""]}[case]
    try:
        try:
            code = main(["validate", "--states", "20001", *args, "--report", str(report),
                         "--no-progress"])
        except SystemExit as exc:  # a usage error, from the argument parser
            code = exc.code
    finally:
        if stack is not None:
            stack.close()
    captured = capsys.readouterr()
    assert code == 2
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("zrp validate: error: "), captured.err
    expected = {"zero": "--workers must be at least 1, got 0",
                "word": "argument --workers: invalid int value: 'two'",
                "both": "--workers is for the embedded cluster; --scheduler "
                        "tcp://127.0.0.1:8786 brings its own workers",
                "address": "--scheduler nonsense: cannot connect to the Dask scheduler "
                           "'nonsense': ",
                "refused": "--scheduler tcp://127.0.0.1:9: cannot connect to the Dask "
                           "scheduler 'tcp://127.0.0.1:9': ",
                "no-worker": "has no worker (waited 1 s)"}[case]
    assert expected in lines[0]
    assert not report.exists()


@pytest.mark.slow
def test_every_engine_on_five_chunks_does_not_depend_on_the_workers(puma):
    """Every installed engine (MuJoCo's finite differences and the libraries' warnings too),
    45,000 states: one process and two workers give the same run, bit for bit."""
    runs = [validate([puma], states=45_000, seed=11, progress=False, worked=False, workers=w)
            for w in (1, 2)]
    a, b = (r.to_dict() for r in runs)
    for k in TIMING:
        del a[k], b[k]
    assert a == b
    assert runs[0].passed and {c.worst_index // 10_000 for c in runs[0].comparisons} >= {0, 1}
