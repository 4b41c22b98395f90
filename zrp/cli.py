"""The ``zrp`` command line.

Each command's work lives beside the algorithm it uses; this module only parses arguments and
turns bad input into one line on stderr and exit status 2 (no traceback, no partial output),
warnings into one line each, and Ctrl-C into the line ``interrupted`` and exit status 130.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import math
import os
import signal
import sys
import threading
import warnings
from collections.abc import Iterator

from .errors import IKError, ModelError, StateError, printable

#: exit status of a command ended by SIGINT (128 + 2, as shells report it)
INTERRUPTED = 130
#: seconds a SIGINT may take to end the command before the process exits regardless (a library
#: that catches BaseException, as trimesh does around its optional imports, would swallow it)
_INTERRUPT_GRACE_S = 2.0

#: command -> "module:function"; the function takes the parsed arguments, returns the exit code
_HANDLERS = {
    "show": "zrp.show:show_command",
    "convert": "zrp.converters.cli:convert_command",
    "validate": "zrp.validation.cli:validate_command",
    "survey": "zrp.validation.survey:survey_command",
    "example": "zrp.example:example_command",
    "simulate": "zrp.simulate:simulate_command",
    "opcount": "zrp.opcount:opcount_command",
    "engines": "zrp.validation.cli:engines_command",
    "diff": "zrp.diff:diff_command",
}


class BadInput(Exception):
    """Raised by a command for input it refuses; printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (exit 2), like every other bad input."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} -h)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="zrp",
        description="Manipulator kinematics and dynamics in the zero reference position "
        "description, cross-validated against Pinocchio and MuJoCo.",
    )
    parser.add_argument("--version", action="version", version="zrp 0.1.0")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("show", help="print an arm as the paper's Tables 1 and 2")
    p.add_argument("arm", nargs="?", help="ZRP, URDF or MJCF file, PATH::BASE..TIP with its "
                   "chain (default: the paper's arm)")

    _chain_arguments(p)

    p = sub.add_parser("convert", help="convert between ZRP (.toml), URDF and MJCF (.xml)")
    p.add_argument("input", help="input file: .toml, .urdf, .xml or .mjcf (PATH::BASE..TIP: "
                   "with its chain; a tree without a chain: the whole robot, shapes included)")
    p.add_argument("output", help="output file: .toml, .urdf, .xml or .mjcf")
    _chain_arguments(p)
    p.add_argument("--floating-base", action="store_true",
                   help="URDF: the root link floats (URDF has no element for it); the whole "
                   "robot is converted, with a free joint")

    p = sub.add_parser(
        "validate", help="compare zrp and the other engines on random states, write a report"
    )
    p.add_argument("models", nargs="*", metavar="MODEL",
                   help="ZRP, URDF or MJCF descriptions of the same arm (default: the paper's); "
                   "PATH::BASE..TIP gives a model its own chain; a PATH without one whose file "
                   "is a tree is the whole robot (PATH::floating: its URDF root floats)")
    p.add_argument("--robot", help="a robot from example-robot-data (ur5, panda, ...)")
    p.add_argument("--floating-base", action="store_true",
                   help="whole robots: a URDF's root link gets a free joint (an MJCF's free "
                        "joint floats its base by itself)")
    p.add_argument("--states", type=whole_number, default=10_000,
                   help="random states, e.g. 10000 or 1e4 (default 10000)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--tolerance", type=float, default=1e-9,
                   help="relative tolerance (default 1e-9)")
    p.add_argument("--report", default="reports", metavar="DIR",
                   help="directory for the HTML report (default reports/)")
    p.add_argument("--allow-missing", action="append", metavar="ENGINE",
                   help="accept that ENGINE (e.g. mujoco) is not compared (still stated); "
                   "repeatable. Without it a run that leaves an engine out exits 3")
    p.add_argument("--save-states", metavar="FILE.npz",
                   help="also save the raw arrays (states, per-state relative errors)")
    p.add_argument("--json", metavar="FILE", help="also write a JSON summary (for CI)")
    p.add_argument("--junit", metavar="FILE", help="also write JUnit XML (for CI)")
    p.add_argument("--quiet", action="store_true",
                   help="print only the failures and the verdict line")
    _chain_arguments(p)
    p.add_argument("--engines", metavar="NAMES",
                   help="comma-separated engines to compare (default: every installed one; "
                        "see zrp engines)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes evaluating the chunks of 10000 states (default: one "
                        "per core; 1: all in this process); the results do not depend on it")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="send the chunks to an existing Dask cluster (instead of --workers)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser(
        "survey", help="validate every serial chain of robot files or folders, write an index")
    p.add_argument("paths", nargs="*", metavar="PATH",
                   help="URDF, MJCF or ZRP files, or folders searched for them")
    p.add_argument("--robots", choices=["example-robot-data"],
                   help="survey a robot collection: every URDF of example-robot-data")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output directory: index.html and one report per chain")
    p.add_argument("--states", type=whole_number, default=1000,
                   help="random states per chain, e.g. 1000 or 1e3 (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--tolerance", type=float, default=1e-9,
                   help="relative tolerance (default 1e-9)")
    p.add_argument("--allow-missing", action="append", metavar="ENGINE",
                   help="accept that ENGINE is not compared (as zrp validate); repeatable")
    p.add_argument("--engines", metavar="NAMES",
                   help="comma-separated engines to compare (default: zrp,pinocchio,mujoco)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler (default: an embedded LocalCluster)")
    p.add_argument("--workers", type=int,
                   help="worker processes of the embedded cluster (default: one per core)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser("engines", help="list the engines the harness can compare")

    p = sub.add_parser("example", help="the paper's worked example (section 3)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")

    p = sub.add_parser("simulate", help="simulate an arm under given joint torques")
    p.add_argument("arm", help="ZRP, URDF or MJCF file")
    p.add_argument("--t-end", type=float, required=True, help="end time, s")
    p.add_argument("--dt", type=float, required=True, help="time step, s")
    p.add_argument("--torque", help="constant joint torques, comma separated (default 0)")
    p.add_argument("--q0", help="initial joint values, comma separated (default 0)")
    p.add_argument("--qd0", help="initial joint rates, comma separated (default 0)")
    p.add_argument("--method", default="abm4", choices=["abm4", "rk4"])
    p.add_argument("--out", required=True, metavar="FILE.csv")
    _chain_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser("opcount", help="count operations of zrp's dynamics per state")
    p.add_argument("arm", nargs="?", help="ZRP, URDF or MJCF file (default: the paper's arm)")
    _chain_arguments(p)

    p = sub.add_parser("diff", help="which parameters two descriptions of one arm differ in")
    p.add_argument("a", metavar="A", help="ZRP, URDF or MJCF file")
    p.add_argument("b", metavar="B", help="ZRP, URDF or MJCF file")
    p.add_argument("--tolerance", type=float, default=1e-9,
                   help="relative change that counts as the same (default 1e-9)")
    _chain_arguments(p)
    return parser


def whole_number(text: str) -> int:
    """An argument that counts something: ``10000``, ``1e4`` or ``2.5e5`` (a float that is a
    whole number, exactly); ``1.5e0`` or ``abc`` is a usage error."""
    try:
        return int(text)
    except ValueError:
        pass
    try:
        x = float(text)
    except ValueError:
        x = math.nan
    if not (math.isfinite(x) and x == int(x) and abs(x) < 2**53):
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}")
    return int(x)


def _chain_arguments(p: argparse.ArgumentParser) -> None:
    """--base-link/--tip-link: which chain of a URDF or MJCF file is the arm."""
    p.add_argument("--base-link", help="URDF/MJCF: link (body) the chain starts from (a file "
                   "argument PATH::BASE..TIP gives its own)")
    p.add_argument("--tip-link", help="URDF/MJCF: link (body or site) the chain ends at (the "
                   "hand)")


def _exit_interrupted() -> None:
    sys.stderr.write("interrupted\n")
    sys.stderr.flush()
    os._exit(INTERRUPTED)


def _importing(frame) -> bool:
    """Whether ``frame`` runs inside an import (where ``except BaseException`` is common)."""
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


@contextlib.contextmanager
def _interrupts() -> Iterator[list]:
    """SIGINT raises KeyboardInterrupt, which :func:`main` turns into exit status 130.

    Inside an import it ends the process at once (the import may swallow the exception); a
    second SIGINT, or a first one not acted on within a grace period, does as well. The
    previous handler is restored afterwards (``main`` is also called from tests). Yields the
    list of signals received: a library that swallows the KeyboardInterrupt (``except
    BaseException``) lets the command run on, and ``main`` still reports the interruption.
    One raised inside a finalizer (``__del__``, a weakref callback) is swallowed by Python
    itself, which would print it as "Exception ignored in ..." with a traceback: that report
    is left out (``sys.unraisablehook``), since ``main`` reports it.
    """
    timers: list[threading.Timer] = []
    if threading.current_thread() is not threading.main_thread():
        yield timers
        return

    def on_sigint(signum, frame):
        if timers or _importing(frame):
            _exit_interrupted()
        timer = threading.Timer(_INTERRUPT_GRACE_S, _exit_interrupted)
        timer.daemon = True
        timers.append(timer)
        timer.start()
        raise KeyboardInterrupt

    hook = sys.unraisablehook

    def unraisable(info) -> None:
        if not isinstance(info.exc_value, KeyboardInterrupt):
            hook(info)

    previous = signal.signal(signal.SIGINT, on_sigint)
    sys.unraisablehook = unraisable
    try:
        yield timers
    finally:
        sys.unraisablehook = hook
        signal.signal(signal.SIGINT, previous)
        for timer in timers:
            timer.cancel()


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    """Warnings as one escaped line, without the source line Python would print."""
    print(f"warning: {printable(message)}", file=file or sys.stderr)


def main(argv: list[str] | None = None) -> int:
    with _interrupts() as received:
        try:
            parser = build_parser()
            args = parser.parse_args(argv)
            with warnings.catch_warnings():
                warnings.showwarning = _one_line_warning
                code = _run(args)
            if received:
                raise KeyboardInterrupt  # swallowed on the way: the command was interrupted
            return code
        except KeyboardInterrupt:
            print("interrupted", file=sys.stderr)
            return INTERRUPTED
        except BaseException:
            if not received:
                raise
            # the interrupt, caught by a library, came back as another error (SWIG's
            # overload dispatch turns it into "Wrong number or type of arguments")
            print("interrupted", file=sys.stderr)
            return INTERRUPTED


def _run(args: argparse.Namespace) -> int:
    module, func = _HANDLERS[args.command].split(":")
    try:
        handler = getattr(importlib.import_module(module), func)
        return int(handler(args) or 0)
    except (BadInput, ModelError, StateError, IKError) as exc:
        print(f"zrp {args.command}: error: {printable(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:
        name = f"{exc.filename}: " if exc.filename else ""
        print(f"zrp {args.command}: error: {printable(name)}{printable(exc.strerror or exc)}",
              file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    # ``python -m zrp.cli``: run the imported module's main, not this copy's, so that the
    # commands' BadInput (imported from zrp.cli) is the class main catches
    from zrp.cli import main as _main

    sys.exit(_main())
