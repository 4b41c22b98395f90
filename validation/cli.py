"""``zrp validate``: compare the engines on random states, print, write a report.

Exit status (:attr:`ValidationRun.verdict`; every command of ``zrp`` uses the same table):

====  =====================================================================================
0     agree: every engine pair agrees on every quantity within the tolerance, and every
      converter round trip comes back
1     disagree: some pair disagrees (each quantity's worst disagreement is printed with its
      pair and worst state), or a round trip failed
2     bad input: raised as :class:`zrp.cli.BadInput` or :class:`zrp.ModelError` and printed
      by :mod:`zrp.cli` as one line on stderr; nothing is written
3     incomplete: an engine was not compared on some quantity, or fewer than two engines
      were (:mod:`zrp.validation.coverage`); the last lines say which engine was left out and
      why. ``--allow-missing ENGINE`` accepts a known gap (still printed)
====  =====================================================================================

What it prints: on stdout one line per cause of a disagreement (``cause: ...``), a digest
(:func:`digest`: one line per quantity, engine pairs folded when they agree), one
``disagree:`` line per disagreeing quantity, and the verdict lines last (:func:`verdict_lines`);
notes and model warnings on stderr. ``--quiet`` prints only the causes, the failures and the
verdict lines.

For CI, ``--json FILE`` writes :func:`summary_dict` (a small summary: verdict, exit code, per
quantity and engine pair the errors and tolerance, coverage, causes) and ``--junit FILE`` a
JUnit XML file (:func:`junit_xml`: one testcase per quantity and engine pair, a failure
carrying the worst state; one per round trip; one for the coverage). The full run is
``run.json`` beside the report.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from zrp.cli import BadInput
from zrp.errors import printable

from .compare import QUANTITIES, QuantityComparison, ValidationRun, _jsonable
from .quantities import DERIVATIVES, ROBOT
from .quantities import order as quantity_order
from .report import fmt_exact

#: version of the layout of :func:`summary_dict`
SUMMARY_SCHEMA = 1


def _fmt(x: float) -> str:
    return f"{x:.2e}" if math.isfinite(x) else "NaN or inf"


def _error(c: QuantityComparison) -> str:
    """A comparison's largest relative error; where an engine gave NaN, inf or nothing, on
    how many of the states."""
    if math.isfinite(c.max_rel):
        return f"{c.max_rel:.2e}"
    return f"not finite (NaN, inf or nothing from an engine on {c.histogram.nonfinite} of " \
           f"{c.states} states)"


def excess(c: QuantityComparison) -> str:
    """Why a comparison failed: its largest relative error against the tolerance, or the
    states without a finite value."""
    if math.isfinite(c.max_rel):
        return f"max relative error {c.max_rel:.2e} > tolerance {c.tolerance:g}"
    return f"relative error {_error(c)}"




def coverage_lines(run: ValidationRun) -> list[str]:
    """Which engines each quantity was compared between: one line when every quantity had the
    same engines, else one per set of engines, naming its quantities."""
    compared = run.coverage.compared
    if not compared:
        return []
    groups: dict[tuple[str, ...], list[str]] = {}
    for q, es in compared.items():
        groups.setdefault(tuple(es), []).append(q)
    if len(groups) == 1:
        engines = next(iter(groups))
        return [f"compared on every quantity: {', '.join(engines) or 'no engine'}"]
    return [f"compared on {', '.join(qs)}: {', '.join(es) or 'no engine'}"
            for es, qs in groups.items()]


#: a note an engine made (``"drake[ur5e.xml]: ..."``), and a library's warning in one
_ENGINE_NOTE = re.compile(r"([^\s\[\]:]+\[[^\]]*\]): (.*)", re.S)
_LIBRARY_WARNED = re.compile(r"(.*?)\s*warned(?: while computing)?: ", re.S)


def folded_notes(notes: list[str]) -> list[str]:
    """A model's notes as the terminal shows them: each engine's on one line (its notes
    joined by "; ", its library's warnings counted, not repeated: Drake's MJCF parser warns
    once per attribute it ignores), at the place of its first note; any other note as it is.
    The report and run.json keep every note as it was made.

    >>> for line in folded_notes(["a note", "drake[a.xml]: read by Drake",
    ...                           "drake[a.xml]: Drake's parser warned: x", "mujoco[a.xml]: "
    ...                           "read by MuJoCo", "drake[a.xml]: Drake's parser warned: y"]):
    ...     print(line)
    a note
    drake[a.xml]: read by Drake; Drake's parser warned 2 times (in the report)
    mujoco[a.xml]: read by MuJoCo
    """
    lines: list = []
    engines: dict[str, tuple[list[str], dict[str, int]]] = {}
    for note in notes:
        found = _ENGINE_NOTE.fullmatch(note)
        if found is None:
            lines.append(note)
            continue
        engine, text = found.groups()
        if engine not in engines:
            engines[engine] = ([], {})
            lines.append(engine)
        said, warned = engines[engine]
        library = _LIBRARY_WARNED.match(text)
        if library is None:
            said.append(text)
        else:
            who = library.group(1) or engine
            warned[who] = warned.get(who, 0) + 1
    out = []
    for line in lines:
        if line not in engines:
            out.append(line)
            continue
        said, warned = engines[line]
        said = said + [f"{who} warned {k} time{'s' if k > 1 else ''} (in the report)"
                       for who, k in warned.items()]
        out.append(f"{line}: {'; '.join(said)}")
    return out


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
        made = (f"the {n} comparisons made agree within {run.tolerance_text()}, but not every "
                "engine was compared" if n else "nothing was compared")
        lines.append(f"INCOMPLETE: {made} (above); --allow-missing ENGINE accepts a known gap")
    else:
        lines.append(f"all {n} comparisons agree within {run.tolerance_text()} "
                     f"({run.duration_s:.1f} s)")
    return lines


def causes(run: ValidationRun) -> list[str]:
    """Why engines disagree, one line each (``"cause: ..."``), when the run says."""
    return [str(c) for c in getattr(run, "causes", None) or []]


def _groups(comps: list[QuantityComparison]) -> dict[str, list[QuantityComparison]]:
    """Comparisons by model: each model's own first, then those across two models."""
    out: dict[str, list[QuantityComparison]] = {}
    for c in sorted(comps, key=lambda c: " vs " in c.model):
        out.setdefault(c.model, []).append(c)
    return out


def _worst(comps: list[QuantityComparison]) -> QuantityComparison:
    return max(comps, key=lambda c: c.max_rel)


def quantity_line(quantity: str, comps: list[QuantityComparison], width: int = 0) -> str:
    """One quantity's line of the digest: its verdict and how many engine pairs agree, with the
    largest error; the models (or pairs of models) whose pairs all agree are folded into one
    part, each one with disagreements is a part of its own, naming its worst pair."""
    groups = _groups(comps)
    several = len(groups) > 1
    agreeing = [g for g, cs in groups.items() if all(c.passed for c in cs)]
    parts = []
    if agreeing:
        cs = [c for g in agreeing for c in groups[g]]
        where = f"{', '.join(agreeing)}: " if several else ""
        parts.append(f"{where}{len(cs)} pair{'s' * (len(cs) > 1)}{' agree' * several}, max "
                     f"{_fmt(_worst(cs).max_rel)}")
    for group, cs in groups.items():
        if group in agreeing:
            continue
        bad = [c for c in cs if not c.passed]
        w = _worst(bad)
        where = f"{group}: " if several else ""
        parts.append(f"{where}{len(bad)} of {len(cs)} pairs disagree, max {_error(w)} "
                     f"({w.pair})")
    word = "agree" if len(agreeing) == len(groups) else "DISAGREE"
    return f"{quantity.ljust(width)}  {word.ljust(8)}  " + "; ".join(parts)


def digest(run: ValidationRun) -> str:
    """The terminal digest: the setting, one line per quantity, the round trips."""
    lines = [printable(f"model {m.name}: {m.n} joints ({m.joint_types}), {m.kind}, {m.source}"
                       if not m.whole else
                       f"model {m.name}: whole robot, {m.n} joints, nq {m.nq}, nv {m.nv}, "
                       f"{'floating' if m.floating_base else 'fixed'} base, {m.kind}, "
                       f"{m.source}")
             for m in run.models]
    lines.append(f"{run.states} states, seed {run.seed}, relative tolerance {run.tolerance:g}")
    by_q: dict[str, list[QuantityComparison]] = {}
    for c in run.comparisons:
        by_q.setdefault(c.quantity, []).append(c)
    order = quantity_order(by_q)
    width = max((len(q) for q in order), default=0)
    lines += [quantity_line(q, by_q[q], width) for q in order]
    if not run.comparisons:
        lines.append("(no comparisons)")
    lines += coverage_lines(run)
    ok = [t for t in run.round_trips if t.passed]
    if ok:
        lines.append(f"round trips: {len(ok)} of {len(run.round_trips)} come back "
                     f"({', '.join(t.name for t in ok)})")
    return "\n".join(lines)


def describe_failure(c: QuantityComparison, more: int = 0) -> str:
    """One line naming the quantity, the pair and the worst state (seed, index, values), and
    how many other pairs disagree on the quantity."""
    state = ", ".join(f"{k}={fmt_exact(v)}" for k, v in c.worst_state.items())
    also = f" (and {more} more pair{'s' * (more > 1)})" if more else ""
    return (f"disagree: {c.quantity}: {c.pair}{also} on model {c.model}: {excess(c)}; "
            f"worst state: seed {c.seed}, "
            f"index {c.worst_index}: {state}")


def failure_lines(run: ValidationRun) -> list[str]:
    """One ``disagree:`` line per disagreeing quantity (its worst pair), one per failed round
    trip."""
    by_q: dict[str, list[QuantityComparison]] = {}
    for c in run.failures:
        by_q.setdefault(c.quantity, []).append(c)
    lines = [describe_failure(_worst(cs), len(cs) - 1) for cs in by_q.values()]
    lines += [f"round trip failed: {t.name}: {t.detail}" for t in run.round_trips
              if not t.passed]
    return lines


def summary_dict(run: ValidationRun) -> dict:
    """The ``--json`` summary, plain JSON types:

    - ``schema`` (:data:`SUMMARY_SCHEMA`), ``verdict`` (``"agree"``, ``"disagree"``,
      ``"incomplete"``), ``exit_code`` (0, 1, 3), ``passed``;
    - ``command``, ``states``, ``seed``, ``tolerance``, ``duration_s``;
    - ``comparisons``: per quantity and engine pair ``quantity``, ``engine_a``, ``engine_b``,
      ``model``, ``passed``, ``max_rel``, ``max_abs`` (SI; null when not finite),
      ``tolerance``, ``worst`` (``index`` and ``state``: the inputs, SI);
    - ``round_trips``: ``name``, ``passed``, ``max_error``;
    - ``coverage`` (:meth:`zrp.validation.coverage.Coverage.to_dict`: the engines compared on
      each quantity, the gaps), ``incomplete`` (why the run is incomplete, one line each)
      and ``causes`` (list of ``"cause: ..."``, why engines disagree, where known);
    - ``models``: ``name``, ``path`` (null for the built-in arm), ``kind``, ``whole`` (the
      whole robot, not a chain), ``nq``, ``nv``, ``floating_base``, ``joints`` (names, in
      the order of q and v).
    """
    return _jsonable({
        "schema": SUMMARY_SCHEMA, "verdict": run.verdict, "exit_code": run.exit_code,
        "passed": run.passed, "command": run.command, "states": run.states, "seed": run.seed,
        "tolerance": run.tolerance, "duration_s": run.duration_s,
        "comparisons": [{"quantity": c.quantity, "engine_a": c.engine_a, "engine_b": c.engine_b,
                         "model": c.model, "passed": c.passed, "max_rel": c.max_rel,
                         "max_abs": c.max_abs, "tolerance": c.tolerance,
                         "worst": {"index": c.worst_index, "state": c.worst_state}}
                        for c in run.comparisons],
        "round_trips": [{"name": t.name, "passed": t.passed, "max_error": t.max_error}
                        for t in run.round_trips],
        "coverage": run.coverage.to_dict(), "incomplete": run.incomplete,
        "causes": causes(run),
        "models": [{"name": m.name, "path": m.source if m.kind != "builtin" else None,
                    "kind": m.kind, "whole": m.whole, "nq": m.nq, "nv": m.nv,
                    "floating_base": m.floating_base, "joints": list(m.joints)}
                   for m in run.models],
    })


def junit_xml(run: ValidationRun) -> str:
    """The run as JUnit XML: one testcase per quantity and engine pair (class
    ``zrp.validate.<quantity>``, name the pair), a failure carrying the worst state; one
    testcase per round trip (class ``zrp.validate.round_trip``) and one for the coverage
    (``zrp.validate.coverage``, failing when the run is incomplete)."""
    suite = ET.Element("testsuite", name="zrp validate", timestamp=run.started,
                       time=f"{run.duration_s:.3f}")
    props = ET.SubElement(suite, "properties")
    for k in ("command", "states", "seed", "tolerance"):
        ET.SubElement(props, "property", name=k, value=str(getattr(run, k)))
    ET.SubElement(props, "property", name="verdict", value=run.verdict)
    failures = 0
    for c in run.comparisons:
        case = ET.SubElement(suite, "testcase", classname=f"zrp.validate.{c.quantity}",
                             name=f"{c.pair} on {c.model}", time="0")
        if not c.passed:
            failures += 1
            f = ET.SubElement(case, "failure", type="disagree",
                              message=f"{c.quantity}: {excess(c)}")
            f.text = describe_failure(c)
    for t in run.round_trips:
        case = ET.SubElement(suite, "testcase", classname="zrp.validate.round_trip",
                             name=t.name, time="0")
        if not t.passed:
            failures += 1
            ET.SubElement(case, "failure", type="round trip", message=t.detail).text = t.detail
    case = ET.SubElement(suite, "testcase", classname="zrp.validate.coverage",
                         name="every requested engine compared on every quantity", time="0")
    if run.incomplete:
        failures += 1
        ET.SubElement(case, "failure", type="incomplete",
                      message=run.incomplete[0]).text = "\n".join(run.incomplete)
    if causes(run):
        ET.SubElement(suite, "system-out").text = "\n".join(causes(run))
    suite.set("tests", str(len(run.comparisons) + len(run.round_trips) + 1))
    suite.set("failures", str(failures))
    suite.set("errors", "0")
    root = ET.Element("testsuites", name="zrp validate", tests=suite.get("tests"),
                      failures=str(failures), errors="0")
    root.append(suite)
    ET.indent(root)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, "unicode") + "\n"


def _output_file(option: str, value: str | None, inputs: list) -> Path | None:
    """A file to write after the run, checked before it (:func:`zrp.files.check_output_file`:
    its directory exists, it is not a directory nor one of the models)."""
    if value is None:
        return None
    from zrp.files import OutputError, check_output_file

    try:
        check_output_file(value, inputs)
    except OutputError as exc:
        raise BadInput(f"{option} {value}: {exc.strerror}") from None
    return Path(value)


def validate_command(args: argparse.Namespace) -> int:
    """Handler of ``zrp validate`` (arguments: see :func:`zrp.cli.build_parser`)."""
    from .run import ModelFile, check_engine_names, validate

    if args.states < 1:
        raise BadInput(f"--states must be at least 1, got {args.states}")
    if args.seed < 0:
        raise BadInput(f"--seed must be a non-negative integer, got {args.seed}")
    if not (args.tolerance >= 0 and math.isfinite(args.tolerance)):
        raise BadInput(f"--tolerance must be a finite number >= 0, got {args.tolerance}")
    if args.workers is not None and args.workers < 1:
        raise BadInput(f"--workers must be at least 1, got {args.workers}")
    if args.workers is not None and args.scheduler is not None:
        raise BadInput("--workers is for the embedded cluster; --scheduler "
                       f"{args.scheduler} brings its own workers")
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
    save_states = _output_file("--save-states", args.save_states, args.models)
    json_file = _output_file("--json", args.json, args.models)
    junit_file = _output_file("--junit", args.junit, args.models)
    models = list(args.models)
    if (args.base_link or args.tip_link) and not (models or args.robot):
        raise BadInput("--base-link and --tip-link apply to model files only (the paper's "
                       "arm is one chain)")
    if args.robot:
        from zrp.converters.robots import robot, robot_path

        r = robot(args.robot)
        models.append(ModelFile(robot_path(args.robot), args.base_link or r.base_link,
                                args.tip_link or r.tip_link))
    command = " ".join(["zrp", "validate", *args.models,
                        *(["--robot", args.robot] if args.robot else []),
                        *(["--floating-base"] if args.floating_base else []),
                        "--states", str(args.states), "--seed", str(args.seed),
                        "--tolerance", str(args.tolerance)]
                       + (["--base-link", args.base_link] if args.base_link else [])
                       + (["--tip-link", args.tip_link] if args.tip_link else [])
                       + (["--engines", ",".join(engines)] if engines else [])
                       + [x for name in allowed for x in ("--allow-missing", name)])
    from zrp.files import write_atomically

    from .cluster import connect, cores
    from .report import write_report
    from .run import progress_bar

    client = None
    if args.scheduler is not None:  # reached before the work: a wrong address is bad input
        try:
            client = connect(args.scheduler)
        except ValueError as exc:
            raise BadInput(f"--scheduler {args.scheduler}: {exc}") from None
    bar = progress_bar(args.states, args.no_progress or args.quiet)
    try:
        # (where the chunks run is not part of the command: it does not change the results)
        run = validate(models, states=args.states, seed=args.seed, tolerance=args.tolerance,
                       progress=bar, base_link=args.base_link, tip_link=args.tip_link,
                       command=command, engines=engines, allow_missing=allowed,
                       save_states=save_states, client=client,
                       floating_base=args.floating_base,
                       workers=1 if client is not None else args.workers or cores())
        bar.set_description_str("zrp validate: writing the report")
        index = write_report(run, args.report)  # the pages and run.json, as a unit
        if json_file is not None:
            write_atomically(json_file, json.dumps(summary_dict(run), indent=1) + "\n")
        if junit_file is not None:
            write_atomically(junit_file, junit_xml(run))
    finally:
        bar.close()
        if client is not None:
            client.close()
    for line in causes(run):  # why they differ, first
        print(line)
    if not args.quiet:
        for name, why in run.unavailable.items():
            print(f"note: engine {name} not compared: {why}", file=sys.stderr)
        for m in run.models:
            for note in folded_notes(m.notes):
                # notes name links of the file: escaped
                print(f"note: {m.name}: {printable(note)}", file=sys.stderr)
            for w in m.warnings:
                print(f"warning: {m.name}: {printable(w)}", file=sys.stderr)
        print(digest(run))
        print(f"report: {index}")
    for line in failure_lines(run) + verdict_lines(run):
        print(line)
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
    # whole robots: the engines with a whole-robot adapter, and what each computes there
    every = [q for q in ROBOT if q not in DERIVATIVES]
    whole = [s.name + ("" if set(s.robot_quantities) >= set(every)
                       else f" ({', '.join(s.robot_quantities)})")
             for s in usable if s.from_robot is not None]
    if whole:
        print(f"whole robots (a file without a chain): {'; '.join(whole)}; quantities: "
              f"{', '.join(every)}")
    chains = [s.name for s in usable if s.from_robot is None]
    if chains:
        print(f"chains only: {', '.join(chains)}")
    for s in usable:
        if s.tolerance_note:
            print(f"tolerance of {s.name}: {s.tolerance_note}")
    for name, why in unavailable.items():
        print(f"not available: {name}: {why}")
    return 0
