"""``zrp validate``: compare the engines on random states, print, write a report.

Exit status (:attr:`ValidationRun.verdict`): 0 when every engine pair agrees on every quantity
within the tolerance (and every converter round trip comes back), 1 when any disagrees (each
disagreement is printed with its quantity, engine pair and worst state), 2 on bad input (raised
as :class:`zrp.cli.BadInput` or :class:`zrp.ModelError` and printed by :mod:`zrp.cli` as one
line; nothing is written), 3 when the run is incomplete: an engine was not compared on some
quantity, or fewer than two engines were (:mod:`validation.coverage`); the last lines say which
engine was left out and why. ``--allow-missing ENGINE`` accepts a known gap (still printed).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from zrp.cli import BadInput
from zrp.errors import printable
from zrp.formats import BY_SUFFIX

from .compare import QUANTITIES, QuantityComparison, ValidationRun


def _fmt(x: float) -> str:
    return f"{x:.2e}" if math.isfinite(x) else "no value"


def _vector(values) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in values) + "]"


def coverage_lines(run: ValidationRun) -> list[str]:
    """Which engines each quantity was compared between: one line when every quantity had the
    same engines, else one per quantity."""
    compared = run.coverage.compared
    if not compared:
        return []
    if len(set(compared.values())) == 1:
        engines = next(iter(compared.values()))
        return [f"compared on every quantity: {', '.join(engines) or 'no engine'}"]
    return [f"compared on {q}: {', '.join(es) or 'no engine'}" for q, es in compared.items()]


def verdict_lines(run: ValidationRun) -> list[str]:
    """The last lines of ``zrp validate``: the gaps (each engine left out and why), then the
    verdict."""
    lines = [f"missing: {x}" for x in run.coverage.accepted()]
    lines += [f"incomplete: {x}" for x in run.incomplete]
    bad_trips = [t for t in run.round_trips if not t.passed]
    n = len(run.comparisons)
    if run.verdict == "disagree":
        lines.append(f"{len(run.failures)} of {n} comparisons disagree"
                     + (f", {len(bad_trips)} round trips failed" if bad_trips else "")
                     + ("; the run is also incomplete (above)" if run.incomplete else ""))
    elif run.verdict == "incomplete":
        made = (f"the {n} comparisons made agree within {run.tolerance:g}, but not every "
                "engine was compared" if n else "nothing was compared")
        lines.append(f"INCOMPLETE: {made} (above); --allow-missing ENGINE accepts a known gap")
    else:
        lines.append(f"all {n} comparisons agree within {run.tolerance:g} "
                     f"({run.duration_s:.1f} s)")
    return lines


def summary(run: ValidationRun) -> str:
    """The table printed by ``zrp validate``: quantity x engine pair, error, tolerance, verdict."""
    lines = []
    for m in run.models:
        lines.append(f"model {m.name}: {m.n} joints ({m.joint_types}), {m.kind}, {m.source}")
    lines.append(f"{run.states} states, seed {run.seed}, relative tolerance {run.tolerance:g}")
    rows = [("quantity", "engine pair", "max rel err", "tolerance", "max abs err", "verdict")]
    for c in run.comparisons:
        rows.append((c.quantity, c.pair, _fmt(c.max_rel), f"{c.tolerance:g}", _fmt(c.max_abs),
                     "agree" if c.passed else "DISAGREE"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for k, r in enumerate(rows):
        lines.append("  ".join(x.ljust(w) for x, w in zip(r, widths, strict=True)).rstrip())
        if k == 0:
            lines.append("  ".join("-" * w for w in widths))
    if not run.comparisons:
        lines.append("(no comparisons)")
    lines += coverage_lines(run)
    for t in run.round_trips:
        lines.append(f"round trip {t.name}: {'ok' if t.passed else 'FAILED'}: {t.detail}")
    return "\n".join(lines)


def describe_failure(c: QuantityComparison) -> str:
    """One line naming the quantity, the pair and the worst state (seed, index, values)."""
    state = ", ".join(f"{k}={_vector(v)}" for k, v in c.worst_state.items())
    return (f"disagree: {c.quantity}: {c.pair} on model {c.model}: max relative error "
            f"{_fmt(c.max_rel)} > tolerance {c.tolerance:g}; worst state: seed {c.seed}, "
            f"index {c.worst_index}: {state}")


def validate_command(args: argparse.Namespace) -> int:
    """Handler of ``zrp validate`` (arguments: see :func:`zrp.cli.build_parser`)."""
    from .run import ModelFile, check_engine_names, validate

    if args.states < 1:
        raise BadInput(f"--states must be at least 1, got {args.states}")
    if args.seed < 0:
        raise BadInput(f"--seed must be a non-negative integer, got {args.seed}")
    if not (args.tolerance >= 0 and math.isfinite(args.tolerance)):
        raise BadInput(f"--tolerance must be a finite number >= 0, got {args.tolerance}")
    allowed = list(args.allow_missing or [])
    try:
        check_engine_names(allowed, "--allow-missing")
    except ValueError as exc:
        raise BadInput(str(exc)) from None
    from zrp.files import OutputError, check_output_dir

    try:  # before the work: an unwritable report directory is found at once
        check_output_dir(args.report, "report directory")
    except OutputError as exc:
        raise BadInput(f"--report {args.report}: {exc.strerror}") from None
    engines = None
    if args.engines is not None:
        from .registry import select

        engines = [e.strip() for e in args.engines.split(",") if e.strip()]
        try:
            select(engines)
        except ValueError as exc:
            raise BadInput(f"--engines: {exc}") from None
    models = list(args.models)
    files = [m for m in models if Path(m).suffix.lower() in BY_SUFFIX
             and BY_SUFFIX[Path(m).suffix.lower()].chains]
    if (args.base_link or args.tip_link) and not (files or args.robot):
        raise BadInput("--base-link and --tip-link apply to URDF and MJCF models only")
    if args.robot:
        from converters.robots import robot, robot_path

        r = robot(args.robot)
        models.append(ModelFile(robot_path(args.robot), args.base_link or r.base_link,
                                args.tip_link or r.tip_link))
    command = " ".join(["zrp", "validate", *args.models,
                        *(["--robot", args.robot] if args.robot else []),
                        "--states", str(args.states), "--seed", str(args.seed),
                        "--tolerance", str(args.tolerance)]
                       + (["--base-link", args.base_link] if args.base_link else [])
                       + (["--tip-link", args.tip_link] if args.tip_link else [])
                       + (["--engines", ",".join(engines)] if engines else [])
                       + [x for name in allowed for x in ("--allow-missing", name)])
    run = validate(models, states=args.states, seed=args.seed, tolerance=args.tolerance,
                   progress=not args.no_progress, base_link=args.base_link,
                   tip_link=args.tip_link, command=command, engines=engines,
                   allow_missing=allowed)
    for line in run.causes:  # why they differ, before the tables
        print(line)
    print(summary(run))
    for name, why in run.unavailable.items():
        print(f"note: engine {name} not compared: {why}")
    for m in run.models:
        for note in m.notes:
            print(f"note: {m.name}: {printable(note)}")  # notes name links of the file
        for w in m.warnings:
            print(f"warning: {m.name}: {printable(w)}")
    from .report import write_report

    index = write_report(run, args.report)  # the pages and run.json, as a unit
    print(f"report: {index}")
    for c in run.failures:
        print(describe_failure(c))
    for t in run.round_trips:
        if not t.passed:
            print(f"round trip failed: {t.name}: {t.detail}")
    print("\n".join(verdict_lines(run)))
    return run.exit_code


def engines_command(args: argparse.Namespace) -> int:
    """Handler of ``zrp engines``: every registered engine, its version, the file formats its
    library reads itself, the quantities it computes and its tolerance class; then the
    registered engines that cannot be used here, and why."""
    from .registry import engines

    usable, unavailable = engines()
    rows = [("engine", "library", "version", "reads", "quantities", "tolerance")]
    for s in usable:
        every = set(s.quantities) >= set(QUANTITIES)
        looser = "; ".join(f"{q} {t:g}" for q, t in s.tolerances.items()) or "the run's"
        rows.append((s.name, s.library, s.library_version(),
                     ", ".join(s.readers) if s.from_file else "-",
                     "all" if every else ", ".join(s.quantities), looser))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for k, r in enumerate(rows):
        print("  ".join(x.ljust(w) for x, w in zip(r, widths, strict=True)).rstrip())
        if k == 0:
            print("  ".join("-" * w for w in widths))
    print(f"quantities: {', '.join(QUANTITIES)}")
    for s in usable:
        if s.tolerance_note:
            print(f"tolerance of {s.name}: {s.tolerance_note}")
    for name, why in unavailable.items():
        print(f"not available: {name}: {why}")
    return 0
