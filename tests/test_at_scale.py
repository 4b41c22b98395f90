"""What issues 13 and 14 promise at scale, run with ``pytest -m slow`` (minutes each): memory
that does not grow with the number of states, and the survey of a whole robot collection."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import browser
import pytest

#: states of the two streaming runs: three times as many in the second
SMALL, LARGE = 30_000, 90_000


def _validate(tmp_path, states: int) -> tuple[float, float, int]:
    """``zrp validate`` of the paper's arm in a fresh interpreter: (peak resident memory MB,
    CPU seconds, run.json bytes)."""
    report = tmp_path / f"r{states}"
    proc = subprocess.Popen([sys.executable, "-m", "zrp.cli", "validate", "--states", str(states),
                             "--no-progress", "--engines", "zrp,pinocchio,mujoco",
                             "--report", str(report)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    assert proc.returncode == 0, proc.stderr.read().decode()
    return (usage.ru_maxrss / 1024, usage.ru_utime + usage.ru_stime,
            (report / "run.json").stat().st_size)


@pytest.mark.slow
def test_memory_and_run_json_do_not_grow_with_the_states(tmp_path):
    """Chunks of 10,000 states: three times the states, about the same peak memory and the
    same run.json; the CPU time beyond the start-up grows with the states."""
    rss_small, cpu_small, json_small = _validate(tmp_path, SMALL)
    rss_large, cpu_large, json_large = _validate(tmp_path, LARGE)
    assert rss_large - rss_small < 50, (rss_small, rss_large)  # MB
    assert abs(json_large - json_small) < 0.05 * json_small and json_large < 10e6
    assert cpu_large > 1.5 * cpu_small, (cpu_small, cpu_large)


@pytest.mark.slow
def test_survey_of_example_robot_data(tmp_path):
    """Every chain of example-robot-data, within 15 minutes on two cores; its index renders."""
    from zrp.cli import main

    out = tmp_path / "survey"
    start = time.monotonic()
    code = main(["survey", "--robots", "example-robot-data", "--out", str(out), "--states",
                 "30", "--no-progress"])
    took = time.monotonic() - start
    data = json.loads((out / "survey.json").read_text())
    counts = data["counts"]
    assert code in (1, 3) and took < 900, (code, took)  # some files disagree or are refused
    assert counts["agree"] >= 250 and len(data["chains"]) >= 270, counts
    root = browser.parse(browser.dump_dom(out / "index.html"))
    rows = root.find("table", class_="chains").find("tbody").find_all("tr")
    assert len(rows) == len(data["chains"])
