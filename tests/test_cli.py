"""The command line frame: every command listed, usage errors as one line with exit 2."""

from __future__ import annotations

import subprocess
import sys

import pytest

from zrp.cli import _HANDLERS, main


def test_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    for command in _HANDLERS:
        assert command in out


@pytest.mark.parametrize("argv,message", [
    ([], "the following arguments are required: COMMAND"),
    (["frob"], "invalid choice: 'frob'"),
    (["validate", "--states", "abc"], "argument --states: not a whole number: 'abc'"),
    (["validate", "--states", "1.5e0"], "argument --states: not a whole number: '1.5e0'"),
    (["simulate", "arm.toml"], "the following arguments are required: --t-end, --dt, --out"),
])
def test_usage_errors_are_one_line_and_exit_2(capsys, argv, message):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert message in err
    assert err.count("\n") == 1, err


def test_bad_file_is_one_line_without_traceback(tmp_path):
    bad = tmp_path / "arm.toml"
    bad.write_text("[[joint]]\ntype = 'R'\n")
    result = subprocess.run([sys.executable, "-m", "zrp.cli", "show", str(bad)],
                            capture_output=True, text=True)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert str(bad) in result.stderr and "joint 1: axis: missing" in result.stderr
