"""A validation run: models in, engines built, the same random states through every engine, every
quantity compared for every engine pair, throughput measured, converter round trips checked.

>>> from zrp.validation.run import validate
>>> from zrp.validation.quantities import CHAIN
>>> run = validate([], states=50, progress=False, worked=False)
>>> run.passed, sorted({c.quantity for c in run.comparisons}) == sorted(CHAIN)
(True, True)

How a model reaches an engine (:func:`build_engines`; each engine's ``reader`` in the run and
the notes of each :class:`ModelInfo` say which way it went): zrp computes on the arm (a URDF or
MJCF file imported by ``zrp.converters.from_urdf`` / ``from_mjcf``); an engine whose library
parses the file's format itself (its registry entry's ``readers``,
:mod:`zrp.validation.registry`) reads the user's file directly; otherwise it gets the arm written
by zrp's converters (its ``arm_reader``).

Several models are taken to describe the same arm: every engine of every model is compared with
every other on the same states (drawn on the first model).

A file argument without a chain (no ``PATH::BASE..TIP``, no ``base_link``/``tip_link``) whose
file is a tree, or that is floated (``floating_base``, ``PATH::floating``), is a *whole
robot* (:class:`zrp.Robot`): every engine whose registry entry has ``from_robot`` reads the
whole file with its own parser; zrp and zrp-paper compute on the robot as zrp reads it; the
run compares the quantities of a whole robot (:data:`zrp.validation.quantities.ROBOT`), the
frame quantities on every frame all its engines have. An engine that compares chains only is
left out of such a run, said in the notes and in the coverage.
"""

from __future__ import annotations

import contextlib
import itertools
import sys
import threading
import time
import uuid
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from zrp import formats
from zrp.arm import Arm
from zrp.errors import ModelError, NonPhysicalInertiaWarning, one_line
from zrp.robot import Robot

from . import registry
from .checks import check_arm
from .cluster import dask_client, quiet_logs, worker_count
from .compare import (
    Accumulator,
    EngineInfo,
    ModelInfo,
    QuantityComparison,
    RoundTrip,
    Throughput,
    ValidationRun,
    unit_acceleration_effort,
)
from .coverage import coverage_of, engine_kind
from .engine import Engine
from .quantities import DERIVATIVES, TABLE, of_scope
from .raw import RawWriter
from .registry import EngineSpec
from .states import CHUNK, StateSet, state_chunk

# Converter round trips must reproduce every field to this relative tolerance (required: 1e-12;
# the files print floats with repr, so only the SI conversion's round-off remains).
ROUND_TRIP_TOL = 1e-12


@dataclass
class _Model:
    """A model being validated: its ZRP arm and the engines built for it."""

    name: str
    source: str
    kind: str
    arm: Arm | None
    path: Path | None = None
    chain: object | None = None  # converters' Chain (base, tip, joints) for URDF/MJCF files
    notes: list[str] = field(default_factory=list)
    refused: dict[str, str] = field(default_factory=dict)  # engine name -> why it has none
    robot: Robot | None = None  # a whole robot (then arm is None)

    @property
    def described(self) -> Arm | Robot:
        """What the states are drawn on and the sizes come from: the arm or the robot, SI."""
        return (self.arm if self.robot is None else self.robot).to_si()

    def info(self) -> ModelInfo:
        if self.robot is not None:
            r = self.robot
            return ModelInfo(
                name=self.name, source=self.source, kind=self.kind, n=r.n,
                joint_types="".join(r.joint_types), notes=list(self.notes),
                warnings=list(r.triangle_violations()), nq=r.nq, nv=r.nv,
                floating_base=bool(r.floating), joints=list(r.joint_names), whole=True)
        return ModelInfo(
            name=self.name, source=self.source, kind=self.kind, n=self.arm.n,
            joint_types="".join(self.arm.joint_types), notes=list(self.notes),
            warnings=[str(w) for w in check_arm(self.arm)], nq=self.arm.n, nv=self.arm.n,
            joints=list(self.arm.joint_names or ()),
        )


# -- models ---------------------------------------------------------------------------------


def _builtin() -> _Model:
    from zrp.examples import puma_type

    arm = puma_type()
    return _Model(arm.name, "built-in: zrp.examples.puma_type() (the paper's Tables 1 and 2)",
                  "builtin", arm)


@dataclass(frozen=True)
class ModelFile:
    """A URDF or MJCF file and the links (bodies) its chain runs between (None: the
    importer's default, or the run's ``base_link``/``tip_link``)."""

    path: Path
    base_link: str | None = None
    tip_link: str | None = None
    floating_base: bool = False


#: the model argument's suffix that floats a URDF's root (``PATH::floating``)
FLOATING = "floating"


def split_model(arg) -> tuple[Path, str | None, str | None, bool]:
    """A model argument -> (path, base, tip, floating): ``PATH``, ``PATH::BASE..TIP`` or
    ``PATH::floating`` (the whole robot, its root given a free joint)."""
    from zrp.converters import split_chain

    if isinstance(arg, ModelFile):
        return Path(arg.path), arg.base_link, arg.tip_link, arg.floating_base
    text = str(arg)
    suffix = formats.CHAIN_SEPARATOR + FLOATING
    if text.endswith(suffix):
        return Path(text[:-len(suffix)]), None, None, True
    return (*split_chain(text), False)


def _whole_robot(path: Path, kind: str, floating: bool) -> _Model | None:
    """The file as a whole robot (:func:`zrp.load` without a chain), or None where its
    joints are one serial chain on a fixed base (fixed frames may branch off it, as a UR's
    ``base`` and ``tool0``): compared as a chain, as before."""
    import zrp

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.simplefilter("ignore", NonPhysicalInertiaWarning)
        # an MJCF (a ZRP file) says itself whether its base floats: a free joint
        model = zrp.load(path, floating_base=floating and kind == "urdf")
    if not isinstance(model, Robot) or model.is_serial:
        return None
    said = [f"zrp[{path.name}]: {w.message}" for w in caught]
    if floating and kind != "urdf":
        said.append(f"zrp[{path.name}]: --floating-base (PATH::floating) floats a URDF's root "
                    f"only; a {kind.upper()} file's own joints say whether its base floats")
    base = ("a floating base (a free joint on the root link "
            + ("given by --floating-base" if floating and kind == "urdf" else "of the file")
            + ")") if model.floating else "a fixed base (a URDF's root is fixed unless "\
        "--floating-base or PATH::floating)" if kind == "urdf" else "a fixed base"
    note = (f"zrp[{path.name}]: the whole robot (no chain given): {model.n} joints, nq "
            f"{model.nq}, nv {model.nv}, {base}; read by zrp.load")
    return _Model(path.name, str(path), kind, None, path, notes=[note, *said], robot=model)


def load_model(arg, *, base_link: str | None = None, tip_link: str | None = None,
               floating_base: bool = False) -> _Model:
    """A model argument -> its ZRP arm (or whole robot) and kind.

    Args:
        arg: a path (``PATH::BASE..TIP`` gives its own chain, ``PATH::floating`` floats its
            root), a :class:`ModelFile`, an Arm, or None for the paper's arm.
        base_link, tip_link: the chain's ends, unless ``arg`` names its own; the rule is
            :func:`zrp.converters.import_model`'s, the same for every command. Without
            either, a file that is a tree is the whole robot.
        floating_base: a URDF's root gets a free joint (the whole robot; an MJCF says itself).

    Raises:
        ModelError: missing file, unknown format, or whatever the reader finds wrong.
    """
    from zrp.converters import import_model

    if arg is None:
        return _builtin()
    if isinstance(arg, Arm):
        return _Model(arg.name, arg.source, "zrp", arg)
    path, base, tip, floating = split_model(arg)
    floating = floating or floating_base
    base = base if base is not None else base_link
    tip = tip if tip is not None else tip_link
    kind = formats.of(path).name
    if not path.is_file():
        raise ModelError(f"{path}: no such file")
    if base is None and tip is None:
        whole = _whole_robot(path, kind, floating)
        if whole is not None:
            return whole
    elif floating:
        raise ModelError(f"{path}: a chain's base is fixed; --floating-base (PATH::floating) "
                         "is for the whole robot (no ::BASE..TIP, --base-link or --tip-link)")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # the triangle inequality is reported with the other model checks
        warnings.simplefilter("ignore", NonPhysicalInertiaWarning)
        arm, chain = import_model(path, base_link=base, tip_link=tip)
    said = [f"zrp[{path.name}]: {w.message}" for w in caught]
    if chain is None:
        return _Model(path.name, str(path), kind, arm, path, notes=said)
    note = (f"zrp[{path.name}]: imported by zrp.converters.from_{kind}: chain from "
            f"{chain.base!r} to {chain.tip!r}"
            + (f", locked: {', '.join(chain.locked)}" if chain.locked else ""))
    return _Model(path.name, str(path), kind, arm, path, chain=chain,
                  notes=[note, *(f"zrp[{path.name}]: {x}" for x in chain.notes), *said])


@dataclass
class _Built:
    """An engine built for a model, with its registry entry and how it got the model."""

    engine: Engine
    spec: EngineSpec
    reader: str

    def info(self, computed: list[str]) -> EngineInfo:
        e, s = self.engine, self.spec
        return EngineInfo(e.name, e.version, e.model, kind=s.name, library=s.library,
                          reader=self.reader, quantities=computed,
                          tolerances=dict(s.tolerances), tolerance_note=s.tolerance_note)


def _said(exc: Exception) -> str:
    """What an engine raised, on one line; its type too where it is not one of the errors an
    engine raises by design (an engine's library failing in its own way, or a defect)."""
    if isinstance(exc, (ValueError, ArithmeticError, RuntimeError)):
        return one_line(exc)
    kind = type(exc)
    return f"{kind.__module__}.{kind.__qualname__}: {one_line(exc)}"


def build_engines(model: _Model, specs: list[EngineSpec] | None = None) -> list[_Built]:
    """The engines of ``specs`` (default: zrp, Pinocchio, MuJoCo) for one model.

    An engine whose library parses the model's file format reads the user's file itself
    (``from_file``); otherwise it gets the arm (``from_arm``: zrp's converters write it in a
    format the library reads). An engine whose library refuses a URDF file, or the arm, is left
    out with a note (and in the model's ``refused``); the others are still compared. Where an
    MJCF parser refuses the file (Pinocchio's and Drake's read part of MJCF: not several
    joints in one body, not sites), an engine that gets the arm as URDF gets it that way
    instead, said in a note and its reader.
    """
    specs = registry.builtin() if specs is None else specs
    if model.robot is not None:
        return _build_robot_engines(model, specs)
    tag = f"[{model.name}]"
    built: list[_Built] = []
    si = model.arm.to_si()
    links = {}
    if model.chain is not None:
        links = {"joint_names": list(model.chain.joints), "tip_link": model.chain.tip,
                 "base_link": model.chain.base}
    for spec in specs:
        name = f"{spec.name}{tag}"
        refusal = None
        if model.path is not None and model.chain is not None and spec.reads(model.kind):
            # URDF has no gravity: every engine uses the import's; MJCF: the file's own
            gravity = si.gravity if model.kind == "urdf" else None
            try:
                engine = spec.from_file(model.path, gravity=gravity, name=name,
                                        model_name=model.name, **links)
                built.append(_Built(engine, spec,
                                    f"{spec.readers[model.kind]} on {model.path.name}"))
                continue
            except Exception as exc:  # ModelError is a ValueError; a library's own errors
                refusal = f"{spec.library} refuses {model.path.name}: {_said(exc)}"
            if model.kind != "mjcf" or spec.arm_format == "mjcf":  # its parser refuses it
                model.refused[name] = refusal
                model.notes.append(f"{name}: NOT COMPARED: {refusal}")
                continue
        reader = spec.arm_reader
        if model.chain is not None:
            reader = f"zrp.converters.from_{model.kind} import, then {reader}"
        try:
            engine = spec.from_arm(model.arm, name=name, model_name=model.name)
        except Exception as exc:
            model.refused[name] = refusal or f"{spec.library} refuses the arm: {_said(exc)}"
            model.notes.append(f"{name}: NOT COMPARED: {model.refused[name]}")
            continue
        if refusal:  # an MJCF parser covering part of MJCF (Pinocchio's, Drake's)
            model.notes.append(f"{name}: {refusal}; compared on the import written by zrp's "
                               "converters instead")
            reader += f" ({spec.library}'s parser refuses {model.path.name})"
        built.append(_Built(engine, spec, reader))
    if model.kind == "urdf" and any(b.reader.endswith(model.path.name) for b in built):
        where = ("zrp's <zrp gravity> element" if _has_zrp_gravity(model.path)
                 else "standard gravity along -z of the root link")
        model.notes.append(f"URDF has no gravity element: all engines use "
                           f"{np.round(si.gravity, 6).tolist()} m/s^2 ({where})")
    for b in built:
        model.notes.extend(b.engine.notes)
    return built


def _build_robot_engines(model: _Model, specs: list[EngineSpec]) -> list[_Built]:
    """:func:`build_engines` for a whole robot: each engine with ``from_robot`` on the robot
    (zrp) or on the user's file read by its own parser (where it reads the format); one
    without, or whose library refuses the file, is left out with a note (and in ``refused``,
    so that the coverage says so)."""
    si = model.robot.to_si()
    built: list[_Built] = []
    reads = model.path is not None
    # URDF has no gravity: every engine uses zrp's reading of it; MJCF: each its own
    gravity = si.gravity if model.kind != "mjcf" else None
    for spec in specs:
        name = f"{spec.name}[{model.name}]"
        if spec.from_robot is None:
            why = (f"{spec.library}'s adapter compares chains only; a whole robot needs "
                   "PATH::BASE..TIP for it")
        elif spec.distribution is not None and not (reads and spec.reads(model.kind)):
            why = f"{spec.library} reads no {model.kind.upper()} file"
        else:
            path = model.path if spec.distribution is not None else None
            try:
                engine = spec.from_robot(si, path, gravity=gravity, name=name,
                                         model_name=model.name)
            except Exception as exc:  # ModelError is a ValueError; a library's own errors
                why = f"{spec.library} refuses {model.path.name}: {_said(exc)}"
            else:
                reader = (f"{spec.readers[model.kind]} on {model.path.name}"
                          if path is not None else spec.arm_reader.replace("the arm", "the robot"))
                built.append(_Built(engine, spec, reader))
                continue
        model.refused[name] = why
        model.notes.append(f"{name}: NOT COMPARED (whole robot): {why}")
    if model.kind == "urdf":
        model.notes.append(f"URDF has no gravity element: all engines use "
                           f"{np.round(si.gravity, 6).tolist()} m/s^2")
    for b in built:
        model.notes.extend(b.engine.notes)
    return built


def share_frames(built: list[_Built]) -> list[str]:
    """The frames every whole-robot engine of a run has (zrp's order: links, then named
    frames), set on each (``use_frames``) for the frame quantities; a note on the first
    engine lists them and what was left out."""
    robots = [b.engine for b in built if hasattr(b.engine, "use_frames")]
    if not robots:
        return []
    shared = [f for f in robots[0].available_frames
              if all(f in e.available_frames for e in robots[1:])]
    for e in robots:
        e.use_frames(shared)
    return shared


def _has_zrp_gravity(path: Path) -> bool:
    """Whether a URDF carries zrp's ``<zrp gravity="..."/>`` extension element."""
    from lxml import etree

    root = etree.parse(str(path), etree.XMLParser(resolve_entities=False, no_network=True))
    return any(el.get("gravity") is not None for el in root.getroot().findall("zrp"))


# -- round trips ----------------------------------------------------------------------------


def arm_difference(a: Arm, b: Arm) -> tuple[float, str]:
    """Largest difference of any numeric field of two arms relative to the field's largest
    entry, and the field's name (``inf`` when joint counts, types, prismatic collars, which
    limits are known, joint names or the names of the chain's ends differ)."""
    a, b = a.to_si(), b.to_si()
    if a.n != b.n:
        return np.inf, f"{a.n} joints against {b.n}"
    if not np.array_equal(a.prismatic, b.prismatic):
        return np.inf, f"joint types {''.join(a.joint_types)} against {''.join(b.joint_types)}"
    collar = a.prismatic & (a.distal != b.distal)
    if collar.any():
        return np.inf, f"collar of joint {int(np.argmax(collar)) + 1}"
    if not np.array_equal(np.isfinite(a.limits), np.isfinite(b.limits)):
        return np.inf, "joint limits known for different joints"
    for what in ("joint_names", "base_link", "tip_link"):  # a chain's names mean the same
        if getattr(a, what) != getattr(b, what):
            return np.inf, f"{what} {getattr(a, what)!r} against {getattr(b, what)!r}"
    fields = ("axes", "c", "d", "mass", "inertia", "origin", "gravity", "hand_axial",
              "hand_transverse")
    worst, where = 0.0, "every field"
    for f in fields + ("limits",):
        x, y = np.asarray(getattr(a, f)), np.asarray(getattr(b, f))
        if f == "limits":
            ok = np.isfinite(x)
            x, y = x[ok], y[ok]
        scale = max(np.abs(x).max(initial=0.0), np.abs(y).max(initial=0.0))
        err = np.abs(x - y).max(initial=0.0) / scale if scale > 0 else 0.0
        if err > worst:
            worst, where = float(err), f
    return worst, where


def round_trips(model: _Model) -> list[RoundTrip]:
    """ZRP -> URDF -> ZRP and ZRP -> MJCF -> ZRP of the model's arm, through the converters
    (none for a whole robot: the converters write chains)."""
    from zrp.converters.mjcf import from_mjcf, to_mjcf
    from zrp.converters.urdf import from_urdf, to_urdf

    out = []
    if model.robot is not None:
        return out
    for fmt, write, read in (("URDF", to_urdf, from_urdf), ("MJCF", to_mjcf, from_mjcf)):
        name = f"{model.name}: ZRP -> {fmt} -> ZRP"
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the triangle inequality, said elsewhere
                back = read(write(model.arm))
        except (ModelError, ValueError) as exc:
            out.append(RoundTrip(name, False, np.inf, f"failed: {exc}"))
            continue
        err, where = arm_difference(model.arm, back)
        passed = err <= ROUND_TRIP_TOL
        if err == 0:
            detail = "every field identical"
        elif passed:
            detail = (f"every field within {err:.2g} relative (largest: {where}; tolerance "
                      f"{ROUND_TRIP_TOL:g})")
        else:
            detail = f"{where} differs by {err:.3g} relative (tolerance {ROUND_TRIP_TOL:g})"
        out.append(RoundTrip(name, passed, err, detail))
    return out


# -- the run --------------------------------------------------------------------------------


def evaluate(engine: Engine, states: StateSet, quantities=None,
             elapsed: dict[str, float] | None = None
             ) -> tuple[dict[str, np.ndarray | None], dict[str, str]]:
    """Quantities (default: every one of the table) from one engine on the states (a chunk of
    a run), one batch call each.

    Args:
        engine: the engine.
        states: the states.
        quantities: the names of the quantities to compute; None: the whole table.
        elapsed: quantity -> seconds spent, added to (for the throughput).

    Returns:
        (values, errors): quantity -> values (N, m), flattened by the quantity table
        (hand_pose as (N, 12): R row by row, then p), or None when the engine raised;
        quantity -> what it raised.
    """
    values, errors = {}, {}
    arrays = states.arrays()
    for q in (TABLE[k] for k in (TABLE if quantities is None else quantities)):
        start = time.perf_counter()
        try:
            values[q.name] = q.flatten(getattr(engine, q.name)(*(arrays[k] for k in q.inputs)))
        except Exception as exc:  # StateError is a ValueError; a library's own errors
            values[q.name] = None
            errors[q.name] = f"{q.name} failed: {_said(exc)}"
        if elapsed is not None:
            elapsed[q.name] = elapsed.get(q.name, 0.0) + time.perf_counter() - start
    return values, errors


def _warm_up(engine: Engine, states: StateSet, quantities) -> None:
    """One state through every quantity: compiled kernels load and caches fill, outside the
    timed calls."""
    arrays = states.arrays()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for q in (TABLE[k] for k in quantities):
            try:
                getattr(engine, q.name)(*(arrays[k][:1] for k in q.inputs))
            except Exception:  # said by evaluate, on the same state
                pass


def arm_effort_scale(arm: Arm) -> float:
    """Effort of a unit acceleration of the whole arm about its base origin, SI.

    ``sum_k m_k rho^2 + lambda_max(I_k)`` (times 1 rad/s^2), with ``rho = |origin| + sum |b|
    + max |c|`` bounding every mass centre's distance from the base origin in any
    configuration; and at least the total mass (times 1 m/s^2, for prismatic joints).
    """
    si = arm.to_si()
    rho = (np.linalg.norm(si.origin) + np.linalg.norm(si.b, axis=1).sum()
           + np.linalg.norm(si.c, axis=1).max(initial=0.0))
    spin = np.linalg.eigvalsh(si.inertia)[:, -1].sum() if si.n else 0.0
    return float(max(si.mass.sum() * rho**2 + spin, si.mass.sum()))


def compare_chunk(acc: Accumulator, start: int, va: dict, vb: dict, states: StateSet, *,
                  arm_scale: float = 0.0) -> np.ndarray:
    """Add one chunk of two engines' :func:`evaluate` values to the comparison ``acc`` of one
    quantity: efforts are also judged against the effort of a unit acceleration (the larger of
    the mass matrices' and ``arm_scale``, :func:`arm_effort_scale` of the arms, fixed on the
    first chunk), forward dynamics through the mass matrix (:mod:`zrp.validation.compare`).

    Returns:
        The chunk's per-state relative errors.
    """
    spec = TABLE[acc.quantity]
    x, y = va.get(acc.quantity), vb.get(acc.quantity)
    W = [v.get(spec.weight) for v in (va, vb)] if spec.weight else []
    weight = None
    if any(w is None for w in W):
        x = y = None
    elif W and x is not None:
        weight = 0.5 * (W[0] + W[1])
        n = int(round(weight.shape[1] ** 0.5))
        weight = weight.reshape(len(weight), n, n)
    scale = 0.0
    if spec.effort and acc.floor is None:
        scale = max(unit_acceleration_effort([va.get("mass_matrix"), vb.get("mass_matrix")]),
                    arm_scale)
    return acc.add(start, x, y, states.arrays(), scale=scale, weight=weight)


def compare_pair(quantity: str, a: str, b: str, va: dict, vb: dict, *, model: str,
                 tolerance: float, states: StateSet, arm_scale: float = 0.0
                 ) -> QuantityComparison:
    """Compare engines ``a`` and ``b`` (names) on one quantity, from their :func:`evaluate`
    values on all of ``states`` at once (a run compares chunk by chunk, :func:`compare_chunk`)."""
    acc = Accumulator(quantity, a, b, model=model, tolerance=tolerance, seed=states.seed)
    compare_chunk(acc, 0, va, vb, states, arm_scale=arm_scale)
    return acc.result()


# -- chunks, in this process or on a Dask cluster -------------------------------------------


@dataclass(frozen=True)
class _Pair:
    """One comparison of a run: a quantity between two of its engines (indices into the run's
    engines), what every process of the run builds its accumulator from."""

    quantity: str
    a: int
    b: int
    model: str
    tolerance: float


@dataclass
class _Engines:
    """What a process evaluating chunks holds, built once: the run's engines, its comparisons
    and each one's arm scale (:func:`arm_effort_scale`), the arm the states are drawn on, and a
    lock (a worker of an existing cluster may run two tasks at once; an engine holds one
    library state, ``MjData`` say, so its chunks take turns)."""

    built: list[_Built]
    pairs: list[_Pair]
    scales: list[float]
    arm: Arm | Robot
    lock: threading.Lock = field(default_factory=threading.Lock)

    @classmethod
    def of(cls, loaded: list[_Model], built: list[_Built], tolerance: float) -> _Engines:
        scale_of = {m.name: arm_effort_scale(m.arm) if m.robot is None else 0.0
                    for m in loaded}
        pairs = []
        for q in TABLE:
            for (i, x), (j, y) in itertools.combinations(enumerate(built), 2):
                if q not in x.spec.quantities or q not in y.spec.quantities:
                    continue
                a, b = x.engine, y.engine
                pairs.append(_Pair(
                    q, i, j, a.model if a.model == b.model else f"{a.model} vs {b.model}",
                    max(x.spec.tolerance(q, tolerance), y.spec.tolerance(q, tolerance))))
        scales = [max(scale_of[built[p.a].engine.model], scale_of[built[p.b].engine.model])
                  for p in pairs]
        return cls(built, pairs, scales, loaded[0].described)


@dataclass(frozen=True)
class _Job:
    """A run as its workers see it: how to build its engines (the model arguments, links and
    registry entries) and which states to draw; ``engines`` (name, library version) is what
    the run's own process built, which every worker's engines must be."""

    token: str
    models: tuple
    base_link: str | None
    tip_link: str | None
    floating_base: bool
    specs: tuple[EngineSpec, ...]
    tolerance: float
    states: int
    seed: int
    engines: tuple[tuple[str, str], ...]
    keep_rel: bool


@dataclass
class _ChunkResult:
    """One chunk's share of a run: each comparison's :class:`Accumulator` over the chunk alone
    (merged in chunk order, :meth:`Accumulator.merge`), the first error of each engine and
    quantity, the seconds spent per engine and quantity, what each library warned about, and,
    for ``--save-states``, the chunk's states and per-state relative errors."""

    start: int
    count: int
    accs: list[Accumulator]
    errors: dict[tuple[str, str], str]
    elapsed: dict[str, dict[str, float]]
    warnings: dict[str, list[str]]
    arrays: dict[str, np.ndarray] | None = None
    rel: np.ndarray | None = None


def _load(args: list, base_link: str | None, tip_link: str | None,
          unpaired: list[str], floating_base: bool = False) -> list[_Model]:
    """The run's models, named uniquely, with the same joint count (chains) or the same sizes
    (whole robots); not chains and whole robots together."""
    loaded = [load_model(a, base_link=base_link, tip_link=tip_link,
                         floating_base=floating_base) for a in args]
    _unique_names(loaded)
    if len({m.robot is None for m in loaded}) > 1:
        raise ModelError("a run compares chains or whole robots, not both: "
                         + ", ".join(f"{m.name} is " + ("a chain" if m.robot is None
                                                       else "a whole robot") for m in loaded))
    if len({m.arm.n for m in loaded if m.arm is not None}) > 1:
        raise ModelError("models describe different arms: "
                         + ", ".join(f"{m.name} has {m.arm.n} joints" for m in loaded))
    if len({(m.robot.nq, m.robot.nv) for m in loaded if m.robot is not None}) > 1:
        raise ModelError("models describe different robots: " + ", ".join(
            f"{m.name} has nq {m.robot.nq}, nv {m.robot.nv}" for m in loaded))
    for m in loaded:
        m.notes.extend(unpaired)
    return loaded


def _chunk_result(own: _Engines, job: _Job, start: int, chunk: StateSet,
                  floors: list[float] | None, *, warm: bool = False) -> _ChunkResult:
    """Every engine on one chunk (one batch call per quantity), every comparison on it.

    Args:
        floors: each comparison's floor, fixed by the first chunk; None: this is the first.
        warm: one state through every quantity first, outside the timed calls.
    """
    names = [b.engine.name for b in own.built]
    values: dict[str, dict] = {name: {} for name in names}
    elapsed: dict[str, dict] = {name: {} for name in names}
    errors = {}
    for b in own.built:
        if hasattr(b.engine, "warnings"):  # this chunk's own, merged by the run in chunk order
            b.engine.warnings = []
        if warm:
            _warm_up(b.engine, chunk, b.spec.quantities)
    # quantity by quantity (each engine still computes its quantities in the table's order),
    # each compared as soon as it and its weight are there and then dropped: a chunk holds
    # the mass matrices and one quantity of every engine, not every quantity of every engine
    computes = {b.engine.name: b.spec.quantities for b in own.built}

    def ready(k: int) -> bool:
        """Whether pair k's values are all there: its quantity, the matrix it is weighted by,
        on the first chunk the mass matrices its effort scale takes (compare_chunk); one an
        engine does not compute is there as nothing."""
        p = own.pairs[k]
        spec = TABLE[p.quantity]
        need = {p.quantity, spec.weight, "mass_matrix" if spec.effort and floors is None
                else None} - {None}
        return all(x in values[name] or x not in computes[name]
                   for name in (names[p.a], names[p.b]) for x in need)

    todo = dict.fromkeys(range(len(own.pairs)))
    accs: list = [None] * len(own.pairs)
    rel: list = [None] * len(own.pairs)
    for q in TABLE:
        for b in own.built:
            if q in b.spec.quantities:
                got, said = evaluate(b.engine, chunk, [q], elapsed[b.engine.name])
                values[b.engine.name].update(got)
                errors.update({(b.engine.name, k): why for k, why in said.items()})
        for k in [k for k in todo if ready(k)]:
            p = own.pairs[k]
            a, b = names[p.a], names[p.b]
            acc = Accumulator(p.quantity, a, b, model=p.model, tolerance=p.tolerance,
                              seed=job.seed)
            acc.floor = None if floors is None else floors[k]
            rel[k] = compare_chunk(acc, start, values[a], values[b], chunk,
                                   arm_scale=own.scales[k])
            accs[k] = acc
            del todo[k]
        pending = {own.pairs[k].quantity for k in todo}
        for v in values.values():  # the mass matrices stay: weights and effort scales
            for x in [x for x in v if x not in pending and x != "mass_matrix"]:
                v[x] = None if v[x] is None else True  # computed (or not), values gone
    # the errors in the order one engine after the other gives them
    order = {(b.engine.name, q): (i, j) for i, b in enumerate(own.built)
             for j, q in enumerate(b.spec.quantities)}
    errors = {k: errors[k] for k in sorted(errors, key=order.__getitem__)}
    warned = {b.engine.name: list(getattr(b.engine, "warnings", ())) for b in own.built}
    keep = job.keep_rel
    return _ChunkResult(start, chunk.count, accs, errors, elapsed, warned,
                        chunk.arrays() if keep else None,
                        (np.stack(rel, axis=1) if rel else np.zeros((chunk.count, 0)))
                        if keep else None)


#: a worker process's engines: of one run at a time (job token -> engines)
_WORKER_ENGINES: dict[str, _Engines] = {}
_WORKER_LOCK = threading.Lock()


def _worker_engines(job: _Job) -> _Engines:
    """The run's engines in this worker process, built on its first task of the run (the
    first state of the run through every quantity, as the run's own process warms up)."""
    with _WORKER_LOCK:
        own = _WORKER_ENGINES.get(job.token)
        if own is not None:
            return own
        _WORKER_ENGINES.clear()  # a finished run's engines go
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # said by the run's own process
            loaded = _load(list(job.models), job.base_link, job.tip_link, [], job.floating_base)
            built = [b for m in loaded for b in build_engines(m, list(job.specs))]
            share_frames(built)
        mine = tuple((b.engine.name, b.engine.version) for b in built)
        if mine != job.engines:
            raise RuntimeError(f"a Dask worker built other engines than the run: {mine} "
                               f"against {job.engines} (other libraries installed there?)")
        own = _Engines.of(loaded, built, job.tolerance)
        one = state_chunk(own.arm, job.states, job.seed, 0)
        for b in built:
            _warm_up(b.engine, one, b.spec.quantities)
        _WORKER_ENGINES[job.token] = own
        return own


def _prepare(job: _Job) -> None:
    """A worker's engines built ahead of its first chunk (a task of its own)."""
    _worker_engines(job)


def _chunk_task(job: _Job, start: int, floors: list[float]) -> _ChunkResult:
    """One chunk of a run on a Dask worker: its states drawn there from the seed."""
    own = _worker_engines(job)
    with own.lock:
        chunk = state_chunk(own.arm, job.states, job.seed, start // CHUNK)
        return _chunk_result(own, job, start, chunk, floors)


def _return_memory() -> None:
    """The freed heap back to the system (glibc's ``malloc_trim``), once this process has
    done its chunk and the workers do the rest: it keeps its peak otherwise, held while the
    workers reach theirs. (Dask's workers trim their own: its ``MALLOC_TRIM_THRESHOLD_``.)"""
    import ctypes

    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc: nothing to do
        pass


def _on_cluster(client, job: _Job, floors: list[float], starts) -> Iterator[_ChunkResult]:
    """The chunks starting at ``starts`` on the client's cluster, yielded in order; at most
    two per worker submitted and not yet yielded, so that the results waiting to be merged
    (and their arrays, for ``--save-states``) do not grow with the states."""
    from distributed import as_completed

    window = 2 * max(worker_count(client), 1)
    todo = iter(starts)
    running = as_completed()
    done: dict[int, _ChunkResult] = {}
    order = list(starts)
    yielded = submitted = 0

    def submit() -> None:
        nonlocal submitted
        start = next(todo, None)
        if start is not None:
            running.add(client.submit(_chunk_task, job, start, floors, pure=False,
                                      key=f"zrp-validate-{job.token}-{start}"))
            submitted += 1

    for _ in range(window):
        submit()
    for future in running:
        r = future.result()
        future.release()
        done[r.start] = r
        while yielded < len(order) and order[yielded] in done:
            yield done.pop(order[yielded])
            yielded += 1
            if submitted - yielded < window:
                submit()


def validate(
    models=(),
    *,
    states: int = 10_000,
    seed: int = 0,
    tolerance: float = 1e-9,
    progress=True,
    base_link: str | None = None,
    tip_link: str | None = None,
    worked: bool = True,
    command: str | None = None,
    engines=None,
    allow_missing: tuple[str, ...] | list[str] = (),
    save_states: str | Path | None = None,
    workers: int = 1,
    client=None,
    floating_base: bool = False,
) -> ValidationRun:
    """Run the engines on the same random states and compare them, every pair, every quantity.

    The states are drawn, evaluated and compared a chunk at a time
    (:func:`zrp.validation.states.state_chunks`): the run keeps only what the report needs (each
    comparison's histogram, maxima and worst state, :class:`zrp.validation.compare.Accumulator`),
    so its memory does not grow with ``states``.

    Args:
        models: model arguments: paths to ZRP (``.toml``), URDF or MJCF (``.xml``, ``.mjcf``)
            files, :class:`ModelFile` (a file with its own base and tip link),
            :class:`zrp.Arm` objects, or None for the paper's arm; empty: the paper's arm.
            Several are descriptions of the same arm and are all compared with each other.
        states: number of random states (>= 1).
        seed: seed of the states (:func:`zrp.validation.states.state_set` on the first model).
        tolerance: relative tolerance (see :mod:`zrp.validation.compare` for the error measure).
        progress: show a progress bar on stderr; or a ``tqdm`` bar to advance (left open, so
            that the caller's next phase can follow on it).
        base_link, tip_link: URDF/MJCF: the chain's first and last link (body).
        worked: include the paper's worked example when the paper's arm is validated.
        command: the command line to record (default: rebuilt from the arguments).
        engines: registry names (:mod:`zrp.validation.registry`) or
            :class:`~zrp.validation.registry.EngineSpec` objects, in order; default: every
            registered engine usable here (those that are not are listed in the run's
            ``unavailable``).
        allow_missing: engines (registry names such as ``"mujoco"``, or names in the run such
            as ``"mujoco[a.urdf]"``) whose absence is accepted: still recorded and stated, but
            the run is not incomplete for it (:mod:`zrp.validation.coverage`).
        save_states: an ``.npz`` file for the raw arrays (states and per-state relative errors,
            :mod:`zrp.validation.raw`); None: none are kept.
        workers: processes evaluating the chunks: 1 evaluates every chunk here, one after the
            other; more start an embedded Dask ``LocalCluster`` for the run (at most one
            worker per chunk after the first), whose workers build the engines once each and
            evaluate the chunks after the first while this process evaluates the first. A run
            of one chunk starts no cluster.
        client: a ``dask.distributed.Client``: the chunks after the first go to its cluster
            (whose workers must be able to import zrp and the engines' libraries and read the
            model files), instead of ``workers``.
        floating_base: every URDF file without a chain is the whole robot with a free joint
            on its root link (per model: ``PATH::floating``).

    Where the chunks are evaluated changes nothing but the time: each is drawn from the seed
    where it is evaluated (:func:`zrp.validation.states.state_chunk`), its comparisons' floors
    are the first chunk's, and the chunks' histograms, maxima and worst states are merged in
    chunk order (:meth:`zrp.validation.compare.Accumulator.merge`), so the run is the one a
    single process gives, bit for bit, apart from its timings.

    Raises:
        ModelError: a model that cannot be read, or models with different joint counts.
        ValueError: ``states`` < 1, a negative ``seed`` or a negative ``tolerance``; an
            engine that is unknown or not installed (naming it); an ``allow_missing`` entry
            that names no registered engine; ``workers`` < 1, or ``workers`` with ``client``.
        RuntimeError: a Dask worker built other engines than this process (other libraries
            installed there).
    """
    if states < 1:
        raise ValueError(f"states must be >= 1, got {states}")
    if seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed}")
    if not tolerance >= 0:
        raise ValueError(f"tolerance must be >= 0, got {tolerance}")
    if not isinstance(workers, (int, np.integer)) or isinstance(workers, bool) or workers < 1:
        raise ValueError(f"workers must be a whole number >= 1, got {workers!r}")
    if client is not None and workers != 1:
        raise ValueError("workers is for the embedded cluster; a client brings its own")
    check_engine_names(allow_missing, "allow_missing")
    if engines is None:
        specs, unavailable = registry.engines()
    else:
        specs, unavailable = registry.select(engines), {}
    started = datetime.now(timezone.utc).isoformat(timespec="seconds")
    t0 = time.perf_counter()
    bar = progress if hasattr(progress, "update") else progress_bar(states, not progress)
    bar.set_description_str("zrp validate: loading models")
    args = list(models) or [None]
    loaded = _load(args, base_link, tip_link, [], floating_base)
    whole = loaded[0].robot is not None
    # the quantities of the run's scope, a chain's or a whole robot's
    specs = [replace(sp, quantities=of_scope(sp.robot_quantities if whole else sp.quantities,
                                             whole)) for sp in specs]
    specs, unpaired = _pair_optional(specs)
    for m in loaded:
        m.notes.extend(unpaired)
    bar.set_description_str("zrp validate: building engines")
    built_of = {m.name: build_engines(m, specs) for m in loaded}
    built = [b for m in loaded for b in built_of[m.name]]
    frames = share_frames(built)
    if whole:
        loaded[0].notes.append(
            f"frames compared (pose and Jacobian, X[k] in frame_poses, in this order): "
            f"{', '.join(frames) or 'none'}")
    own = _Engines.of(loaded, built, tolerance)
    notes_of = {m.name: m.notes for m in loaded}
    by_name = {b.engine.name: b.engine for b in built}
    raw = None
    if save_states is not None:
        raw = RawWriter(save_states, states, own.arm.nv if whole else own.arm.n,
                        [f"{p.quantity}: {built[p.a].engine.name} vs {built[p.b].engine.name}"
                         for p in own.pairs], nq=own.arm.nq if whole else None)
    elapsed = {b.engine.name: {} for b in built}
    warned = {b.engine.name: [] for b in built}  # what each library warned, in chunk order
    reasons: dict = {}  # (engine name, quantity) -> why it has no values (said once)

    def merge(r: _ChunkResult) -> None:
        """A chunk's results into the run's, chunk by chunk in order (as one process adds
        them)."""
        for acc, part in zip(accs, r.accs, strict=True):
            acc.merge(part)
        for (name, q), why in r.errors.items():
            if (name, q) not in reasons:
                reasons[(name, q)] = why
                notes_of[by_name[name].model].append(f"{name}: {why}")
        for name, ts in r.elapsed.items():
            for q, t in ts.items():
                elapsed[name][q] = elapsed[name].get(q, 0.0) + t
        for name, ws in r.warnings.items():
            warned[name].extend(w for w in ws if w not in warned[name])
        if raw is not None:
            raw.add(r.arrays, r.rel)
        bar.update(r.count)

    job = _Job(uuid.uuid4().hex, tuple(args), base_link, tip_link, floating_base,
               tuple(specs), tolerance,
               states, seed, tuple((b.engine.name, b.engine.version) for b in built),
               raw is not None)
    chunks = -(-states // CHUNK)
    spread = chunks > 1 and (client is not None or workers > 1)
    try:
        with contextlib.ExitStack() as stack:
            if spread:
                stack.enter_context(quiet_logs())
            if spread and client is None:  # chunk 0 is this process's: one worker fewer
                client = stack.enter_context(dask_client(workers=min(workers, chunks - 1)))
            if spread:  # the workers build their engines while this process does chunk 0
                prepared = [client.submit(_prepare, job, pure=False)
                            for _ in range(worker_count(client))]
                stack.callback(client.cancel, prepared)
            bar.set_description_str("zrp validate: comparing")
            # the first chunk fixes every comparison's floor (Accumulator) and names the
            # causes' black boxes: here, before the others
            first = state_chunk(own.arm, states, seed, 0)
            r = _chunk_result(own, job, 0, first, None, warm=True)
            accs = [Accumulator(a.quantity, a.engine_a, a.engine_b, model=a.model,
                                tolerance=a.tolerance, seed=seed) for a in r.accs]
            merge(r)
            floors = [acc.floor for acc in accs]
            if spread:
                _return_memory()
            rest = range(CHUNK, states, CHUNK)
            for r in (_on_cluster(client, job, floors, rest) if spread else
                      (_chunk_result(own, job, s, state_chunk(own.arm, states, seed, s // CHUNK),
                                     floors) for s in rest)):
                merge(r)
        for b in built:  # what the library warned about while computing (MuJoCo's engine)
            notes_of[b.engine.model].extend(f"{b.engine.name}: warned while computing: {w}"
                                            for w in warned[b.engine.name])
        if raw is not None:
            bar.set_description_str("zrp validate: saving states")
            raw.close()
            raw = None
    finally:
        if raw is not None:
            raw.close(write=False)
    # an engine without values of a quantity (or of the matrix it is weighted by) on some chunk
    # is not compared on it: a gap in the coverage, not a disagreement
    computed = {}
    for q in TABLE:
        weight = TABLE[q].weight
        computed[q] = []
        for b in built:
            name = b.engine.name
            if q not in b.spec.quantities or (name, q) in reasons:
                continue
            if weight and (name, weight) in reasons:
                reasons[(name, q)] = reasons[(name, weight)]
                continue
            computed[q].append(name)
    for m in loaded:
        reasons.update({(name, None): why for name, why in m.refused.items()})
    comparisons = [acc.result() for acc in accs
                   if acc.engine_a in computed[acc.quantity]
                   and acc.engine_b in computed[acc.quantity]]
    throughput = [Throughput(e.name, q, e.model, 1e6 * t / states, states)
                  for e in (b.engine for b in built) for q, t in elapsed[e.name].items()
                  if (e.name, q) not in reasons]
    from .causes import find_causes

    bar.set_description_str("zrp validate: causes")
    # the engines that gave torques (one that failed on them is said in the coverage)
    torques_of = {m: [b for b in bs if "inverse_dynamics" in b.spec.quantities
                      and (b.engine.name, "inverse_dynamics") not in reasons]
                  for m, bs in built_of.items()}
    # black boxes: those other than zrp's own recursion; identified on the first chunk
    if whole:
        causes = _whole_robot_causes(comparisons)
    else:
        causes = find_causes(loaded, {m: [b.engine for b in bs if b.spec.name != "zrp"]
                                      for m, bs in torques_of.items()}, first, comparisons)

    expected = {f"{sp.name}[{m.name}]": sp.quantities for m in loaded for sp in specs}
    # the quantities no engine of the run computes (the derivatives without two engines that
    # compute them) are not part of it
    quantities = [q for q in TABLE if any(q in sp.quantities for sp in specs)]
    coverage = coverage_of(expected, quantities, computed, reasons, allow_missing)
    bar.set_description_str("zrp validate: round trips")
    trips = [t for m in loaded for t in round_trips(m)]
    example = None
    if worked and any(m.kind == "builtin" for m in loaded):
        bar.set_description_str("zrp validate: worked example")
        m = next(m for m in loaded if m.kind == "builtin")
        example = worked_example_record(torques_of[m.name])
    if bar is not progress:
        bar.close()
    names = [sp.name for sp in specs]
    return ValidationRun(
        command=command or _command(args, states, seed, tolerance, base_link, tip_link,
                                    None if engines is None else names, allow_missing),
        seed=seed, states=states, tolerance=tolerance,
        models=[m.info() for m in loaded],
        engines=[b.info([q for q in b.spec.quantities if (b.engine.name, q) not in reasons])
                 for b in built],
        comparisons=comparisons, throughput=throughput, round_trips=trips,
        worked_example=example, started=started, duration_s=time.perf_counter() - t0,
        requested=names, unavailable=unavailable, coverage=coverage,
        causes=causes,
    )


def _whole_robot_causes(comparisons: list[QuantityComparison]) -> list[str]:
    """The ``cause:`` line of a whole-robot run that disagrees: causes are looked for on
    chains only (:mod:`zrp.validation.causes`), so none is named, and the line says that
    they were not looked for (not that nothing explains them)."""
    failed = [c for c in comparisons if not c.passed]
    if not failed:
        return []
    worst = max(failed, key=lambda c: c.max_rel)
    return [f"cause: not found: {len(failed)} disagreements of whole robots (worst "
            f"{worst.quantity} {worst.max_rel:.2e}, {worst.engine_a} vs {worst.engine_b}); "
            "causes are not looked for on whole robots yet: validate their chains "
            "(PATH::BASE..TIP) for them"]


def _pair_optional(specs: list[EngineSpec]) -> tuple[list[EngineSpec], list[str]]:
    """The engines with the quantities only some libraries compute (the derivatives,
    :data:`zrp.validation.quantities.DERIVATIVES`) left out where fewer than two of the run's
    engines compute them: nothing to compare them with, so neither computed nor expected (a
    run of zrp and Drake stays complete). Returns the specs and a note per quantity left out."""
    notes, drop = [], set()
    for q in DERIVATIVES:
        have = [sp.name for sp in specs if q in sp.quantities]
        if len(have) < 2:
            drop.add(q)
            notes += [f"{q} not compared: {have[0]} alone of this run's engines computes it"
                      ] if have else []
    if not drop:
        return specs, []
    return [replace(sp, quantities=tuple(q for q in sp.quantities if q not in drop))
            for sp in specs], notes


def progress_bar(states: int, disable: bool):
    """The run's progress bar on stderr: states compared, the phase in its description. Only
    on a terminal (tqdm's ``disable=None``): in a log file or a CI job its redrawn lines would
    run into the messages after them."""
    from tqdm import tqdm

    return tqdm(total=states, desc="zrp validate", unit="state", unit_scale=True,
                file=sys.stderr, disable=True if disable else None, leave=False, delay=0.5)


def check_engine_names(names, what: str = "allow_missing") -> None:
    """Every name is a registered engine (``"mujoco"``) or one in a run (``"mujoco[a.urdf]"``).

    Raises:
        ValueError: naming the unknown one and the registered engines.
    """
    if not names:
        return
    usable, broken = registry.engines()
    known = [s.name for s in usable] + list(broken)
    for name in names:
        if engine_kind(name) not in known:
            raise ValueError(f"{what}: unknown engine {name!r}; registered: {', '.join(known)}")


def _unique_names(models: list[_Model]) -> None:
    seen: dict[str, int] = {}
    for m in models:
        k = seen.get(m.name, 0)
        seen[m.name] = k + 1
        if k:
            m.name = f"{m.name}#{k + 1}"


def _command(args, states, seed, tolerance, base_link, tip_link, engines=None,
             allow_missing=()) -> str:
    """The ``zrp validate`` command line of a run started from Python (the command line
    records its own, as typed): each model file with its chain, ``PATH::BASE..TIP``."""
    from zrp.formats import CHAIN_SEPARATOR

    parts = ["zrp", "validate"]
    for a in args:
        if isinstance(a, ModelFile):
            chain = (f"{CHAIN_SEPARATOR}{a.base_link or ''}..{a.tip_link or ''}"
                     if a.base_link or a.tip_link else "")
            parts.append(f"{a.path}{chain}")
        elif isinstance(a, Arm):
            parts.append(f"<Arm {a.name}>")
        elif a is not None:
            parts.append(str(a))
    parts += ["--states", str(states), "--seed", str(seed), "--tolerance", str(tolerance)]
    if base_link:
        parts += ["--base-link", base_link]
    if tip_link:
        parts += ["--tip-link", tip_link]
    if engines:
        parts += ["--engines", ",".join(engines)]
    parts += [x for name in allow_missing for x in ("--allow-missing", name)]
    return " ".join(parts)


# -- the paper's worked example -------------------------------------------------------------

# The paper's findings on its section-3 example, checked on zrp's solution. Joint values come
# from inverse kinematics converged to round-off (1e-12 rad); the ends of a full turn then
# agree to 1e-9 rad, and q3, constant in exact arithmetic, moves by 1e-11 rad.
TURN_TOL = 1e-9  # rad
CONSTANT_TOL = 1e-9  # rad
# The trajectory starts and ends at rest: torques equal the static ones to round-off relative
# to the largest torque.
STATIC_RTOL = 1e-9


def worked_example_checks(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, tau: np.ndarray,
                          gravity_tau: np.ndarray) -> list[dict]:
    """The paper's findings on its worked example as pass/fail records.

    Args:
        q, qd, qdd, tau: the example along its path, (T, 6), rad and lbf in.
        gravity_tau: the static (gravity) torques g(q(t)), (T, 6), lbf in, from another engine.

    Returns:
        ``[{"name", "passed", "detail"}, ...]``.
    """
    out = []
    dq = q[-1] - q[0]
    others = np.delete(np.abs(dq), 3)
    turn = abs(abs(dq[3]) - 2 * np.pi)
    out.append({"name": "q4 makes one full turn, the other joints return to their start",
                "passed": bool(turn < TURN_TOL and others.max() < TURN_TOL),
                "detail": f"q4 changes by {dq[3]:.12f} rad (2 pi = {2 * np.pi:.12f}); the others "
                          f"by at most {others.max():.2g} rad (tolerance {TURN_TOL:g})"})
    spread = float(np.ptp(q[:, 2]))
    out.append({"name": "q3 stays constant",
                "passed": spread < CONSTANT_TOL,
                "detail": f"q3 = {q[0, 2]:.12f} rad, varying by {spread:.2g} rad "
                          f"(tolerance {CONSTANT_TOL:g})"})
    scale = max(np.abs(tau).max(), 1e-300)
    ends = [float(np.abs(tau[i] - gravity_tau[i]).max() / scale) for i in (0, -1)]
    rest = float(max(np.abs(qd[[0, -1]]).max(), np.abs(qdd[[0, -1]]).max()))
    out.append({"name": "torques at the start and the end are the static ones",
                "passed": max(ends) < STATIC_RTOL,
                "detail": f"at rest there (|qd|, |qdd| <= {rest:.2g}); torque minus static "
                          f"torque: {ends[0]:.2g} and {ends[1]:.2g} of the largest torque "
                          f"(tolerance {STATIC_RTOL:g})"})
    load = np.abs(gravity_tau).mean(axis=0)
    order = np.argsort(load)[::-1]
    share = float(load[[1, 2]].sum() / max(load.sum(), 1e-300))
    out.append({"name": "actuators 2 and 3 carry most of the gravity load",
                "passed": bool(set(order[:2]) == {1, 2} and share > 0.5),
                "detail": "mean |gravity torque| per joint (lbf in): "
                          + ", ".join(f"{k + 1}: {x:.3g}" for k, x in enumerate(load))
                          + f"; joints 2 and 3 carry {100 * share:.0f}%"})
    return out


def worked_example_record(built: list[_Built]) -> dict:
    """The paper's section-3 example, with every engine's torques along its path.

    Returns a dict of plain lists: ``t`` (s), ``q``, ``qd``, ``qdd`` (rad, rad/s, rad/s^2),
    ``tau`` (zrp's), ``tau_of`` (registry name -> that engine's torques, for every other engine
    computing inverse dynamics), ``labels`` (registry name -> the library's name), each torque
    (T, 6) in the paper's lbf in, as its Figure 8; ``units`` (axis labels where not SI),
    ``checks`` (the paper's findings, :func:`worked_example_checks`, gravity torques from the
    first other engine) and ``max_rel`` (each engine's largest torque difference from zrp's,
    relative to zrp's largest torque).
    """
    from zrp.example import worked_example

    w = worked_example()
    t, q, qd, qdd, tau = (np.asarray(getattr(w, k), float)
                          for k in ("t", "q", "qd", "qdd", "tau"))
    to_arm = 1.0 / w.arm.effort_scale_to_si()  # N m -> lbf in
    record = {"t": t.tolist(), "q": q.tolist(), "qd": qd.tolist(), "qdd": qdd.tolist(),
              "tau": tau.tolist(), "units": {"tau": "\u03c4 (lbf in)"}, "tau_of": {},
              "labels": {}, "max_rel": {}}
    zero = np.zeros_like(q)
    scale = max(np.abs(tau).max(), 1e-300)
    gravity = None
    others = [b for b in built if b.spec.name != "zrp"
              and "inverse_dynamics" in b.spec.quantities]
    for b in others:
        kind = b.spec.name
        try:
            other = b.engine.inverse_dynamics(q, qd, qdd) * to_arm
        except Exception:  # an engine that fails along the path: left out of the figure
            continue
        record["tau_of"][kind] = other.tolist()
        record["labels"][kind] = b.spec.library
        record["max_rel"][kind] = float(np.abs(other - tau).max() / scale)
        if gravity is None:
            gravity = b.engine.inverse_dynamics(q, zero, zero) * to_arm
    if gravity is None:  # no other engine in the run: zrp's own static torques
        from zrp.inverse_dynamics import inverse_dynamics

        gravity = inverse_dynamics(w.arm, q, zero, zero)
    record["checks"] = worked_example_checks(q, qd, qdd, tau, gravity)
    return record
