"""The HTML report of a validation run: ``zrp validate`` writes it to ``reports/index.html``.

One self-contained page per run (and, when several models were validated, one page per model
linked from ``index.html``): figures are inline SVG, styles are inline CSS, nothing is fetched
from the network and nothing needs JavaScript, so the page can be mailed, archived or opened
from a CI artefact as it is.

The page reads top down in the order an engineer asks the questions:

1. the verdict: do the engines agree, per quantity and engine pair, against which tolerance; a
   disagreement is spelled out right there (quantity, pair, error against tolerance, worst state);
   which engines each quantity was compared between, and each engine left out with the reason
   (a run that left one out is INCOMPLETE, never "agree": :mod:`zrp.validation.coverage`);
2. what was compared: models, engines and versions, the exact command and seed to rerun;
3. the distribution of the per-state relative errors of each quantity and engine pair;
4. the worst state of every comparison;
5. for the paper's arm, the worked example of its section 3 (Figures 5 to 8), with Pinocchio's
   and MuJoCo's torques over zrp's, and its checks;
6. converter round trips;
7. throughput of each engine, measured in the same run.

Data and rendering are kept apart: each ``section_*(run)`` returns a context dict of plain values
(and arrays for the figures), each ``render_*(context)`` turns one into HTML with f-strings and
:func:`html.escape`. Figures are drawn in :mod:`zrp.validation.report_figures`.
"""

from __future__ import annotations

import html
import math
import platform
import re
import string
from collections.abc import Iterable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import quantities, report_figures
from .compare import QuantityComparison, ValidationRun

#: disagreements spelled out in full at the top of the page: the worst of each quantity, the
#: worst quantity first (the verdict table above them marks every one)
MAX_DETAILED_FAILURES = 4
#: components of the two engines' values listed for a disagreement, the largest differences
MAX_COMPONENTS = 6


def esc(value: object) -> str:
    """HTML-escaped text of any value."""
    return html.escape(str(value), quote=True)


# -- number formatting ---------------------------------------------------------------------------


def fmt_error(x: float) -> str:
    """An error to 3 significant digits (``2.67e-15``); exact zero and non-finite spelled."""
    x = float(x)
    if math.isnan(x):
        return "NaN"
    return report_figures.sci(x, 3, strip=False)


def fmt_tolerance(x: float) -> str:
    """A tolerance as given: ``1e-9``, ``2.5e-6``, ``0.01``."""
    x = float(x)
    return f"{x:g}" if 1e-3 <= abs(x) < 1e4 else report_figures.sci(x, 6)


def fmt_vector(values: Iterable[float], digits: int = 6) -> str:
    """``[a, b, ...]`` with ``digits`` significant digits."""
    return "[" + ", ".join(f"{float(v):.{digits}g}" for v in values) + "]"


def fmt_exact(values: Iterable[float]) -> str:
    """``[a, b, ...]`` with every digit needed to recover the floats (copyable into Python)."""
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def fmt_us(x: float) -> str:
    x = float(x)
    return f"{x:.3g}" if x < 100 else f"{x:.0f}"


def slug(name: str) -> str:
    """File-name-safe form of a model name: ``"ur5_robot.urdf"`` -> ``"ur5-robot-urdf"``."""
    s = re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")
    return s or "model"


def short_engine(engine: str, model: str) -> str:
    """``"zrp[puma-type]"`` -> ``"zrp"`` on the page of model ``puma-type``."""
    suffix = f"[{model}]"
    return engine[: -len(suffix)] if engine.endswith(suffix) and engine != suffix else engine


def _pair_label(c: QuantityComparison) -> str:
    return f"{short_engine(c.engine_a, c.model)} vs {short_engine(c.engine_b, c.model)}"


_quantity_order = quantities.order


def _unique(items: Iterable[str]) -> list[str]:
    return list(dict.fromkeys(items))


def _groups(run: ValidationRun) -> list[str]:
    """The comparisons' model groups (a model, or "a vs b"), those with disagreements first."""
    groups = _unique(c.model for c in run.comparisons)
    failing = {c.model for c in run.failures}
    return [g for g in groups if g in failing] + [g for g in groups if g not in failing]


def _severity(c: QuantityComparison) -> float:
    """How far beyond its tolerance a comparison is (inf for non-finite values)."""
    if not math.isfinite(c.max_rel):
        return math.inf
    return c.max_rel / c.tolerance if c.tolerance > 0 else math.inf


# -- restricting a run to one model --------------------------------------------------------------


def concerns(run: ValidationRun, c: QuantityComparison, model: str) -> bool:
    """Whether a comparison involves a model: its states are the model's, or one of its two
    engines computes the model (a comparison across two descriptions of the same arm)."""
    engine_model = {e.name: e.model for e in run.engines}
    return model in (c.model, engine_model.get(c.engine_a), engine_model.get(c.engine_b))


def model_view(run: ValidationRun, model: str) -> ValidationRun:
    """The part of a run that concerns one model: its engines and timings, and every
    comparison one of its engines takes part in (so also those against the other models)."""
    engines = [e for e in run.engines if e.model == model]
    comparisons = [c for c in run.comparisons if concerns(run, c, model)]
    involved = {e.name for e in engines} | {x for c in comparisons
                                            for x in (c.engine_a, c.engine_b)}
    own = {r for r in run.coverage.requested if r.endswith(f"[{model}]")}
    return replace(
        run,
        models=[m for m in run.models if m.name == model],
        engines=engines,
        comparisons=comparisons,
        throughput=[t for t in run.throughput if t.model == model],
        coverage=run.coverage.restrict(involved | own),
        # its own round trips (named "<model>: ZRP -> ... -> ZRP"): another model's failed
        # round trip is not this model's verdict
        round_trips=[t for t in run.round_trips if t.name.startswith(f"{model}: ")],
    )


def model_pages(run: ValidationRun) -> dict[str, str]:
    """Model name -> page file name, for runs of several models (empty for one model)."""
    names = _unique(m.name for m in run.models)
    if len(names) <= 1:
        return {}
    pages: dict[str, str] = {}
    for name in names:
        base = slug(name)
        if base == "index":
            base = "model-index"
        candidate, k = base, 2
        while f"{candidate}.html" in pages.values():
            candidate, k = f"{base}-{k}", k + 1
        pages[name] = f"{candidate}.html"
    return pages


# -- section contexts: data only -----------------------------------------------------------------


def section_verdict(run: ValidationRun, pages: dict[str, str] | None = None) -> dict:
    """Overall verdict, the verdict per model, quantity and engine pair, and the disagreements.

    Args:
        run: the run (or one model's view of it).
        pages: model name -> page file, to link each model's table to its page.
    """
    pages = pages or {}
    failures = sorted(run.failures, key=_severity, reverse=True)
    tables = []
    for model in _groups(run):
        comps = [c for c in run.comparisons if c.model == model]
        quantities = _quantity_order(c.quantity for c in comps)
        cells = {(_pair_label(c), c.quantity): c for c in comps}
        rows = []
        for pair in _unique(_pair_label(c) for c in comps):
            row = []
            for q in quantities:
                c = cells.get((pair, q))
                row.append(None if c is None else {
                    "passed": bool(c.passed), "max_rel": c.max_rel, "tolerance": c.tolerance,
                    "max_abs": c.max_abs,
                })
            rows.append({"pair": pair, "cells": row})
        tables.append({"model": model, "page": pages.get(model), "quantities": quantities,
                       "rows": rows, "passed": all(c.passed for c in comps),
                       "is_model": model in {m.name for m in run.models}})
    # the worst disagreement of each quantity in full, the worst quantity first
    worst: dict[str, QuantityComparison] = {}
    for c in failures:
        worst.setdefault(c.quantity, c)
    detailed = list(worst.values())[:MAX_DETAILED_FAILURES]
    return {
        "passed": run.passed,
        "verdict": run.verdict,
        "incomplete": run.incomplete,
        "accepted": run.coverage.accepted(),
        "coverage": section_coverage(run),
        "comparisons": len(run.comparisons),
        "failed": len(failures),
        "tolerance": run.tolerance,
        "tolerance_text": run.tolerance_text(),
        "states": run.states,
        "seed": run.seed,
        "engines": _unique(e.kind for e in run.engines),
        "models": [m.name for m in run.models],
        "warnings": {m.name: len(m.warnings) for m in run.models if m.warnings},
        "round_trip_failures": [r.name for r in run.round_trips if not r.passed],
        "tables": tables,
        "failures": [_failure(c) for c in detailed],
        "more_failures": len(failures) - len(detailed),
    }


def section_coverage(run: ValidationRun) -> dict | None:
    """Which engines each quantity was compared between: rows quantities, columns the requested
    engines, and each gap's reason (None for a run recorded without coverage)."""
    cov = run.coverage
    if not cov.requested:
        return None
    reason = {(g.engine, q): g for g in cov.gaps for q in g.quantities}
    rows = []
    for q, engines in cov.compared.items():
        cells = []
        for e in cov.requested:
            g = reason.get((e, q))
            cells.append({"compared": e in engines, "reason": g.reason if g else "",
                          "allowed": bool(g and g.allowed)})
        rows.append({"quantity": q, "cells": cells, "count": len(engines)})
    return {"engines": list(cov.requested), "rows": rows,
            "gaps": [{"engine": g.engine, "reason": g.reason, "allowed": g.allowed,
                      "quantities": list(g.quantities)} for g in cov.gaps]}


def _failure(c: QuantityComparison) -> dict:
    """A disagreement in full: errors, worst state, the components that differ most there."""
    values = {k: np.asarray(v, float) for k, v in c.worst_values.items()}
    components, engines = [], (c.engine_a, c.engine_b)
    if len(values) == 2:
        (name_a, va), (name_b, vb) = values.items()
        if va.shape == vb.shape and va.size:
            names = quantities.component_names(c.quantity, va.size)
            with np.errstate(invalid="ignore"):
                diff = np.abs(va - vb)
            order = np.argsort(-np.nan_to_num(diff, nan=np.inf))[:MAX_COMPONENTS]
            order = [k for k in order if not diff[k] == 0] or list(order[:1])
            components = [{"name": names[k], "a": float(va[k]), "b": float(vb[k]),
                           "diff": float(diff[k])} for k in order]
            engines = (name_a, name_b)
    return {
        "quantity": c.quantity, "engine_a": c.engine_a, "engine_b": c.engine_b,
        "model": c.model, "max_rel": c.max_rel, "tolerance": c.tolerance,
        "ratio": _severity(c), "max_abs": c.max_abs, "floor": c.floor, "seed": c.seed,
        "index": int(c.worst_index), "states": int(c.states),
        "state": {k: list(map(float, v)) for k, v in c.worst_state.items()},
        "components": components, "component_engines": engines,
    }


def section_models(run: ValidationRun, pages: dict[str, str]) -> dict:
    """Links to the per-model pages of a run of several models, with each model's verdict."""
    rows = []
    for m in run.models:
        comps = [c for c in run.comparisons if concerns(run, c, m.name)]
        own = [c for c in comps if c.model == m.name]
        across = [c for c in comps if c.model != m.name]
        rows.append({"name": m.name, "page": pages.get(m.name), "kind": m.kind,
                     "verdict": model_view(run, m.name).verdict,
                     "source": m.source, "n": m.n, "joint_types": m.joint_types,
                     "own": (len(own), sum(not c.passed for c in own)),
                     "across": (len(across), sum(not c.passed for c in across)),
                     "warnings": len(m.warnings)})
    return {"rows": rows}


def section_setup(run: ValidationRun) -> dict:
    """What was compared and how to reproduce it."""
    import zrp

    return {
        "command": run.command,
        "seed": run.seed,
        "states": run.states,
        "tolerance": run.tolerance,
        "started": run.started,
        "duration_s": run.duration_s,
        "models": [{"name": m.name, "source": m.source, "kind": m.kind, "n": m.n,
                    "joint_types": m.joint_types, "notes": list(m.notes),
                    "warnings": list(m.warnings)} for m in run.models],
        "engines": [{"name": e.name, "library": e.library or e.kind, "version": e.version,
                     "model": e.model, "reader": e.reader,
                     "tolerance": _tolerance_text(e.tolerances, e.tolerance_note, run.tolerance)}
                    for e in run.engines],
        "unavailable": dict(run.unavailable),
        "environment": f"zrp {zrp.__version__}, Python {platform.python_version()}, "
                       f"numpy {np.__version__}, {platform.system()} {platform.machine()}",
    }


def _tolerance_text(tolerances: dict[str, float], note: str, run_tolerance: float) -> str:
    """An engine's tolerance class in words: the run's, or the quantities held to more."""
    looser = {q: t for q, t in tolerances.items() if t > run_tolerance}
    if not looser:
        return "the run's"
    return ("; ".join(f"{q} {fmt_tolerance(t)}" for q, t in looser.items())
            + (f" ({note})" if note else ""))


def error_axis(run: ValidationRun) -> tuple[float, float]:
    """The x-axis of every error distribution of a run's report, one for all so that they can
    be compared by eye (:func:`zrp.validation.report_figures.decade_range` of every comparison)."""
    return report_figures.decade_range([c.histogram for c in run.comparisons], run.tolerance)


def section_errors(run: ValidationRun) -> dict:
    """Histograms of the per-state relative errors of each quantity, grouped by quantity, one
    entry per pair, all on one x-axis (:func:`error_axis`)."""
    figures = []
    for model in _groups(run):
        comps = [c for c in run.comparisons if c.model == model]
        for q in _quantity_order(c.quantity for c in comps):
            qc = [c for c in comps if c.quantity == q]
            figures.append({
                "id": f"errors-{slug(model)}-{q}",
                "quantity": q,
                "model": model,
                "tolerance": max(c.tolerance for c in qc),
                "pairs": [(_pair_label(c), c.histogram, c.max_rel) for c in qc],
                "passed": all(c.passed for c in qc),
            })
    return {"figures": figures, "several_models": len({f["model"] for f in figures}) > 1,
            "xlim": error_axis(run)}


def section_worst_states(run: ValidationRun) -> dict:
    """The state with the largest relative error of every comparison."""
    rows = []
    for model in _groups(run):
        comps = [c for c in run.comparisons if c.model == model]
        for q in _quantity_order(c.quantity for c in comps):
            for c in (c for c in comps if c.quantity == q):
                rows.append({
                    "model": model, "quantity": q, "pair": _pair_label(c),
                    "passed": bool(c.passed), "max_rel": c.max_rel, "max_abs": c.max_abs,
                    "seed": c.seed, "index": int(c.worst_index),
                    "state": {k: list(map(float, v)) for k, v in c.worst_state.items()},
                })
    return {"rows": rows, "several_models": len({r["model"] for r in rows}) > 1,
            "seed": run.seed, "states": run.states}


#: the paper's Figures 5 to 8: key in the worked-example record, title, default y label (the
#: record's "units" entry overrides it: zrp.validation.run gives the torques in the paper's lbf in),
#: and what the paper says of the figure
WORKED_FIGURES = (
    ("q", "Figure 5: joint values q", "q (rad)",
     "The paper: q4 makes a full turn (2\u03c0) while the other joints return to their "
     "starting values; q3 changes very little."),
    ("qd", "Figure 6: joint rates q\u0307", "q\u0307 (rad/s)",
     "Joint rates from the hand's velocity (eqs 35, 36)."),
    ("qdd", "Figure 7: joint accelerations q\u0308", "q\u0308 (rad/s\u00b2)",
     "Joint accelerations from the hand's acceleration (eqs 37, 38)."),
    ("tau", "Figure 8: joint torques \u03c4", "\u03c4 (N m)",
     "The paper: actuators 2 and 3 carry most of the gravity load, and the torques at the start "
     "and the end are the static equilibrium values."),
)


def section_worked_example(run: ValidationRun) -> dict | None:
    """The paper's section-3 example, or None when the run has none."""
    w = run.worked_example
    if not w:
        return None
    t = np.asarray(w["t"], float)
    tau = np.asarray(w["tau"], float)
    others = []
    # run.json written before the engine registry kept tau_pinocchio, tau_mujoco
    tau_of = w["tau_of"] if "tau_of" in w else {k[4:]: v for k, v in w.items()
                                                 if k.startswith("tau_") and v is not None}
    labels = w.get("labels") or {}
    for kind, values in tau_of.items():
        other = np.asarray(values, float)
        diff = np.abs(other - tau)
        others.append({"key": kind, "engine": labels.get(kind, kind), "values": other,
                       "max_abs": float(np.max(diff)) if diff.size else 0.0,
                       "max_rel": float(np.max(diff) / max(np.max(np.abs(tau)), 1e-300))
                       if diff.size else 0.0})
    units = dict(w.get("units") or {})
    tau_label = units.get("tau", WORKED_FIGURES[-1][2])
    unit = re.search(r"\(([^()]*)\)\s*$", tau_label)
    figures = []
    for key, title, ylabel, caption in WORKED_FIGURES:
        if w.get(key) is None:
            continue
        figures.append({"id": f"worked-{key}", "key": key, "title": title, "caption": caption,
                        "ylabel": units.get(key, ylabel), "values": np.asarray(w[key], float)})
    return {
        "t": t,
        "figures": figures,
        "overlays": others,
        "checks": [{"name": c["name"], "passed": bool(c["passed"]), "detail": c.get("detail", "")}
                   for c in w.get("checks", [])],
        "steps": int(t.size),
        "duration": float(t[-1] - t[0]) if t.size else 0.0,
        "tau_unit": unit.group(1) if unit else "",
    }


def section_round_trips(run: ValidationRun) -> dict:
    return {"rows": [{"name": r.name, "passed": bool(r.passed), "max_error": r.max_error,
                      "detail": r.detail} for r in run.round_trips]}


def section_throughput(run: ValidationRun) -> dict:
    """Time per state of every engine and quantity, and each engine's ratio to zrp's."""
    tables = []
    for model in _unique(t.model for t in run.throughput):
        ts = [t for t in run.throughput if t.model == model]
        engines = _unique(t.engine for t in ts)
        kind = {e.name: e.kind for e in run.engines}
        base = next((e for e in engines if kind.get(e) == "zrp"), None)
        times = {(t.quantity, t.engine): t for t in ts}
        rows = []
        for q in _quantity_order(t.quantity for t in ts):
            ref = times.get((q, base))
            cells = []
            for e in engines:
                t = times.get((q, e))
                ratio = (t.us_per_state / ref.us_per_state
                         if t is not None and ref is not None and ref.us_per_state > 0 else None)
                cells.append(None if t is None else {"us": t.us_per_state, "ratio": ratio,
                                                     "states": t.states})
            rows.append({"quantity": q, "cells": cells})
        tables.append({"model": model, "engines": [short_engine(e, model) for e in engines],
                       "reference": short_engine(base, model) if base else None, "rows": rows})
    return {"tables": tables}


# -- rendering -----------------------------------------------------------------------------------


def _badge(passed: bool, yes: str = "agree", no: str = "DISAGREE") -> str:
    mark, cls, word = ("\u2713", "ok", yes) if passed else ("\u2717", "bad", no)
    return f'<span class="badge {cls}">{mark} {esc(word)}</span>'


def verdict_badge(verdict: str) -> str:
    """A run's verdict (:attr:`ValidationRun.verdict`) as a badge: agree, DISAGREE, INCOMPLETE;
    a survey's "empty" (a file with no moving joint) as a plain "nothing to check"; any other
    word (``refused``) in the colours of a failure."""
    if verdict == "incomplete":
        return '<span class="badge incomplete">? INCOMPLETE</span>'
    if verdict == "empty":
        return '<span class="badge none">&ndash; nothing to check</span>'
    return _badge(verdict == "agree", no="DISAGREE" if verdict == "disagree" else verdict)


def render_verdict(ctx: dict) -> str:
    n, failed = ctx["comparisons"], ctx["failed"]
    tol = fmt_tolerance(ctx["tolerance"])
    if ctx["verdict"] == "agree":
        cls, mark, word = "ok", "&#10003;", "AGREE"
        within = ctx.get("tolerance_text", tol)
        summary = f"all {n} comparisons agree within the relative tolerance {within}"
    elif ctx["verdict"] == "incomplete":
        cls, mark, word = "incomplete", "?", "INCOMPLETE"
        summary = ("not every engine was compared on every quantity, so agreement is not shown"
                   + (f" (the {n} comparisons made agree within {tol})" if n else
                      " (nothing was compared)"))
    elif failed:
        cls, mark, word = "bad", "&#10007;", "DISAGREE"
        summary = (f"{failed} of {n} comparisons disagree: their largest relative error "
                   f"exceeds the tolerance {tol}")
    else:
        cls, mark, word = "bad", "&#10007;", "FAIL"
        summary = f"all {n} comparisons agree within {tol}, but a converter round trip failed"
    scope = (f"{', '.join(ctx['engines'])} on {', '.join(ctx['models'])}; "
             f"{ctx['states']} random states, seed {ctx['seed']}.")
    out = [f'<section id="verdict" class="verdict {cls}">',
           '<h2>Verdict</h2>',
           f'<p class="banner {cls}"><strong>{mark} {word}</strong> {esc(summary)}.</p>',
           f'<p class="scope">{esc(scope)}']
    if ctx["warnings"]:
        found = ", ".join(f"{k} warning{'s' if k > 1 else ''} on {esc(m)}"
                          for m, k in ctx["warnings"].items())
        out[-1] += (f' <span class="warn-text">Model checks: {found}, see '
                    '<a href="#setup">What was compared</a>; engines agreeing does not make a '
                    'model physical.</span>')
    out[-1] += "</p>"
    if ctx["incomplete"] or ctx["accepted"]:
        out.append('<ul class="gaps">'
                   + "".join(f'<li class="gap">INCOMPLETE: {esc(x)}</li>'
                             for x in ctx["incomplete"])
                   + "".join(f'<li class="accepted">Missing: {esc(x)}</li>'
                             for x in ctx["accepted"]) + "</ul>")
    if ctx["coverage"]:
        out.append(_render_coverage(ctx["coverage"]))
    if ctx["round_trip_failures"]:
        out.append('<p class="bad-text">Failed converter round trips: '
                   + esc(", ".join(ctx["round_trip_failures"]))
                   + ' (see <a href="#round-trips">Converter round trips</a>).</p>')
    for table in ctx["tables"]:
        out.append(_render_verdict_table(table, len(ctx["tables"]) > 1, ctx["tolerance"]))
    if ctx["tables"]:
        out.append(f'<p class="note">Each cell: the largest relative error over the states, '
                   f'against the tolerance {esc(tol)}.</p>')
    for f in ctx["failures"]:
        out.append(_render_failure(f))
    if ctx["more_failures"]:
        out.append(f'<p class="bad-text">{ctx["more_failures"]} more disagreeing comparisons '
                   'are marked in the table above; their worst states are in '
                   '<a href="#worst-states">Worst states</a>.</p>')
    out.append("</section>")
    return "\n".join(out)


#: said of a comparison without a finite error
_NO_VALUE = ("An engine computed no value or a non-finite one on some state (see the model "
             "notes under What was compared). ")
#: which arm the states are drawn on (zrp.validation.run draws them on the first model)
_STATES_ARM = ", with <code>arm</code> the first model validated"


def _render_failure(f: dict) -> str:
    ratio = f["ratio"]
    times = "" if not math.isfinite(ratio) else \
        f" ({report_figures.sci(ratio, 2)} times the tolerance)"
    state_rows = "".join(
        f'<tr><th>{esc(k)}</th><td class="mono">{esc(fmt_exact(v))}</td></tr>'
        for k, v in f["state"].items())
    parts = [
        '<div class="failure">',
        f'<h3>&#10007; Disagreement: <code>{esc(f["quantity"])}</code>, {esc(f["engine_a"])} vs '
        f'{esc(f["engine_b"])}</h3>',
        f'<p>{_NO_VALUE if not math.isfinite(f["max_rel"]) else ""}'
        f'Largest relative error <b class="bad-text">{esc(fmt_error(f["max_rel"]))}</b> '
        f'against the tolerance <b>{esc(fmt_tolerance(f["tolerance"]))}</b>{esc(times)}; '
        f'largest absolute error {esc(fmt_error(f["max_abs"]))} (SI units; the relative '
        f'error\'s denominator is at least {esc(fmt_error(f["floor"]))}).</p>',
        f'<p>Worst state: <b>seed {f["seed"]}, index {f["index"]}</b> of {f["states"]} states '
        f'({esc(f["model"])}), that is <code>zrp.validation.states.state_at(arm.to_si(), '
        f'{f["states"]}, {f["seed"]}, {f["index"]})</code>{_STATES_ARM}. '
        'Inputs (SI):</p>',
        f'<table class="state">{state_rows}</table>',
    ]
    if f["components"]:
        a, b = f["component_engines"]
        rows = "".join(
            f'<tr><td class="mono">{esc(c["name"])}</td><td class="num">{c["a"]:.10g}</td>'
            f'<td class="num">{c["b"]:.10g}</td><td class="num">{esc(fmt_error(c["diff"]))}</td>'
            '</tr>' for c in f["components"])
        parts.append(
            '<p>Where the values differ most at that state:</p>'
            f'<table class="grid compact"><thead><tr><th>component</th><th>{esc(a)}</th>'
            f'<th>{esc(b)}</th><th>|difference|</th></tr></thead><tbody>{rows}</tbody></table>')
    parts.append("</div>")
    return "\n".join(parts)


def _render_coverage(cov: dict) -> str:
    """Quantities x requested engines: compared, or not and why (one line when every engine
    was compared on every quantity)."""
    if not cov["gaps"]:
        return (f'<p class="coverage">Compared on every quantity: '
                f'{esc(", ".join(cov["engines"]))}.</p>')
    head = "".join(f"<th>{esc(e)}</th>" for e in cov["engines"])
    body = []
    for r in cov["rows"]:
        cells = []
        for c in r["cells"]:
            if c["compared"]:
                cells.append('<td class="cov ok">\u2713 compared</td>')
            else:
                cls = "na" if c["allowed"] else "cov incomplete"
                word = "missing (allowed)" if c["allowed"] else "\u2717 not compared"
                cells.append(f'<td class="{cls}" title="{esc(c["reason"])}">{word}</td>')
        body.append(f'<tr><th><code>{esc(r["quantity"])}</code></th>{"".join(cells)}'
                    f'<td class="num">{r["count"]}</td></tr>')
    return ('<table class="grid coverage"><caption>Coverage: the engines each quantity was '
            f'compared between</caption><thead><tr><th>quantity</th>{head}<th>engines</th>'
            f'</tr></thead><tbody>{"".join(body)}</tbody></table>')


def _render_verdict_table(t: dict, show_model: bool, tolerance: float) -> str:
    """Rows: engine pairs; columns: quantities; a cell: agree or DISAGREE, in words and colour,
    and the largest relative error (its tolerance too when it is not the run's)."""
    head = "".join(f"<th><code>{esc(q)}</code></th>" for q in t["quantities"])
    body = []
    for row in t["rows"]:
        cells = []
        for c in row["cells"]:
            if c is None:
                cells.append('<td class="na">not compared</td>')
                continue
            cls = "ok" if c["passed"] else "bad"
            word = "\u2713 agree" if c["passed"] else "\u2717 DISAGREE"
            tol = "" if c["tolerance"] == tolerance else \
                f' {"&le;" if c["passed"] else "&gt;"} {esc(fmt_tolerance(c["tolerance"]))}'
            cells.append(f'<td class="cell {cls}"><span class="word">{word}</span> '
                         f'<span class="num">{esc(fmt_error(c["max_rel"]))}{tol}</span></td>')
        body.append(f'<tr><th class="pair">{esc(row["pair"])}</th>{"".join(cells)}</tr>')
    caption = ""
    if show_model:
        name = esc(t["model"])
        link = f'<a href="{esc(t["page"])}">{name}</a>' if t["page"] else name
        kind = "Model" if t["is_model"] else "Across models:"
        caption = f"<caption>{kind} {link}: {_badge(t['passed'])}</caption>"
    return (f'<table class="grid verdict-table">{caption}<thead><tr><th>engine pair</th>{head}'
            f'</tr></thead><tbody>{"".join(body)}</tbody></table>')


def render_causes(run: ValidationRun) -> str:
    """"Why they differ": the run's ``cause:`` lines (:mod:`zrp.validation.causes`), or nothing."""
    causes = getattr(run, "causes", [])
    if not causes:
        return ""
    items = "".join(f"<li><code>{esc(c)}</code></li>" for c in causes)
    return ('<section id="causes"><h2>Why they differ</h2><p>From the descriptions (as '
            '<code>zrp diff</code> says it), from what the engines\' loaders did, and from '
            'the parameters identified from each engine\'s torques.</p>'
            f'<ul class="causes">{items}</ul></section>')


def render_models(ctx: dict) -> str:
    rows = []
    for r in ctx["rows"]:
        name = esc(r["name"])
        link = f'<a href="{esc(r["page"])}">{name}</a>' if r["page"] else name
        cells = []
        for k, (total, failed) in enumerate((r["own"], r["across"])):
            badge = (verdict_badge("incomplete") if k == 0 and not failed
                     and r["verdict"] == "incomplete" else _badge(failed == 0))
            cells.append(f'<td>{badge} <span class="num">{failed} of {total} disagree</span>'
                         '</td>' if total else '<td class="na">none</td>')
        rows.append(f'<tr><td>{link}</td>{"".join(cells)}'
                    f'<td>{esc(r["kind"])}</td><td>{r["n"]} ({esc(r["joint_types"])})</td>'
                    f'<td class="num">{r["warnings"]}</td><td class="src">{esc(r["source"])}</td>'
                    '</tr>')
    return ('<section id="models"><h2>Models</h2><p>Each model has its own page with the error '
            'distributions, worst states and timings, including its comparisons with the other '
            'models. <i>Its engines</i>: the engines of the model compared with each other (the '
            'model\'s table above); <i>against the other models</i>: its engines compared with '
            'the other models\' (the tables across models).</p><table class="grid"><thead><tr>'
            '<th>model</th><th>its engines</th><th>against the other models</th><th>kind</th>'
            '<th>joints</th><th>warnings</th><th>source</th></tr></thead><tbody>'
            + "".join(rows) + "</tbody></table></section>")


def render_setup(ctx: dict) -> str:
    models = []
    for m in ctx["models"]:
        notes = "".join(f"<li>{esc(x)}</li>" for x in m["notes"])
        warns = "".join(f"<li>{esc(x)}</li>" for x in m["warnings"])
        models.append(
            f'<tr><td class="nowrap"><b>{esc(m["name"])}</b></td><td>{esc(m["kind"])}</td>'
            f'<td>{m["n"]} ({esc(m["joint_types"])})</td><td class="src">{esc(m["source"])}</td>'
            '</tr>'
            + (f'<tr class="sub"><td></td><td colspan="3"><ul class="notes">{notes}</ul></td></tr>'
               if notes else "")
            + (f'<tr class="sub"><td></td><td colspan="3"><div class="warn"><b>Model check '
               f'warnings</b> (engines agreeing does not make a model physical):<ul>{warns}</ul>'
               '</div></td></tr>' if warns else ""))
    engines = "".join(
        f'<tr><td>{esc(e["name"])}</td><td>{esc(e["library"])}</td>'
        f'<td class="mono">{esc(e["version"])}</td><td>{esc(e["model"])}</td>'
        f'<td>{esc(e["reader"])}</td><td>{esc(e["tolerance"])}</td></tr>'
        for e in ctx["engines"])
    missing = "".join(f"<li><b>{esc(k)}</b>: {esc(v)}</li>"
                      for k, v in ctx.get("unavailable", {}).items())
    if missing:
        missing = ('<p class="warn">Registered engines not compared here:</p>'
                   f'<ul class="notes">{missing}</ul>')
    return (
        '<section id="setup"><h2>What was compared</h2>'
        '<h3>Reproduce</h3>'
        f'<pre class="command">{esc(ctx["command"])}</pre>'
        '<table class="kv">'
        f'<tr><th>seed</th><td class="mono">{ctx["seed"]}</td></tr>'
        f'<tr><th>random states</th><td class="mono">{ctx["states"]}</td></tr>'
        f'<tr><th>relative tolerance</th><td class="mono">{esc(fmt_tolerance(ctx["tolerance"]))}'
        '</td></tr>'
        f'<tr><th>started</th><td class="mono">{esc(ctx["started"])}</td></tr>'
        f'<tr><th>duration</th><td class="mono">{ctx["duration_s"]:.1f} s</td></tr>'
        f'<tr><th>environment</th><td>{esc(ctx["environment"])}</td></tr>'
        '</table>'
        '<h3>Models</h3><table class="grid"><thead><tr><th>model</th><th>kind</th><th>joints</th>'
        f'<th>source</th></tr></thead><tbody>{"".join(models)}</tbody></table>'
        '<h3>Engines</h3><table class="grid"><thead><tr><th>engine</th><th>library</th>'
        '<th>version</th><th>model</th><th>reads the model by</th><th>tolerance</th></tr>'
        f'</thead><tbody>{engines}</tbody></table>{missing}'
        '</section>')


def render_errors(ctx: dict) -> str:
    out = ['<section id="errors"><h2>Error distributions</h2>',
           '<p>Relative error per state, <code>||a - b||<sub>&infin;</sub> / max(||a||'
           '<sub>&infin;</sub>, ||b||<sub>&infin;</sub>, floor)</code> over the flattened '
           'quantity, SI units (see <code>zrp.validation.compare</code>); the same log-spaced '
           'bins (five per decade) and x-axis for every figure, the dashed red line is the '
           'tolerance.</p>']
    if not ctx["figures"]:
        out.append("<p>No comparisons in this run.</p>")
    for f in ctx["figures"]:
        model = f" on {f['model']}" if ctx["several_models"] else ""
        svg = report_figures.error_histogram(f["quantity"], f["pairs"], f["tolerance"],
                                             title=f"{f['quantity']}{model}", xlim=ctx["xlim"])
        model = esc(model)
        out.append(f'<figure class="fig" id="{esc(f["id"])}">{svg}<figcaption>'
                   f'<code>{esc(f["quantity"])}</code>{model}: {_badge(f["passed"])}'
                   '</figcaption></figure>')
    out.append("</section>")
    return "\n".join(out)


def render_worst_states(ctx: dict) -> str:
    head = ("<th>quantity, engine pair</th><th>max relative</th><th>max absolute (SI)</th>"
            "<th>index</th><th>inputs at the worst state (SI, 5 digits)</th>")
    rows, group = [], None
    for r in ctx["rows"]:
        if ctx["several_models"] and r["model"] != group:
            group = r["model"]
            rows.append(f'<tr class="group"><th colspan="5">{esc(group)}</th></tr>')
        state = "<br>".join(f"{esc(k)} = {esc(fmt_vector(v, 5))}" for k, v in r["state"].items())
        rows.append(
            f'<tr class="{"ok-row" if r["passed"] else "bad-row"}">'
            f'<td><code>{esc(r["quantity"])}</code><br><span class="pair">{esc(r["pair"])}'
            f'</span></td><td class="num">{_badge(r["passed"])} {esc(fmt_error(r["max_rel"]))}'
            f'</td><td class="num">{esc(fmt_error(r["max_abs"]))}</td>'
            f'<td class="num">{r["index"]}</td><td class="mono state">{state}</td></tr>')
    return ('<section id="worst-states"><h2>Worst states</h2>'
            '<p>For each comparison, the state with the largest relative error: '
            f'<code>zrp.validation.states.state_at(arm.to_si(), {ctx["states"]}, '
            f'{ctx["seed"]}, index)</code>{_STATES_ARM}. A disagreement at the '
            'top of the page lists its state in full precision.</p>'
            f'<div class="scroll"><table class="grid worst"><thead><tr>{head}</tr></thead><tbody>'
            + "".join(rows) + "</tbody></table></div></section>")


def render_worked_example(ctx: dict) -> str:
    overlays = [(o["engine"], o["values"]) for o in ctx["overlays"]]
    styles = "; ".join(f"{label}: {style}" for (label, _), style in
                       zip(overlays, report_figures.OVERLAY_STYLES, strict=False))
    out = ['<section id="worked-example"><h2>Worked example: the paper\'s section 3</h2>',
           '<p>The paper\'s arm (Tables 1 and 2) follows the circular hand path of eqs 30 to 38 '
           f'for {ctx["duration"]:g} s ({ctx["steps"]} time steps); the joint values, rates and '
           'accelerations come '
           'from zrp\'s inverse kinematics, and each engine computes the torques that hold the '
           f'path. Solid lines: zrp{"; " + esc(styles) if styles else ""}.</p>']
    for f in ctx["figures"]:
        svg = report_figures.joint_series(ctx["t"], f["values"], ylabel=f["ylabel"],
                                          overlays=overlays if f["key"] == "tau" else ())
        out.append(f'<figure class="fig" id="{esc(f["id"])}"><h3>{esc(f["title"])}</h3>{svg}'
                   f'<figcaption>{esc(f["caption"])}</figcaption></figure>')
    if ctx["overlays"]:
        rows = "".join(
            f'<tr><td>{esc(o["engine"])} vs zrp</td><td class="num">{esc(fmt_error(o["max_abs"]))}'
            f'</td><td class="num">{esc(fmt_error(o["max_rel"]))}</td></tr>'
            for o in ctx["overlays"])
        out.append('<h3>Torques of the other engines on the same path</h3>'
                   '<table class="grid"><thead><tr><th>engines</th><th>max |&Delta;&tau;| '
                   f'({esc(ctx["tau_unit"])})</th><th>relative to max |&tau;|</th></tr></thead>'
                   '<tbody>' + rows
                   + '</tbody></table>')
    if ctx["checks"]:
        rows = "".join(
            f'<tr><td>{esc(c["name"])}</td><td>{_badge(c["passed"], "holds", "FAILS")}</td>'
            f'<td>{esc(c["detail"])}</td></tr>' for c in ctx["checks"])
        out.append('<h3>The paper\'s findings, checked</h3><table class="grid"><thead><tr>'
                   '<th>check</th><th>result</th><th>detail</th></tr></thead><tbody>' + rows
                   + '</tbody></table>')
    out.append("</section>")
    return "\n".join(out)


def render_round_trips(ctx: dict) -> str:
    if not ctx["rows"]:
        body = "<p>No converter round trips in this run.</p>"
    else:
        body = ('<table class="grid"><thead><tr><th>round trip</th><th>result</th>'
                '<th>max relative error</th><th>detail</th></tr></thead><tbody>' + "".join(
                    f'<tr><td>{esc(r["name"])}</td><td>{_badge(r["passed"], "passed", "FAILED")}'
                    f'</td><td class="num">{esc(fmt_error(r["max_error"]))}</td>'
                    f'<td>{esc(r["detail"])}</td></tr>' for r in ctx["rows"])
                + "</tbody></table>")
    return ('<section id="round-trips"><h2>Converter round trips</h2>'
            '<p>Each model is written by a converter and read back; the error is the largest '
            'difference of any numeric field relative to that field\'s largest entry.</p>'
            f'{body}</section>')


def render_throughput(ctx: dict) -> str:
    out = ['<section id="throughput"><h2>Throughput</h2>',
           '<p>Wall time per state measured in this run: zrp is called once on the whole batch; '
           'the other engines once per state from Python, so their times include about a '
           'microsecond of loop overhead. The ratio is the time relative to zrp\'s.</p>']
    if not ctx["tables"]:
        out.append("<p>No timings in this run.</p>")
    for t in ctx["tables"]:
        head = "".join(f'<th colspan="2">{esc(e)}</th>' for e in t["engines"])
        sub = "".join('<th class="num">&micro;s/state</th><th class="num">ratio</th>'
                      for _ in t["engines"])
        rows = []
        for r in t["rows"]:
            cells = []
            for c in r["cells"]:
                if c is None:
                    cells.append('<td class="na" colspan="2">&ndash;</td>')
                    continue
                ratio = "&ndash;" if c["ratio"] is None else f"{c['ratio']:.2f}&times;"
                cells.append(f'<td class="num">{esc(fmt_us(c["us"]))}</td>'
                             f'<td class="num ratio">{ratio}</td>')
            rows.append(f'<tr><th class="q"><code>{esc(r["quantity"])}</code></th>'
                        f'{"".join(cells)}</tr>')
        caption = f"<caption>Model {esc(t['model'])}</caption>" if len(ctx["tables"]) > 1 \
            else ""
        out.append(f'<table class="grid throughput">{caption}<thead><tr><th rowspan="2">'
                   f'quantity</th>{head}</tr><tr>{sub}</tr></thead><tbody>{"".join(rows)}'
                   '</tbody></table>')
    out.append("</section>")
    return "\n".join(out)


# -- pages ---------------------------------------------------------------------------------------

CSS = """
:root { --ok: #116329; --ok-bg: #dcf5e3; --bad: #a40e26; --bad-bg: #ffe3e3; --line: #d0d7de;
        --muted: #57606a; --warn-bg: #fff4d6; --warn: #7a4d00; }
* { box-sizing: border-box; }
body { margin: 0 auto; max-width: 1060px; padding: 16px 24px 48px; color: #1f2328;
       font: 15px/1.45 system-ui, "DejaVu Sans", "Liberation Sans", Arial, sans-serif; }
h1 { font-size: 1.6em; margin: 0.2em 0; }
h2 { font-size: 1.3em; border-bottom: 1px solid var(--line); padding-bottom: 4px;
     margin-top: 1.8em; }
h3 { font-size: 1.05em; margin: 1.2em 0 0.4em; }
code, .mono, pre { font-family: "DejaVu Sans Mono", "Liberation Mono", Menlo, monospace;
                   font-size: 0.9em; }
nav { font-size: 0.9em; color: var(--muted); margin-bottom: 8px; }
nav a { margin-right: 10px; }
.meta { color: var(--muted); margin: 0 0 8px; }
section.verdict { border: 2px solid; border-radius: 8px; padding: 4px 18px 14px;
                  margin-top: 12px; }
section.verdict.ok { border-color: var(--ok); }
section.verdict.bad { border-color: var(--bad); }
section.verdict.incomplete { border-color: var(--warn); }
section.verdict h2 { border: none; margin-top: 0.6em; }
.banner { font-size: 1.15em; padding: 10px 14px; border-radius: 6px; margin: 0.4em 0; }
.banner.ok { background: var(--ok-bg); color: var(--ok); }
.banner.bad { background: var(--bad-bg); color: var(--bad); }
.banner.incomplete { background: var(--warn-bg); color: var(--warn); }
ul.gaps { margin: 0.4em 0; padding-left: 20px; }
li.gap { color: var(--warn); font-weight: bold; }
li.accepted { color: var(--muted); }
td.cov.ok { background: var(--ok-bg); color: var(--ok); }
td.cov.incomplete { background: var(--warn-bg); color: var(--warn); font-weight: bold; }
.badge.incomplete { background: var(--warn); color: #fff; }
.badge.none { background: var(--line); color: var(--muted); }
.banner strong { font-size: 1.2em; margin-right: 6px; }
.scope { color: var(--muted); margin: 0.3em 0 0.8em; }
.bad-text { color: var(--bad); }
.failure { background: #fff7f7; border-left: 5px solid var(--bad); padding: 2px 14px 10px;
           margin: 12px 0; }
.failure h3 { color: var(--bad); }
table { border-collapse: collapse; margin: 6px 0 10px; }
table.grid th, table.grid td { border: 1px solid var(--line); padding: 4px 8px;
                               vertical-align: top; text-align: left; }
table.grid thead th { background: #f6f8fa; }
table caption { text-align: left; font-weight: bold; padding: 4px 0; }
th.num { text-align: right; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap;
                 font-family: "DejaVu Sans Mono", "Liberation Mono", Menlo, monospace;
                 font-size: 0.9em; }
td.cell { white-space: nowrap; }
td.cell.ok { background: var(--ok-bg); color: var(--ok); }
td.cell.bad { background: var(--bad-bg); color: var(--bad); font-weight: bold; }
td.cell .num { display: block; font-family: "DejaVu Sans Mono", "Liberation Mono", monospace;
               font-size: 0.85em; font-variant-numeric: tabular-nums; }
td.na { color: var(--muted); }
tr.bad-row td { background: var(--bad-bg); }
tr.group th { background: #eef1f4; text-align: left; }
.pair { font-size: 0.9em; }
table.verdict-table th.pair { font-weight: normal; max-width: 320px; }
p.note { color: var(--muted); font-size: 0.85em; margin: -4px 0 10px; }
.warn-text { color: #7a4d00; }
table.compact td, table.compact th { padding: 2px 8px; }
.badge { display: inline-block; padding: 0 6px; border-radius: 4px; font-weight: bold;
         white-space: nowrap; font-size: 0.9em; }
.badge.ok { background: var(--ok-bg); color: var(--ok); }
.badge.bad { background: var(--bad); color: #fff; }
table.state th { text-align: right; padding: 2px 8px 2px 0; vertical-align: top; }
table.state td { word-break: break-all; padding: 2px 0; }
table.kv th { text-align: left; padding: 2px 16px 2px 0; font-weight: normal;
              color: var(--muted); }
table.kv td { padding: 2px 0; }
td.src { word-break: break-all; font-size: 0.9em; }
.nowrap { white-space: nowrap; }
td.state { font-size: 0.8em; white-space: nowrap; }
tr.sub td { border-top: none; }
ul.notes { margin: 0; padding-left: 18px; color: var(--muted); font-size: 0.9em; }
.warn { background: var(--warn-bg); padding: 4px 10px; border-radius: 4px; font-size: 0.9em; }
.warn ul { margin: 2px 0; padding-left: 18px; }
pre.command { background: #f6f8fa; border: 1px solid var(--line); padding: 8px 12px;
              white-space: pre-wrap; word-break: break-all; }
figure.fig { margin: 10px 0 18px; }
figure.fig svg { display: block; width: 100%; height: auto; }
figcaption { font-size: 0.9em; color: var(--muted); }
.scroll { overflow-x: auto; }
footer { margin-top: 3em; color: var(--muted); font-size: 0.85em; }
"""

PAGE = string.Template("""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>$title</title>
<style>$css</style>
</head>
<body>
<header>
<h1>$heading</h1>
<p class="meta">$meta</p>
<nav>$nav</nav>
</header>
<main>
$body
</main>
<footer>Written by <code>zrp.validation.report</code> from the run that started $started.
Self-contained: no scripts, no network resources.</footer>
</body>
</html>
""")

_NAV = (("verdict", "Verdict"), ("causes", "Why they differ"), ("models", "Models"),
        ("setup", "Setup"),
        ("errors", "Error distributions"), ("worst-states", "Worst states"),
        ("worked-example", "Worked example"), ("round-trips", "Round trips"),
        ("throughput", "Throughput"))


def _page(run: ValidationRun, title: str, sections: Sequence[str], back: str | None) -> str:
    body = "\n".join(s for s in sections if s)
    links = [f'<a href="#{key}">{label}</a>' for key, label in _NAV if f'id="{key}"' in body]
    if back:
        links.insert(0, f'<a href="{esc(back)}">&larr; all models</a>')
    verdict = {"agree": "agree"}.get(run.verdict, run.verdict.upper())
    meta = (f"{verdict} &middot; {run.states} states &middot; seed {run.seed} &middot; "
            f"tolerance {esc(fmt_tolerance(run.tolerance))} &middot; started {esc(run.started)} "
            f"&middot; {run.duration_s:.1f} s")
    return PAGE.substitute(
        title=esc(f"{title}: {verdict}"),
        css=CSS, heading=esc(title), meta=meta, nav=" ".join(links), body=body,
        started=esc(run.started))


def render_full(run: ValidationRun, title: str, back: str | None = None,
                round_trips: bool = True, figures: bool = True) -> str:
    """A complete page for a run (or one model's view of it): every section.

    Args:
        run: the run, or one model's view of it (:func:`model_view`).
        title: page heading.
        back: link to the index page, for a model's page.
        round_trips: include the round-trip section (the index page of a run of several
            models carries it instead of each model's page).
        figures: include the error distributions (their drawing is most of a small run's
            time: ``zrp survey`` leaves them out of its many pages).
    """
    sections = [render_verdict(section_verdict(run)), render_causes(run),
                render_setup(section_setup(run))]
    if figures:
        sections.append(render_errors(section_errors(run)))
    sections.append(render_worst_states(section_worst_states(run)))
    worked = section_worked_example(run)
    if worked is not None:
        sections.append(render_worked_example(worked))
    if round_trips:
        sections.append(render_round_trips(section_round_trips(run)))
    sections.append(render_throughput(section_throughput(run)))
    return _page(run, title, sections, back)


def render_index(run: ValidationRun, pages: dict[str, str]) -> str:
    """The overview page of a run of several models: verdict, links, setup, run-wide results."""
    sections = [render_verdict(section_verdict(run, pages)), render_causes(run),
                render_models(section_models(run, pages)), render_setup(section_setup(run))]
    worked = section_worked_example(run)
    if worked is not None:
        sections.append(render_worked_example(worked))
    sections.append(render_round_trips(section_round_trips(run)))
    return _page(run, "zrp validation", sections, None)


def render_pages(run: ValidationRun) -> dict[str, str]:
    """File name -> HTML of every page of the report (``index.html`` first)."""
    pages = model_pages(run)
    if not pages:
        name = run.models[0].name if run.models else ""
        return {"index.html": render_full(run, f"zrp validation: {name}" if name
                                          else "zrp validation")}
    out = {"index.html": render_index(run, pages)}
    for model, page in pages.items():
        view = replace(model_view(run, model), worked_example=None, round_trips=[])
        out[page] = render_full(view, f"zrp validation: {model}", back="index.html",
                                round_trips=False)
    return out


def write_report(run: ValidationRun, directory: str | Path) -> Path:
    """Write the report of ``run`` (its pages and ``run.json``) as ``directory``; return the path
    of index.html.

    One page, ``index.html``, for a run of one model; for several, ``index.html`` holds the
    overall verdict and links to one page per model (``<model-slug>.html``); ``run.json`` is the
    run as data. Every page is rendered first; then the directory is replaced as a unit
    (:func:`zrp.files.replace_directory`): a failure or a kill at any moment leaves the previous
    report or this one, whole, pages of an earlier run are not carried over, and files that are
    not report pages (a README) are kept.

    Args:
        run: the validation run.
        directory: output directory, created if missing.

    Returns:
        The path of ``index.html``.
    """
    from zrp.files import replace_directory

    files = {**render_pages(run), "run.json": run.to_json()}
    return Path(replace_directory(directory, files)) / "index.html"
