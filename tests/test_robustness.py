"""Hostile input, interrupts and misuse: one line and exit 2 (or 130), never a traceback."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import zrp.converters
from zrp.converters import robots

import zrp
from zrp import cli
from zrp.cli import main

PUMA_TEXT = (Path(zrp.examples.__file__).parent / "puma_type.toml").read_text()
CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f]")  # what must never reach a terminal raw

#: two links, the first massless; a fixed flange as the tip
MASSLESS_URDF = (Path(__file__).parent / "data" / "massless_link.urdf").read_text()


def _puma(old: str, new: str) -> str:
    assert old in PUMA_TEXT, old
    return PUMA_TEXT.replace(old, new, 1)


_WEIGHT = re.search(r"weight = [0-9.]+", PUMA_TEXT).group(0)
_INERTIA = re.search(r"inertia = \[[^\]]+\]", PUMA_TEXT).group(0)

#: name -> file contents, each a case an adversarial run found ending in a traceback
HOSTILE = {
    "type-list.toml": _puma('type = "R"', 'type = ["R"]'),
    "weight-bigint.toml": _puma(_WEIGHT, "weight = " + "9" * 400),
    "weight-1e308.toml": _puma(_WEIGHT, "weight = 1e308"),
    "inertia-1e308.toml": _puma(_INERTIA, "inertia = [1e308, 1e308, 1e308, 0.0, 0.0, 0.0]"),
    "latin1.toml": _puma('name = "waist"', 'name = "wa\u00efst"').encode("latin-1"),
    "binary.toml": bytes(range(256)) * 8,
    "deep.toml": "x = " + "[" * 100_000 + "]" * 100_000 + "\n",
    "nul-name.toml": _puma('name = "waist"', 'name = "wa\\u0000ist"'),
    "escape-name.toml": _puma('name = "waist"', 'name = "\\u001b[2J\\u001b[Hwaist"'),
    "latin1.xml": '<mujoco model="\u00e9"><worldbody/></mujoco>'.encode("latin-1"),
    "binary.xml": bytes(range(256)) * 8,
    "binary.urdf": bytes(range(256)) * 8,
    "deep.xml": "<mujoco>" + "<a>" * 100_000 + "</a>" * 100_000 + "</mujoco>",
    "newline-name.urdf": MASSLESS_URDF.replace('name="j2"', 'name="j&#10;2&#9;"'),
}


def _write(tmp_path: Path, name: str) -> Path:
    path = tmp_path / name
    data = HOSTILE[name]
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    return path


def _check_one_line(code: int, out: str, err: str, command: str) -> None:
    assert "Traceback" not in out + err
    assert not CONTROL.search(out + err), (out + err)[:300]
    assert code == 2, (code, err[-300:])
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"zrp {command}: error: "), err[-300:]


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_hostile_files_are_one_line_and_exit_2(tmp_path, capsys, name):
    path = _write(tmp_path, name)
    for command, argv in (("show", [str(path)]),
                          ("convert", [str(path), str(tmp_path / "out.toml")])):
        code = main([command, *argv])
        out, err = capsys.readouterr()
        _check_one_line(code, out, err, command)
        assert str(path) in err
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


@pytest.mark.parametrize("name, message", [
    ("weight-1e308.toml", r"joint 1 \(waist\): mass: .* is beyond 1e\+50"),
    ("nul-name.toml", r"joint 1: name: control characters in 'wa\\x00ist'"),
    ("escape-name.toml", r"control characters in '\\x1b\[2J\\x1b\[Hwaist'"),
    ("newline-name.urdf", r"control characters in 'j\\n2\\t'"),
])
def test_validate_refuses_them_before_writing_a_report(tmp_path, capsys, name, message):
    path = _write(tmp_path, name)
    report = tmp_path / "report"
    code = main(["validate", str(path), "--states", "5", "--report", str(report),
                 "--no-progress"])
    out, err = capsys.readouterr()
    _check_one_line(code, out, err, "validate")
    assert re.search(message, err), err
    assert not report.exists()


def test_escaping_shows_control_characters():
    assert zrp.errors.printable("a\x1b[2J\nb\tc\x00\u202e") == "a\\x1b[2J\\nb\\tc\\x00\\u202e"
    assert zrp.errors.printable("élan, 名前") == "élan, 名前"


def _overflowing(args) -> int:
    np.float64(1e308) * np.float64(10.0)  # RuntimeWarning: overflow
    warnings.warn("name \x1b[2J", UserWarning, stacklevel=1)
    return 0


def test_warnings_are_one_line_without_source(capsys, monkeypatch):
    monkeypatch.setitem(cli._HANDLERS, "show", f"{__name__}:_overflowing")
    assert main(["show"]) == 0
    err = capsys.readouterr().err
    assert err.splitlines() == ["warning: overflow encountered in scalar multiply",
                                "warning: name \\x1b[2J"]


# -- writers never emit what their readers refuse --------------------------------------------


def test_convert_refuses_an_mjcf_mujoco_cannot_read(tmp_path, capsys):
    n = 500
    arm = zrp.Arm(axes=np.tile([0, 0, 1.0], (n, 1)), c=np.tile([0.01, 0, 0], (n, 1)),
                  d=np.tile([0.01, 0, 0], (n, 1)), mass=np.ones(n),
                  inertia=np.tile(np.eye(3) * 0.01, (n, 1, 1)), prismatic=np.zeros(n, bool),
                  name="long")
    src = tmp_path / "long.toml"
    zrp.dump(arm, src)
    code = main(["convert", str(src), str(tmp_path / "long.xml")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "long.xml: not written: MJCF that zrp would not read back" in err
    assert "nesting is too deep" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.toml"]
    assert main(["convert", str(src), str(tmp_path / "long.urdf")]) == 0  # URDF is flat
    assert zrp.converters.load_model(tmp_path / "long.urdf").isclose(arm, rtol=1e-12)
    capsys.readouterr()


def test_convert_writes_massless_links_and_one_sided_limits_it_reads_back(tmp_path, capsys):
    src = tmp_path / "massless.urdf"
    src.write_text(MASSLESS_URDF.replace('lower="-3" upper="3"', 'upper="0.25"', 1))
    for suffix in (".toml", ".xml", ".urdf"):
        out = tmp_path / f"out{suffix}"
        assert main(["convert", str(src), str(out)]) == 0, capsys.readouterr().err
        back = zrp.converters.load_model(out)
        assert back.mass[0] == 0.0
        np.testing.assert_array_equal(back.limits[0], [-np.inf, 0.25])
    capsys.readouterr()


def test_read_back_refuses_a_writer_that_loses_a_value(tmp_path, monkeypatch):
    """The check itself: a TOML writer that dropped the limits is caught before writing."""
    from zrp.formats import read_back

    arm = zrp.examples.puma_type().replace(limits=np.tile([-1.0, 1.0], (6, 1)))
    text = zrp.dumps(arm.replace(limits=None))
    with pytest.raises(zrp.ModelError, match="out.toml: not written: ZRP that reads back as "
                                             "another arm"):
        read_back(arm, text, zrp.formats.named("zrp"), tmp_path / "out.toml")


# -- the API ----------------------------------------------------------------------------------


def _dynamics_calls(arm, q, qd, qdd):
    tau = np.zeros(q.shape)
    v3 = np.zeros(q.shape[:-1] + (3,))
    return {
        "forward_kinematics": lambda: zrp.forward_kinematics(arm, q),
        "tool_pose": lambda: zrp.tool_pose(arm, q),
        "joint_frames": lambda: zrp.joint_frames(arm, q),
        "link_poses": lambda: zrp.link_poses(arm, q),
        "jacobian": lambda: zrp.jacobian(arm, q),
        "jacobian_dot": lambda: zrp.jacobian_dot(arm, q, qd),
        "inverse_dynamics": lambda: zrp.inverse_dynamics(arm, q, qd, qdd),
        "joint_reactions": lambda: zrp.joint_reactions(arm, q, qd, qdd),
        "hand_driven_inverse_dynamics": lambda: zrp.hand_driven_inverse_dynamics(
            arm, q, qd, qdd, v3, v3, v3),
        "mass_matrix": lambda: zrp.mass_matrix(arm, q),
        "bias_forces": lambda: zrp.bias_forces(arm, q, qd),
        "mass_matrix_and_bias": lambda: zrp.mass_matrix_and_bias(arm, q, qd),
        "forward_dynamics": lambda: zrp.forward_dynamics(arm, q, qd, tau),
        "joint_rates": lambda: zrp.joint_rates(arm, q, v3, v3),
        "joint_accelerations": lambda: zrp.joint_accelerations(arm, q, qd, v3, v3),
        "regressor": lambda: zrp.regressor(arm, q, qd, qdd),
    }


@pytest.mark.parametrize("name", list(_dynamics_calls(zrp.examples.puma_type(),
                                                      *[np.zeros((0, 6))] * 3)))
def test_every_batched_function_accepts_an_empty_batch(name):
    arm = zrp.examples.puma_type()
    empty = np.zeros((0, 6))
    out = _dynamics_calls(arm, empty, empty, empty)[name]()
    for a in out if isinstance(out, tuple) else (out,):
        assert a.shape[0] == 0
    single = _dynamics_calls(arm, *[np.full(6, 0.1)] * 3)[name]()
    for a, b in zip(out if isinstance(out, tuple) else (out,),
                    single if isinstance(single, tuple) else (single,), strict=True):
        assert a.shape[1:] == b.shape  # the batch axis in front of the single result's axes


@pytest.mark.parametrize("name", ["inverse_dynamics", "joint_reactions", "bias_forces",
                                  "mass_matrix_and_bias", "forward_dynamics", "jacobian_dot",
                                  "regressor", "hand_driven_inverse_dynamics"])
def test_states_whose_results_would_overflow_raise_state_error(name):
    """qd = 1e200 gave all-NaN torques without a word."""
    arm = zrp.examples.puma_type()
    q = np.zeros((2, 6))
    qd = np.zeros((2, 6))
    qd[1, 3] = 1e200
    with pytest.raises(zrp.StateError, match=r"qd: beyond 1e\+50 in magnitude at index "
                                             r"\(1, 3\): 1e\+200"):
        _dynamics_calls(arm, q, qd, q)[name]()


# -- Ctrl-C -----------------------------------------------------------------------------------


def _loaded_numpy(pid: int) -> bool:
    try:
        return "numpy" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return True  # ended already


def _start(argv: list[str]) -> subprocess.Popen:
    """``zrp ARGV``, returned once it has begun loading numpy (the first thing zrp imports;
    before that the interpreter itself is starting)."""
    proc = subprocess.Popen([sys.executable, "-m", "zrp.cli", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    while not _loaded_numpy(proc.pid):
        time.sleep(0.005)
    return proc


def _run_time(argv: list[str]) -> float:
    """Seconds ``zrp ARGV`` takes from loading numpy to its exit, left alone."""
    proc = _start(argv)
    started = time.monotonic()
    proc.communicate(timeout=600)
    assert proc.returncode == 0
    return time.monotonic() - started


def _interrupt_at(argv: list[str], delay: float) -> tuple[int | None, str, float]:
    """Run ``zrp ARGV``, SIGINT it ``delay`` s after it started loading numpy: (exit status or
    None if it had ended already, stderr, seconds from the signal to the exit)."""
    proc = _start(argv)
    time.sleep(delay)
    if proc.poll() is not None:
        proc.communicate()
        return None, "", 0.0
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    if proc.returncode in (0, -signal.SIGINT) and "interrupted" not in err and out.strip():
        # the command had ended (its result printed, on stdout, last): the signal hit the
        # interpreter's exit, after Python has put the default handler back (-2) or once
        # Python runs no more handlers (0)
        return None, "", 0.0
    return proc.returncode, err, time.monotonic() - sent


@pytest.mark.parametrize("command", ["show", "validate"])
def test_sigint_ends_every_command_with_interrupted_and_130(tmp_path, command):
    """At several moments: while numpy and numba load, while yourdfpy imports trimesh (which
    wraps its optional imports in ``except BaseException``), while engines compile and run.
    The moments are fractions of the command's own run time on this machine, so a fast
    machine is interrupted as often as a slow one."""
    urdf = str(robots.robot_path("ur5"))
    argv = {"show": ["show", urdf, "--tip-link", "tool0"],
            "validate": ["validate", urdf, "--tip-link", "tool0", "--states", "2000",
                         "--no-progress", "--report", str(tmp_path / "r")]}[command]
    took_alone = min(_run_time(argv) for _ in range(2))  # the first may fill caches
    interrupted = 0
    for fraction in (0.0, 0.1, 0.25, 0.45, 0.7, 0.9):
        delay = fraction * took_alone
        code, err, took = _interrupt_at(argv, delay)
        if code is None:
            continue  # finished before the signal
        interrupted += 1
        assert code == 130, (delay, err[-500:])
        assert err.splitlines()[-1] == "interrupted", (delay, err[-500:])
        assert "Traceback" not in err, (delay, err[-500:])
        assert took < 10, (delay, took)  # promptly: the grace period is 2 s
    assert interrupted >= 3
    report = tmp_path / "r"
    if report.exists():  # a run that ended after writing: whole
        assert {"index.html", "run.json"} <= {p.name for p in report.iterdir()}


# What a library may do with the KeyboardInterrupt of a Ctrl-C that lands inside it: the body of
# a command that signals itself there (run by zrp.cli.main in a fresh interpreter).
_LIBRARY_CATCHES = {
    # catches BaseException around its work (trimesh's optional imports) and goes on
    "swallows it": (
        "    try:\n"
        "        os.kill(os.getpid(), signal.SIGINT)\n"
        "    except BaseException:\n"
        "        pass\n"),
    # SWIG's overload dispatch (iDynTree) turns it into a TypeError
    "raises another error": (
        "    try:\n"
        "        os.kill(os.getpid(), signal.SIGINT)\n"
        "    except BaseException:\n"
        "        raise TypeError('Wrong number or type of arguments') from None\n"),
    # a finalizer: Python swallows it, printing "Exception ignored in" and a traceback
    "is a finalizer": (
        "    class Held:\n"
        "        def __del__(self):\n"
        "            os.kill(os.getpid(), signal.SIGINT)\n"
        "    Held()\n"
        "    gc.collect()\n"),
}


@pytest.mark.parametrize("library", list(_LIBRARY_CATCHES))
def test_sigint_that_a_library_catches_still_ends_with_interrupted_and_130(library):
    """The command runs on to its end (or fails otherwise): its exit status and last line still
    say it was interrupted, with no traceback."""
    script = ("import gc, os, signal, sys\n"
              "from zrp import cli\n"
              "def command(args):\n"
              + _LIBRARY_CATCHES[library] +
              "    return 0\n"
              "cli._run = command\n"
              "sys.exit(cli.main(['show']))\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 130, proc.stderr
    assert proc.stderr == "interrupted\n"


@pytest.mark.parametrize("argv", [["validate", "--states", "0"], ["survey", "--out", "s"],
                                  ["validate", "nowhere.urdf"]])
def test_bad_input_through_python_m_is_one_line_exit_2(tmp_path, argv):
    """``python -m zrp.cli`` runs cli.py as __main__, a second copy of the module: the
    commands raise zrp.cli's BadInput, which that copy's main did not catch (a traceback,
    exit 1). And stderr is no terminal here: no progress bar runs into the error line."""
    proc = subprocess.run([sys.executable, "-m", "zrp.cli", *argv], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith(f"zrp {argv[0]}: error: ") and proc.stdout == ""
    assert list(tmp_path.iterdir()) == []
