"""``zrp survey``: every serial chain a user would check in a set of robot files, validated.

Which chains
------------
A file's bodies (URDF links, MJCF bodies) form a tree, read by the converters' own tree code
(:func:`zrp.converters.urdf.urdf_tree`, :func:`zrp.converters.mjcf.mjcf_tree`). A *moving joint*
is a revolute, continuous or prismatic joint that mimics no other (a mimic joint is locked with its
branch, as every import does). The survey cuts the tree at its *nodes*:

- the root (the world body of an MJCF file; a URDF's root link, the trunk of a legged robot),
  and every body attached by a free or floating joint (the trunk of an MJCF robot);
- every *branch point*: a body from which two or more branches with moving joints hang (a
  trunk with legs, a torso with arms and a head, a palm with fingers);
- every *end*: a leaf of the tree with a moving joint between it and the node above it.

One chain runs from each node down to each node below it with no node in between, when at
least one moving joint lies between the two: so each end effector of a fixed arm from the root,
each leg from the trunk, each arm from the torso, the arm up to the palm, each finger from the
palm. Several leaves fixed to the same moving link (``tool0`` and ``ee_link``, sensor frames)
are one chain: its tip is the leaf named most like an end effector (``tcp``, ``tool``,
``eef``, ``ee``, ``end_effector``, ``hand``, ``foot``, ``tip``, ``gripper``, in this order), else
the deepest, else the first. Branches off the chain that are not nodes (a locked gripper jaw)
are lumped into their link, as :func:`zrp.converters.tree.arm_from_tree` does. A ZRP (``.toml``)
file is one chain.

Verdicts and the exit status
----------------------------
Each chain is validated by :func:`zrp.validation.run.validate` and gets the run's verdict (agree,
DISAGREE, INCOMPLETE: :mod:`zrp.validation.coverage`) or *refused*: zrp could not import the chain
(the importer's error says why), or the file could not be read at all. A refused chain was not
compared, so it counts as incomplete: the survey exits 0 when every chain agrees, 1 when any
disagrees, 3 otherwise when any is incomplete or refused (2: bad input, nothing written).

A file that reads but has no moving joint at all (a drone's URDF: a rigid body with rotors
fixed to it) has no chain; its row says *nothing to check* and names the file. It is listed and
counted, but it does not make the survey incomplete, since there is no comparison it is missing.
A survey in which no chain at all was compared is incomplete (exit 3).

The engines are those zrp's own dependencies install (zrp, Pinocchio, MuJoCo) unless
``--engines`` names others: with the optional ones (Drake, iDynTree, PyBullet) a chain takes
about three times as long, and the default survey of example-robot-data must stay within
minutes on two cores.

Chains run in parallel on a ``dask.distributed`` cluster: an embedded ``LocalCluster`` with one
single-threaded worker process per core by default, or an existing cluster (``--scheduler
ADDRESS``), whose workers must be able to read the files and the output directory.
"""

from __future__ import annotations

import argparse
import html
import json
import re
import time
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

#: the verdict of a chain -> how the index page writes it
VERDICT_WORDS = {"agree": "agree", "disagree": "DISAGREE", "incomplete": "INCOMPLETE",
                 "refused": "refused", "empty": "nothing to check"}
#: a chain's tip, among leaves fixed to the same link: the first of these found in its name
TIP_WORDS = ("tcp", "tool", "eef", "ee", "end_effector", "hand", "foot", "tip", "gripper")
#: the first of TIP_WORDS that name an end effector: such a leaf ends a chain even where a
#: moving joint hangs further down (a Panda's TCP above its fingers)
_EE_WORDS = 6
#: robot collections ``--robots`` knows: name -> the folder of their files
COLLECTIONS = ("example-robot-data",)
#: states per chain by default: enough to reach every joint range, few enough that the
#: example-robot-data survey (277 chains) takes minutes on two cores
DEFAULT_STATES = 1000


@dataclass(frozen=True)
class ChainSpec:
    """A chain to validate: the file and the links (bodies) it runs between (None: a ZRP file,
    or a file that could not be read, with ``error`` saying why)."""

    path: str
    base: str | None = None
    tip: str | None = None
    joints: tuple[str, ...] = ()
    error: str | None = None
    empty: bool = False  # the file reads but has no moving joint: nothing to compare

    @property
    def label(self) -> str:
        return self.named(Path(self.path).name)

    def named(self, file: str) -> str:
        """``"<file>: <base> -> <tip>"`` (the file as given)."""
        return f"{file}: {self.base} -> {self.tip}" if self.base is not None else file


@dataclass(frozen=True)
class ChainResult:
    """One row of the index: a chain's verdict and what its run found."""

    spec: ChainSpec
    verdict: str  # agree, disagree, incomplete, refused, empty (no moving joint)
    worst: float | None = None  # largest relative error over its comparisons
    engines: tuple[str, ...] = ()  # engine kinds compared (an engine's gap: in missing)
    missing: tuple[str, ...] = ()  # why the run is incomplete, or why refused
    warnings: tuple[str, ...] = ()  # model-check findings
    disagreements: tuple[str, ...] = ()  # the worst disagreement of each quantity
    causes: tuple[str, ...] = ()  # "cause: ..." lines of a disagreement
    report: str | None = None  # the chain's report, relative to the survey's directory
    seconds: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)


# -- finding the chains ------------------------------------------------------------------------


def _moving(joint) -> bool:
    from zrp.converters.tree import MOVING_KINDS

    return joint.kind in MOVING_KINDS and joint.mimic is None


def _floating(joint) -> bool:
    return joint.kind in ("free", "floating")


def _tip_rank(name: str) -> int:
    low = name.lower()
    for k, word in enumerate(TIP_WORDS):
        if re.search(rf"(^|[^a-z]){word}([^a-z]|$)", low) or (len(word) > 3 and word in low):
            return k
    return len(TIP_WORDS)


def tree_chains(bodies: Sequence) -> list[tuple[str, str, tuple[str, ...]]]:
    """The chains of a tree of :class:`zrp.converters.tree.TreeBody` (module docstring).

    Returns:
        ``(base, tip, moving joints)`` per chain, in the tree's order.
    """
    n = len(bodies)
    children: list[list[int]] = [[] for _ in range(n)]
    for i, b in enumerate(bodies):
        if b.parent >= 0:
            children[b.parent].append(i)
    into = [any(_moving(j) for j in b.joints) for b in bodies]
    # below[i]: a moving joint somewhere below body i (bodies come parents first)
    below = [False] * n
    for i in reversed(range(n)):
        below[i] = any(into[c] or below[c] for c in children[i])
    nodes = {0} | {i for i, b in enumerate(bodies) if any(_floating(j) for j in b.joints)}
    nodes |= {i for i in range(n) if sum(into[c] or below[c] for c in children[i]) >= 2}
    chains = []
    for top in sorted(nodes):
        # walk down to the next nodes and to the ends: leaves fixed to a link with no moving
        # joint below it, and leaves named as end effectors
        ends: dict[tuple[str, ...], list[tuple[int, int, int]]] = {}
        stack = [(c, (), 1, False) for c in children[top]]
        while stack:
            i, joints, depth, beyond = stack.pop()
            if any(_floating(j) or j.mimic is not None for j in bodies[i].joints):
                continue  # a new root (its own chains start there), or a locked mimic branch
            if into[i]:
                joints = joints + tuple(j.name for j in bodies[i].joints if _moving(j))
                beyond = below[i]  # a moving joint further down: not this link's end
            rank = _tip_rank(bodies[i].name)
            end = i in nodes or (not children[i] and (not beyond or rank < _EE_WORDS))
            if end and joints:
                ends.setdefault(joints, []).append((i, depth, rank))
            if i not in nodes:
                stack.extend((c, joints, depth + 1, beyond) for c in reversed(children[i]))
        for joints, tips in ends.items():
            tip = min(tips, key=lambda t: (t[0] not in nodes, t[2], -t[1]))[0]
            chains.append((bodies[top].name, bodies[tip].name, joints))
    order = {b.name: i for i, b in enumerate(bodies)}
    chains.sort(key=lambda c: (order[c[0]], order[c[1]]))
    return chains


def _is_mjcf(path: Path) -> bool:
    """Whether an ``.xml`` file is an MJCF model (its root element is ``<mujoco>``)."""
    from lxml import etree

    try:
        for _, el in etree.iterparse(str(path), events=("start",), resolve_entities=False,
                                     no_network=True):
            return el.tag == "mujoco"
    except (etree.XMLSyntaxError, OSError):
        return True  # let the importer say what is wrong with it
    return False


def file_chains(path: Path) -> list[ChainSpec]:
    """The chains of one file; one spec with ``error`` when the file cannot be read."""
    from zrp.converters import FORMATS

    from zrp.errors import ModelError

    kind = FORMATS.get(path.suffix.lower())
    if kind == "zrp":
        return [ChainSpec(str(path))]
    try:
        if kind == "urdf":
            from zrp.converters.urdf import urdf_tree

            bodies = urdf_tree(path)[0]
        else:
            from zrp.converters.mjcf import mjcf_tree, mujoco_warnings

            with mujoco_warnings():
                bodies = mjcf_tree(path)[0]
    except (ModelError, ValueError) as exc:
        return [ChainSpec(str(path), error=str(exc))]
    found = tree_chains(bodies)
    if not found:
        return [ChainSpec(str(path), error=f"{path}: no moving joint, so no chain to compare",
                          empty=True)]
    return [ChainSpec(str(path), base, tip, joints) for base, tip, joints in found]


def model_files(paths: Iterable[str | Path]) -> list[Path]:
    """The model files given, and those in the folders given (recursively, sorted); ``.xml``
    files in folders only when they are MJCF.

    Raises:
        ModelError: a path that does not exist, or a file of an unknown format.
    """
    from zrp.converters import FORMATS

    from zrp.errors import ModelError

    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(f for f in p.rglob("*") if f.is_file()
                           and f.suffix.lower() in FORMATS)
            out += [f for f in found if f.suffix.lower() != ".xml" or _is_mjcf(f)]
        elif p.is_file():
            if p.suffix.lower() not in FORMATS:
                raise ModelError(f"{p}: unknown model format {p.suffix!r}; valid: "
                                 + ", ".join(sorted(FORMATS)))
            out.append(p)
        else:
            raise ModelError(f"{p}: no such file or directory")
    return list(dict.fromkeys(out))


def collection_dir(name: str) -> Path:
    """The folder of a robot collection (``example-robot-data``).

    Raises:
        ModelError: an unknown collection, or one not installed.
    """
    from zrp.errors import ModelError

    if name == "example-robot-data":
        from zrp.converters.robots import robots_dir

        return robots_dir()
    raise ModelError(f"unknown robot collection {name!r}; valid: {', '.join(COLLECTIONS)}")


# -- validating one chain (on a worker) ------------------------------------------------------


def chain_slug(spec: ChainSpec, root: Path | None = None) -> str:
    """The chain's report folder, relative to the survey's ``chains/`` folder."""
    from .report import slug

    p = Path(spec.path)
    try:
        rel = p.resolve().relative_to(root.resolve()) if root else Path(p.name)
    except ValueError:
        rel = Path(p.name)
    name = slug(str(rel))
    return f"{name}/{slug(spec.base)}--{slug(spec.tip)}" if spec.base is not None else name


def validate_chain(spec: ChainSpec, out: str, report: str, *, states: int, seed: int,
                   tolerance: float, allow_missing: Sequence[str] = (),
                   engines: Sequence[str] | None = None) -> ChainResult:
    """Validate one chain and write its report (``report``, a folder relative to ``out``).

    Runs on a Dask worker: everything it needs is in its arguments, and it returns plain data;
    a chain zrp cannot import is "refused" with the importer's message, and so (its message
    saying so) is one on which zrp itself failed, so that one chain never stops the survey.
    """
    from zrp.errors import ModelError

    from .run import ModelFile, validate

    t0 = time.perf_counter()
    if spec.error is not None:
        return ChainResult(spec, "empty" if spec.empty else "refused", missing=(spec.error,))
    model = ModelFile(Path(spec.path), spec.base, spec.tip) if spec.base else Path(spec.path)
    try:
        run = validate([model], states=states, seed=seed, tolerance=tolerance, progress=False,
                       worked=False, allow_missing=allow_missing, engines=engines)
        return _result(spec, run, out, report, time.perf_counter() - t0)
    except (ModelError, ValueError, RuntimeError) as exc:
        why = f"{type(exc).__name__}: {exc}"
    except Exception as exc:  # a defect of zrp: said in the row, the other chains go on
        why = f"zrp failed: {type(exc).__name__}: {exc}"
    return ChainResult(spec, "refused", missing=(why,), seconds=time.perf_counter() - t0)


def _result(spec: ChainSpec, run, out: str, report: str, seconds: float) -> ChainResult:
    """A chain's row from its run, after writing the chain's report."""
    from zrp.files import replace_directory

    from .coverage import engine_kind
    from .report import render_full

    directory = Path(out) / report
    back = "../" * len(Path(report).parts) + "index.html"
    # the page zrp validate writes, without the error distributions (drawing them would take
    # most of the survey's time; the page's command redraws them), and run.json, as a unit
    page = render_full(run, f"zrp survey: {spec.label}", back=back, figures=False)
    replace_directory(directory, {"index.html": page, "run.json": run.to_json()})
    index = directory / "index.html"
    finite = [c.max_rel for c in run.comparisons if c.max_rel < float("inf")]
    # every engine compared on some quantity: Drake, iDynTree and PyBullet compute no
    # derivatives, and an engine missing a quantity it computes is a gap, said in ``missing``
    compared = run.coverage.compared.values()
    engines = tuple(dict.fromkeys(engine_kind(e) for e in run.coverage.requested
                                  if any(e in es for es in compared)))
    return ChainResult(
        spec, run.verdict,
        worst=max(finite) if finite else None,
        engines=engines,
        missing=tuple(run.incomplete) + tuple(run.coverage.accepted()),
        warnings=tuple(w for m in run.models for w in m.warnings),
        disagreements=_disagreements(run),
        causes=tuple(getattr(run, "causes", None) or ()),
        report=str(index.relative_to(Path(out))),
        seconds=seconds,
    )


def _disagreements(run) -> tuple[str, ...]:
    """One line per disagreeing quantity (its worst pair) and per failed round trip."""
    from .cli import excess

    worst = {}
    for c in sorted(run.failures, key=lambda c: -c.max_rel):
        worst.setdefault(c.quantity, c)
    return tuple(f"{q}: {c.pair}: {excess(c)}" for q, c in worst.items()) + tuple(
        f"round trip {t.name}: {t.detail}" for t in run.round_trips if not t.passed)


# -- the survey ----------------------------------------------------------------------------------


@dataclass
class Survey:
    """A finished survey: every chain's result, and how it ran."""

    results: list[ChainResult]
    seconds: float
    workers: int
    states: int
    seed: int
    tolerance: float
    command: str = ""
    files: int = 0
    root: str | None = None  # the folder surveyed, that the index names files relative to
    counts: dict[str, int] = field(default_factory=dict)

    @property
    def scope(self) -> str:
        """``"277 chains in 69 files"``."""
        k, f = len(self.results), self.files
        return f"{k} chain{'' if k == 1 else 's'} in {f} file{'' if f == 1 else 's'}"

    @property
    def verdict(self) -> str:
        """disagree if any chain disagrees, else incomplete if any is incomplete or refused or if
        no chain was compared at all, else agree (module docstring)."""
        verdicts = {r.verdict for r in self.results}
        if "disagree" in verdicts:
            return "disagree"
        if verdicts & {"incomplete", "refused"} or not verdicts - {"empty"}:
            return "incomplete"
        return "agree"

    @property
    def exit_code(self) -> int:
        from .coverage import EXIT_CODES

        return EXIT_CODES[self.verdict]

    def to_dict(self) -> dict:
        """``survey.json``: the verdict, the counts and every row (plain JSON types)."""
        return {"verdict": self.verdict, "counts": dict(self.counts), "command": self.command,
                "states": self.states, "seed": self.seed, "tolerance": self.tolerance,
                "workers": self.workers, "seconds": self.seconds, "files": self.files,
                "chains": [r.to_dict() for r in self.results]}


def survey(specs: Sequence[ChainSpec], out: str | Path, *, states: int = DEFAULT_STATES,
           seed: int = 0, tolerance: float = 1e-9, allow_missing: Sequence[str] = (),
           scheduler: str | None = None, workers: int | None = None, progress: bool = True,
           root: Path | None = None, command: str = "",
           engines: Sequence[str] | None = None) -> Survey:
    """Validate every chain on a Dask cluster and write ``out/index.html`` (and
    ``out/survey.json``, the same rows as data).

    Args:
        specs: the chains (:func:`file_chains`).
        out: the survey's directory; each chain's report goes to ``out/chains/<file>/<chain>``.
        states, seed, tolerance, allow_missing, engines: as :func:`zrp.validation.run.validate`.
        scheduler: address of an existing Dask scheduler; None: an embedded ``LocalCluster``
            of ``workers`` single-threaded processes (default: one per core).
        progress: a progress bar over the chains on stderr.
        root: the folder the chains' report names are taken relative to.
        command: the command line, for the index page.
    """
    import sys

    from distributed import as_completed
    from tqdm import tqdm

    from zrp.files import write_atomically

    from .cluster import dask_client, worker_count

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    reports = [f"chains/{chain_slug(s, root)}" for s in specs]
    with dask_client(scheduler, workers) as client:
        n_workers = worker_count(client)
        futures = {client.submit(validate_chain, s, str(out.resolve()), r, states=states,
                                 seed=seed, tolerance=tolerance, allow_missing=tuple(allow_missing),
                                 engines=None if engines is None else tuple(engines),
                                 key=f"zrp-survey-{k}-{r}", pure=False): k
                   for k, (s, r) in enumerate(zip(specs, reports, strict=True))}
        results: list[ChainResult | None] = [None] * len(specs)
        with tqdm(total=len(specs), desc="zrp survey", unit="chain", file=sys.stderr,
                  disable=None if progress else True, leave=False) as bar:  # a terminal only
            for fut in as_completed(futures):
                k = futures[fut]
                try:
                    results[k] = fut.result()
                except Exception as exc:  # a worker died or the task raised unexpectedly
                    results[k] = ChainResult(specs[k], "refused",
                                             missing=(f"{type(exc).__name__}: {exc}",))
                bar.update(1)
                bar.set_postfix_str(specs[k].label[-40:], refresh=False)
    done = Survey([r for r in results if r is not None], time.perf_counter() - t0, n_workers,
                  states, seed, tolerance, command,
                  files=len({s.path for s in specs}), root=None if root is None else str(root))
    done.counts = {v: sum(r.verdict == v for r in done.results) for v in VERDICT_WORDS}
    write_atomically(out / "survey.json", json.dumps(done.to_dict(), indent=1))
    write_atomically(out / "index.html", render_index(done))
    return done


# -- the index page ------------------------------------------------------------------------------


def _esc(x: object) -> str:
    return html.escape(str(x), quote=True)


def _shown(path: str, root: str | None, names: Iterable[str] = ()) -> str:
    """A file as the survey names it: relative to the folder surveyed, else by its name when no
    other file surveyed has that name (``names``: the names of all), else as given."""
    if root:
        try:
            return str(Path(path).resolve().relative_to(Path(root).resolve()))
        except ValueError:
            pass
    name = Path(path).name
    return name if list(names).count(name) == 1 else path


def render_index(s: Survey) -> str:
    """The survey's index page: one row per chain (self-contained HTML, no scripts)."""
    from .report import CSS, fmt_error, verdict_badge

    names = [Path(p).name for p in dict.fromkeys(r.spec.path for r in s.results)]
    rows = []
    for r in s.results:
        spec = r.spec
        chain = (f"{_esc(spec.base)} &rarr; {_esc(spec.tip)}" if spec.base is not None
                 else "(the arm)" if spec.error is None else "&mdash;")
        link = (f'<a href="{_esc(r.report)}">report</a>' if r.report else "")
        notes = "".join(f"<li>{_esc(x)}</li>" for x in (*r.disagreements, *r.missing))
        causes = "".join(f"<li>{_esc(x)}</li>" for x in r.causes)
        warns = "".join(f"<li>{_esc(x)}</li>" for x in r.warnings)
        if warns:  # often long (a link's inertia against its size): folded, no script needed
            k = len(r.warnings)
            warns = (f"<details><summary>{k} warning{'s' if k > 1 else ''}</summary>"
                     f"<ul class=notes>{warns}</ul></details>")
        rows.append(
            f'<tr class="chain {r.verdict}"><td class="src" title="{_esc(spec.path)}">'
            f'{_esc(_shown(spec.path, s.root, names))}</td>'
            f'<td>{chain}<br><span class="joints">{len(spec.joints) or ""}'
            f'{" joints" if spec.joints else ""}</span></td>'
            f'<td class="verdict">{verdict_badge(r.verdict)}</td>'
            f'<td class="num">{_esc(fmt_error(r.worst)) if r.worst is not None else "&mdash;"}'
            f'</td><td>{_esc(", ".join(r.engines)) or "none"}</td>'
            f'<td>{warns}</td>'
            f'<td>{f"<ul class=notes>{notes}</ul>" if notes else ""}'
            f'{f"<ul class=causes>{causes}</ul>" if causes else ""}</td>'
            f'<td>{link}</td></tr>')
    counts = ", ".join(f"{k} {VERDICT_WORDS[v]}" for v, k in s.counts.items() if k)
    word = {"agree": ("ok", "&#10003; AGREE"), "disagree": ("bad", "&#10007; DISAGREE"),
            "incomplete": ("incomplete", "? INCOMPLETE")}[s.verdict]
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>zrp survey: {_esc(s.verdict)}: {len(s.results)} chains</title>
<style>{CSS}
body {{ max-width: 1500px; }}
table.chains {{ table-layout: fixed; width: 100%; font-size: 0.9em; }}
table.chains td {{ overflow-wrap: anywhere; }}
table.chains col.file {{ width: 17%; }} table.chains col.chain {{ width: 15%; }}
table.chains col.verdict {{ width: 8%; }} table.chains col.worst {{ width: 7%; }}
table.chains col.engines {{ width: 9%; }} table.chains col.warnings {{ width: 14%; }}
table.chains col.report {{ width: 5%; }}
td.verdict {{ white-space: nowrap; }}
span.joints {{ color: var(--muted); font-size: 0.85em; }}
ul.causes {{ margin: 0; padding-left: 18px; color: var(--bad); font-size: 0.9em; }}
</style></head>
<body><header><h1>zrp survey</h1>
<p class="meta">{_esc(s.scope)} &middot; {s.states} states per chain
&middot; seed {s.seed} &middot; tolerance {_esc(s.tolerance)} &middot; {s.workers} Dask workers
&middot; {s.seconds:.0f} s</p></header>
<main><section id="verdict" class="verdict {word[0]}"><h2>Verdict</h2>
<p class="banner {word[0]}"><strong>{word[1]}</strong> {_esc(counts)}.</p>
<p class="scope">Each chain validated by <code>zrp validate</code> (every engine of the run on
the same random states). A chain is INCOMPLETE when an engine was left out, refused when zrp could
not import it; either makes the survey incomplete (exit 3). A file with no moving joint has
nothing to check: listed, not counted against the verdict.</p>
<pre class="command">{_esc(s.command)}</pre></section>
<section id="chains"><h2>Chains</h2>
<table class="grid chains"><colgroup><col class="file"><col class="chain"><col class="verdict">
<col class="worst"><col class="engines"><col class="warnings"><col class="notes">
<col class="report"></colgroup><thead><tr><th>file</th><th>chain</th><th>verdict</th>
<th>worst rel. error</th><th>engines compared</th><th>model-check warnings</th>
<th>disagreements, gaps, refusals, causes</th><th>report</th></tr></thead>
<tbody>{"".join(rows)}</tbody></table></section></main>
<footer>Written by <code>zrp.validation.survey</code>. Self-contained: no scripts, no network
resources.</footer></body></html>
"""


# -- the command ---------------------------------------------------------------------------------


def survey_command(args: argparse.Namespace) -> int:
    """Handler of ``zrp survey`` (arguments: see :func:`zrp.cli.build_parser`)."""
    from zrp.cli import BadInput

    from .run import check_engine_names

    if not args.paths and not args.robots:
        raise BadInput("give model files or folders, or --robots example-robot-data")
    if args.states < 1:
        raise BadInput(f"--states must be at least 1, got {args.states}")
    if args.seed < 0:
        raise BadInput(f"--seed must be a non-negative integer, got {args.seed}")
    if not (args.tolerance >= 0 and args.tolerance < float("inf")):
        raise BadInput(f"--tolerance must be a finite number >= 0, got {args.tolerance}")
    if args.workers is not None and args.workers < 1:
        raise BadInput(f"--workers must be at least 1, got {args.workers}")
    from .registry import builtin, select

    # default: the engines zrp's own dependencies install (module docstring)
    engines = [s.name for s in builtin() if s.extra is None]
    try:
        check_engine_names(args.allow_missing, "--allow-missing")
        if args.engines is not None:
            engines = [e.strip() for e in args.engines.split(",") if e.strip()]
        select(engines)
    except ValueError as exc:
        raise BadInput(str(exc)) from None
    from zrp.files import OutputError, check_output_dir

    out = Path(args.out)
    try:  # before the work: an unwritable output directory is found at once
        check_output_dir(out, "survey directory")
    except OutputError as exc:
        raise BadInput(f"--out {out}: {exc.strerror}") from None
    paths = list(args.paths)
    root = None
    if args.robots:
        root = collection_dir(args.robots)
        paths.append(root)
    elif len(paths) == 1 and Path(paths[0]).is_dir():
        root = Path(paths[0])
    files = model_files(paths)
    if not files:
        raise BadInput("no model files (.urdf, .xml, .mjcf, .toml) in " + ", ".join(map(str,
                                                                                     paths)))
    specs = [s for f in files for s in file_chains(f)]
    command = " ".join(["zrp", "survey", *args.paths,
                        *(["--robots", args.robots] if args.robots else []),
                        "--out", str(args.out), "--states", str(args.states),
                        "--seed", str(args.seed), "--tolerance", str(args.tolerance)]
                       + ["--engines", ",".join(engines)]
                       + [x for a in args.allow_missing or () for x in ("--allow-missing", a)])
    done = survey(specs, out, states=args.states, seed=args.seed, tolerance=args.tolerance,
                  allow_missing=args.allow_missing or (), scheduler=args.scheduler,
                  workers=args.workers, progress=not args.no_progress, root=root,
                  command=command, engines=engines)
    names = [Path(p).name for p in dict.fromkeys(r.spec.path for r in done.results)]
    for r in done.results:
        if r.verdict != "agree":
            why = "; ".join(r.disagreements[:1] + r.missing + r.causes)
            where = r.spec.named(_shown(r.spec.path, done.root, names))
            print(f"{VERDICT_WORDS[r.verdict]}: {where}" + (f": {why}" if why else ""))
    counts = ", ".join(f"{k} {VERDICT_WORDS[v]}" for v, k in done.counts.items() if k)
    print(f"survey: {done.scope}: {counts} "
          f"({done.seconds:.0f} s, {done.workers} workers)")
    print(f"index: {out / 'index.html'}")
    return done.exit_code
