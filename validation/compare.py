"""Results of a validation run: what was compared, how closely the engines agree, how fast.

Every record is a frozen dataclass with a ``to_dict()`` that gives plain JSON types, so that a
run can be saved (``run.json``), rendered as a report and read back (``from_dict``).

Relative error
--------------
For one quantity, one engine pair and one state, with ``a`` and ``b`` the two engines' values
flattened to vectors (SI units: rad, m, s, kg, N, N m):

    rel = ||a - b||_inf / max(||a||_inf, ||b||_inf, floor)

    floor = max(FLOOR_FRACTION * max(typical, scale), ABS_FLOOR)
    typical = median over states of max(||a||_inf, ||b||_inf)

The floor keeps states where a quantity happens to be nearly zero (say, bias forces at rest
without gravity) from turning round-off into a large relative error; it scales with the model,
so an arm of watch parts and an arm of a crane are judged alike. ``scale`` is the quantity's
natural size where its own values may all be small by cancellation: for joint efforts
(``inverse_dynamics``, ``bias_forces``, and ``forward_dynamics``, which is compared as efforts,
below) the effort that gives the arm a unit acceleration (1 rad/s^2 or m/s^2): the larger of
the median over states of ``||M(q)||_inf`` and a bound of the arm's moment of inertia about its
base origin (:func:`zrp.validation.run.arm_effort_scale`; engines that compute in world coordinates,
as MuJoCo does, carry round-off of that size); otherwise 0. A pair *agrees* on a quantity when
the largest ``rel`` over all states is at most the tolerance.

Forward dynamics is the exception: its accelerations are compared through the mass matrix,

    rel = ||M (qdd_a - qdd_b)||_inf / max(||M qdd_a||_inf, ||M qdd_b||_inf, floor),

with M the two engines' mean mass matrix at the state: the relative difference of the joint
efforts that would produce the two engines' accelerations (a backward error). Accelerations
amplify round-off in a model's numbers by the condition number of M: two engines whose
equations of motion agree to 1e-15 differ by 1e-7 in qdd on an arm whose M has a condition
number of 1e8 (a URDF in millimetres read as metres has 5e9). Measured through M they agree
to round-off, while an engine that solves a different system (armature added, another mass
matrix, a wrong solve) still shows its full error. ``max_abs`` of forward dynamics is the
plain ``||qdd_a - qdd_b||_inf``.

The quantities and their vectors (per state):

- ``inverse_dynamics``: tau (n,) from (q, qd, qdd);
- ``forward_dynamics``: qdd (n,) from (q, qd, tau), compared through M (above);
- ``mass_matrix``: M(q) (n, n);
- ``bias_forces``: h(q, qd) (n,) = tau at zero acceleration (Coriolis, centrifugal, gravity);
- ``hand_pose``: tool frame orientation R (3, 3) and hand point p (3,), concatenated;
- ``hand_jacobian``: J(q) (6, n), rows: hand point velocity, then angular velocity (base axes);
- ``inverse_dynamics_derivatives``: d tau / d q and d tau / d qd (n, n) each, stacked, judged
  like efforts (per unit of q and qd: a derivative can vanish where tau does not);
- ``forward_dynamics_derivatives``: d qdd / d q, d qdd / d qd and M^-1 (n, n) each, stacked,
  compared through M like the accelerations (M d qdd / d q = -d tau / d q, M M^-1 = 1: the
  backward error), judged like efforts. The measure absorbs the solve with M, not the
  forward error of qdd itself, which d tau / d q depends on (the derivative of M(q) qdd): on a
  URDF in millimetres read as metres (cond(M) 5e9) zrp and Pinocchio differ by 1.4e-8 in it,
  and the run says they disagree. Those derivatives have about eight correct digits in any
  engine; the tolerance is not loosened to hide it, since that would hide errors of that size
  on every well-conditioned arm too.
  (Both derivative quantities: engines that list them in the registry, Pinocchio analytically,
  MuJoCo by finite differences with its own tolerance; a run compares them when at least two
  of its engines compute them, :func:`zrp.validation.run.validate`.)
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field

import numpy as np

from .coverage import EXIT_CODES, Coverage, engine_kind
from .quantities import CHAIN, TABLE

#: the compared quantities of a chain, in report order, and the state arrays each quantity
#: (a whole robot's too) is computed from (the keys of ``worst_state``): views of the one
#: table, :data:`zrp.validation.quantities.TABLE`
QUANTITIES = CHAIN
QUANTITY_INPUTS = {q.name: q.inputs for q in TABLE.values()}

# A state's magnitude counts as at least this fraction of the quantity's median magnitude over
# the run: 1e-3 lets values a thousand times smaller than typical still be judged relatively,
# while exact zeros (a vertical joint's gravity torque) cannot blow round-off up.
FLOOR_FRACTION = 1e-3
# Absolute floor in SI units, for a quantity that is zero on every state (no gravity, at rest):
# far below any physical value, far above round-off of zero (1e-300 would divide by nothing).
ABS_FLOOR = 1e-12

#: quantities judged also against the effort of a unit acceleration (module docstring)

#: version of the JSON layout written by :meth:`ValidationRun.to_dict`
SCHEMA = 2

def _floats(a) -> list:
    return np.asarray(a, dtype=float).tolist()


def _finite_or_none(x: float) -> float | None:
    """JSON has no inf/nan: they become null."""
    return float(x) if math.isfinite(x) else None


#: edges of the per-state relative errors' histogram, the same for every comparison so that the
#: report's distributions share one x-axis: five log-spaced bins per decade from 1e-24 (below
#: any round-off of a relative error) to 1e6 (a value a million times off)
ERROR_BINS = np.logspace(-24, 6, 5 * 30 + 1)


@dataclass(frozen=True)
class ErrorHistogram:
    """Counts of per-state relative errors in the bins :data:`ERROR_BINS`.

    Attributes:
        counts: states per bin, shape ``(len(ERROR_BINS) - 1,)``; an error beyond the first or
            last edge is counted in the end bin.
        zeros: states where the two engines' values are identical (no place on a log axis).
        nonfinite: states where an engine gave no value or a non-finite one.
    """

    counts: np.ndarray
    zeros: int = 0
    nonfinite: int = 0

    @classmethod
    def empty(cls) -> ErrorHistogram:
        return cls(np.zeros(len(ERROR_BINS) - 1, dtype=np.int64))

    @classmethod
    def of(cls, rel: np.ndarray) -> ErrorHistogram:
        """The histogram of relative errors ``rel`` (any shape)."""
        rel = np.asarray(rel, dtype=float).ravel()
        finite = np.isfinite(rel)
        positive = rel[finite & (rel > 0)]
        bins = np.clip(np.searchsorted(ERROR_BINS, positive, side="right") - 1,
                       0, len(ERROR_BINS) - 2)
        return cls(np.bincount(bins, minlength=len(ERROR_BINS) - 1).astype(np.int64),
                   int(np.count_nonzero(finite & (rel == 0))), int(np.count_nonzero(~finite)))

    def __add__(self, other: ErrorHistogram) -> ErrorHistogram:
        return ErrorHistogram(self.counts + other.counts, self.zeros + other.zeros,
                              self.nonfinite + other.nonfinite)

    @property
    def total(self) -> int:
        """Number of states counted."""
        return int(self.counts.sum()) + self.zeros + self.nonfinite

    def to_dict(self) -> dict:
        return {"counts": [int(x) for x in self.counts], "zeros": int(self.zeros),
                "nonfinite": int(self.nonfinite)}

    @classmethod
    def from_dict(cls, d: dict) -> ErrorHistogram:
        return cls(np.asarray(d["counts"], dtype=np.int64), int(d["zeros"]), int(d["nonfinite"]))


@dataclass(frozen=True)
class QuantityComparison:
    """How closely two engines agree on one quantity for one model, over all states.

    Attributes:
        quantity: one of :data:`QUANTITIES`.
        engine_a, engine_b: engine names, e.g. ``"zrp[ur5.urdf]"``, ``"pinocchio[ur5.urdf]"``.
        model: the model's name (:attr:`ModelInfo.name`); for engines of two models (several
            descriptions of one arm), ``"<model a> vs <model b>"``.
        tolerance: the relative tolerance the pair was held to.
        max_abs: largest ``||a - b||_inf`` over the states, SI units.
        max_rel: largest relative error over the states (see the module docstring).
        passed: ``max_rel <= tolerance`` (and every value finite).
        histogram: the distribution of the per-state relative errors (:class:`ErrorHistogram`).
        worst_index: index of the state with the largest relative error.
        worst_state: that state's inputs, SI: keys from :data:`QUANTITY_INPUTS`
            (``q``, ``qd``, ``qdd`` or ``tau``), each a list of n floats.
        seed: seed of the state set, so that
            ``zrp.validation.states.state_at(arm, states, seed, worst_index)`` reproduces the state.
        floor: the floor of the relative error's denominator used (SI units of the quantity).
        worst_values: both engines' values at the worst state (engine name -> flattened list).
        states: number of states compared.
    """

    quantity: str
    engine_a: str
    engine_b: str
    model: str
    tolerance: float
    max_abs: float
    max_rel: float
    passed: bool
    histogram: ErrorHistogram
    worst_index: int
    worst_state: dict[str, list[float]]
    seed: int
    floor: float = 0.0
    worst_values: dict[str, list[float]] = field(default_factory=dict)
    states: int = 0

    @property
    def pair(self) -> str:
        """``"engine_a vs engine_b"``."""
        return f"{self.engine_a} vs {self.engine_b}"

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["histogram"] = self.histogram.to_dict()
        d["max_abs"] = _finite_or_none(self.max_abs)
        d["max_rel"] = _finite_or_none(self.max_rel)
        d["passed"] = bool(self.passed)
        d["worst_index"] = int(self.worst_index)
        d["seed"] = int(self.seed)
        d["states"] = int(self.states)
        d["tolerance"] = float(self.tolerance)
        d["floor"] = float(self.floor)
        d["worst_state"] = {k: _floats(v) for k, v in self.worst_state.items()}
        # an engine's NaN at the worst state is kept as null (JSON has no NaN)
        d["worst_values"] = {k: [_finite_or_none(x) for x in _floats(v)]
                             for k, v in self.worst_values.items()}
        return d

    @classmethod
    def from_dict(cls, d: dict) -> QuantityComparison:
        d = dict(d)
        d["worst_values"] = {k: [math.nan if x is None else x for x in v]
                             for k, v in d.get("worst_values", {}).items()}
        d["histogram"] = ErrorHistogram.from_dict(d["histogram"])
        for k in ("max_abs", "max_rel"):
            d[k] = math.inf if d[k] is None else d[k]
        return cls(**d)


@dataclass(frozen=True)
class ModelInfo:
    """One model (arm description) that was validated.

    Attributes:
        name: short unique name used in engine names, e.g. ``"ur5_robot.urdf"``, ``"puma-type"``.
        source: where it came from (file path, ``"example-robot-data: ur5"``, ``"built-in"``).
        kind: ``"zrp"``, ``"urdf"``, ``"mjcf"`` or ``"builtin"``.
        n: number of joints.
        joint_types: e.g. ``"RRRRRR"``.
        notes: how each engine got the model (converters, locked joints, restored inertias, ...).
        warnings: model-check findings (:mod:`zrp.validation.checks`), one line each.
        nq, nv: sizes of q and of v (a chain's: n, n; None in a run recorded without them).
        floating_base: whether the base floats (a whole robot's free joint).
        joints: the joint names, in the order of q and v (after a floating base's).
        whole: a whole robot (the file without a chain), not a chain.
    """

    name: str
    source: str
    kind: str
    n: int
    joint_types: str
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    nq: int | None = None
    nv: int | None = None
    floating_base: bool = False
    joints: list[str] = field(default_factory=list)
    whole: bool = False

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> ModelInfo:
        return cls(**d)


@dataclass(frozen=True)
class EngineInfo:
    """An engine instance of a run.

    Attributes:
        name: unique in the run, e.g. ``"mujoco[a.xml]"``.
        version: the library's version.
        model: the model's name.
        kind: the registry name of its engine (:mod:`zrp.validation.registry`), e.g. ``"mujoco"``.
        library: the library's name as it spells it, e.g. ``"MuJoCo"``.
        reader: how the engine got the model (its own parser on the file, or a converter).
        quantities: the quantities it computed values of, in report order.
        tolerances: quantity -> the least relative tolerance its comparisons are held to, where
            the engine's arithmetic warrants more than the run's (``tolerance_note`` says why).
        tolerance_note: why, or empty.
    """

    name: str
    version: str
    model: str
    kind: str = ""
    library: str = ""
    reader: str = ""
    quantities: list[str] = field(default_factory=list)
    tolerances: dict[str, float] = field(default_factory=dict)
    tolerance_note: str = ""

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> EngineInfo:
        d = dict(d)
        d.setdefault("kind", engine_kind(d["name"]))  # run.json written before the registry
        return cls(**d)


@dataclass(frozen=True)
class Throughput:
    """Time per state of one engine computing one quantity, measured in the run itself.

    ``us_per_state`` is wall time of the whole batch call divided by ``states`` (zrp is batched;
    Pinocchio and MuJoCo are called once per state from Python, so their figure includes that
    loop's overhead of about a microsecond).
    """

    engine: str
    quantity: str
    model: str
    us_per_state: float
    states: int

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> Throughput:
        return cls(**d)


@dataclass(frozen=True)
class RoundTrip:
    """A converter round trip (e.g. ``"ZRP -> URDF -> ZRP"``) and how exactly it came back.

    ``max_error`` is the largest difference of any numeric field relative to that field's
    largest entry; ``detail`` says what was compared or what went wrong.
    """

    name: str
    passed: bool
    max_error: float
    detail: str

    def to_dict(self) -> dict:
        d = asdict(self)
        d["max_error"] = _finite_or_none(self.max_error)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> RoundTrip:
        d = dict(d)
        d["max_error"] = math.inf if d["max_error"] is None else d["max_error"]
        return cls(**d)


@dataclass(frozen=True)
class ValidationRun:
    """Everything one ``zrp validate`` run found; what the report renders.

    Attributes:
        command: the command line that reproduces the run.
        seed, states, tolerance: the run's settings.
        models, engines: what was compared.
        comparisons: one per quantity, engine pair and model.
        throughput: one per engine and quantity.
        round_trips: converter round trips of the ZRP models.
        worked_example: for the paper's arm, the section-3 example (see
            :func:`zrp.validation.run.worked_example_record`), else None.
        started: ISO 8601 time the run started.
        duration_s: wall time of the run.
        requested: the registry names of the engines asked for (:mod:`zrp.validation.registry`),
            whether or not each could read every model; which of them computed what is in
            ``engines`` (each one's ``kind`` and ``quantities``).
        unavailable: registered engines that could not be used here (name -> why, e.g. not
            installed), for a run that asked for every engine.
        coverage: which engines were compared on which quantity, and the gaps
            (:mod:`zrp.validation.coverage`); empty for a run recorded without it.
        causes: why engines disagree, one line each beginning ``cause: ``
            (:mod:`zrp.validation.causes`); empty when they agree.
    """

    command: str
    seed: int
    states: int
    tolerance: float
    models: list[ModelInfo]
    engines: list[EngineInfo]
    comparisons: list[QuantityComparison]
    throughput: list[Throughput]
    round_trips: list[RoundTrip]
    worked_example: dict | None
    started: str
    duration_s: float
    requested: list[str] = field(default_factory=list)
    unavailable: dict[str, str] = field(default_factory=dict)
    coverage: Coverage = field(default_factory=Coverage)

    causes: list[str] = field(default_factory=list)

    @property
    def failures(self) -> list[QuantityComparison]:
        """The comparisons whose engines disagree beyond the tolerance."""
        return [c for c in self.comparisons if not c.passed]

    @property
    def incomplete(self) -> list[str]:
        """Why the run is incomplete, one line each (:meth:`Coverage.problems`); empty when every
        requested engine was compared on every quantity it computes, at least two on each."""
        return self.coverage.problems(self.comparisons)

    @property
    def verdict(self) -> str:
        """``"disagree"`` when a comparison or a round trip failed, else ``"incomplete"`` when
        the coverage has a gap (:attr:`incomplete`), else ``"agree"``. The one verdict that the
        terminal, the report and the JSON all state."""
        if self.failures or not all(r.passed for r in self.round_trips):
            return "disagree"
        return "incomplete" if self.incomplete else "agree"

    @property
    def exit_code(self) -> int:
        """0 agree, 1 disagree, 3 incomplete."""
        return EXIT_CODES[self.verdict]

    def tolerance_text(self) -> str:
        """The run's tolerance, and the looser ones some engine pairs were held to (an engine's
        registry tolerance class, e.g. PyBullet's single precision), in words:
        ``"1e-09; pairs with pybullet: 1e-08, 1e-06 on hand_pose"``."""
        looser = [c for c in self.comparisons if c.tolerance > self.tolerance]
        parts = [f"{self.tolerance:g}"]
        while looser:  # name the engine behind the most looser pairs first, then the rest
            kinds = [{engine_kind(c.engine_a), engine_kind(c.engine_b)} for c in looser]
            who = max(sorted(set().union(*kinds)), key=lambda k: sum(k in s for s in kinds))
            mine = [c for c, s in zip(looser, kinds, strict=True) if who in s]
            looser = [c for c, s in zip(looser, kinds, strict=True) if who not in s]
            tols: dict[str, float] = {}
            for c in mine:
                tols[c.quantity] = max(tols.get(c.quantity, 0.0), c.tolerance)
            values = list(tols.values())
            usual = max(sorted(set(values)), key=values.count)
            on = [q for q, t in tols.items() if t == usual]
            rest = [f"{t:g} on {q}" for q, t in tols.items() if t != usual]
            theirs = {c.quantity for c in self.comparisons
                      if who in (engine_kind(c.engine_a), engine_kind(c.engine_b))}
            head = f"{usual:g}" if set(tols) == theirs else f"{usual:g} on {', '.join(on)}"
            parts.append(f"pairs with {who}: " + ", ".join([head, *rest]))
        return "; ".join(parts)

    @property
    def passed(self) -> bool:
        """The verdict is "agree": every requested engine was compared on every quantity, every
        pair agrees, and every round trip came back."""
        return self.verdict == "agree"

    def to_dict(self) -> dict:
        return {
            "schema": SCHEMA,
            "command": self.command,
            "seed": int(self.seed),
            "states": int(self.states),
            "tolerance": float(self.tolerance),
            "passed": self.passed,
            "verdict": self.verdict,
            "incomplete": self.incomplete,
            "coverage": self.coverage.to_dict(),
            "models": [m.to_dict() for m in self.models],
            "engines": [e.to_dict() for e in self.engines],
            "comparisons": [c.to_dict() for c in self.comparisons],
            "throughput": [t.to_dict() for t in self.throughput],
            "round_trips": [r.to_dict() for r in self.round_trips],
            "worked_example": _jsonable(self.worked_example),
            "started": self.started,
            "duration_s": float(self.duration_s),
            "requested": list(self.requested),
            "unavailable": dict(self.unavailable),
            "causes": list(self.causes),
        }

    def to_json(self, indent: int | None = None) -> str:
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    @classmethod
    def from_dict(cls, d: dict) -> ValidationRun:
        return cls(
            command=d["command"],
            seed=d["seed"],
            states=d["states"],
            tolerance=d["tolerance"],
            models=[ModelInfo.from_dict(m) for m in d["models"]],
            engines=[EngineInfo.from_dict(e) for e in d["engines"]],
            comparisons=[QuantityComparison.from_dict(c) for c in d["comparisons"]],
            throughput=[Throughput.from_dict(t) for t in d["throughput"]],
            round_trips=[RoundTrip.from_dict(r) for r in d["round_trips"]],
            worked_example=d["worked_example"],
            started=d["started"],
            duration_s=d["duration_s"],
            requested=list(d.get("requested", [])),
            unavailable=dict(d.get("unavailable", {})),
            coverage=Coverage.from_dict(d.get("coverage")),
            causes=list(d.get("causes", [])),
        )

    @classmethod
    def from_json(cls, text: str) -> ValidationRun:
        return cls.from_dict(json.loads(text))


def _jsonable(x):
    """Plain JSON types from nested dicts/lists/tuples of numpy arrays and scalars."""
    if x is None or isinstance(x, (str, bool)):
        return x
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return _finite_or_none(float(x))
    raise TypeError(f"not JSON-able: {type(x).__name__}")


# -- computing a comparison ---------------------------------------------------------------------


def _error_parts(a, b, weight=None):
    """Per-state ``(diff, size, err, finite)`` of two engines' values (module docstring):
    the numerator and the larger value of the relative error, the plain absolute error, and
    where everything is finite."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"cannot compare values of shapes {a.shape} and {b.shape}")
    N = a.shape[0]
    a = a.reshape(N, -1)
    b = b.reshape(N, -1)
    finite = np.all(np.isfinite(a), axis=1) & np.all(np.isfinite(b), axis=1)
    with np.errstate(invalid="ignore", over="ignore"):
        err = np.where(finite, np.max(np.abs(a - b), axis=1, initial=0.0), np.inf)
        if weight is not None:
            weight = np.asarray(weight, dtype=float)
            finite &= np.all(np.isfinite(weight.reshape(N, -1)), axis=1)
            a, b = (_weigh(weight, np.where(finite[:, None], x, 0.0)) for x in (a, b))
        diff = np.max(np.abs(a - b), axis=1, initial=0.0)
        size = np.maximum(np.max(np.abs(a), axis=1, initial=0.0),
                          np.max(np.abs(b), axis=1, initial=0.0))
    return diff, size, err, finite


def _floor(size: np.ndarray, finite: np.ndarray, scale: float) -> float:
    typical = float(np.median(size[finite])) if finite.any() else 0.0
    return max(FLOOR_FRACTION * max(typical, float(scale)), ABS_FLOOR)


def relative_errors(a: np.ndarray, b: np.ndarray, scale: float = 0.0,
                    weight: np.ndarray | None = None, floor: float | None = None
                    ) -> tuple[np.ndarray, np.ndarray, float]:
    """Per-state relative and absolute errors of two engines' values (see module docstring).

    Args:
        a, b: values of shape (N, ...) (each state's trailing axes are flattened).
        scale: the quantity's natural size, SI (module docstring); 0 for none.
        weight: (N, m, m) matrices the flattened values are multiplied by before the relative
            error is taken (forward dynamics: the mass matrix; values that are stacked (m, m)
            matrices have each column multiplied); the absolute error is of the values
            themselves.
        floor: the denominator's floor, when already fixed (a run's first chunk of states
            fixes it for the others); None: from these states and ``scale``.

    Returns:
        (rel (N,), abs (N,), floor). A state where either value is not finite gets
        ``rel = abs = inf``.
    """
    diff, size, err, finite = _error_parts(a, b, weight)
    if floor is None:
        floor = _floor(size, finite, scale)
    rel = np.where(finite, diff / np.maximum(np.where(finite, size, 1.0), floor), np.inf)
    return rel, np.where(finite, err, np.inf), floor


def _weigh(weight: np.ndarray, x: np.ndarray) -> np.ndarray:
    """W x per state; for values that are stacked (m, m) matrices (the forward-dynamics
    derivatives), W (N, m, m) multiplies each of their columns."""
    N, m = x.shape[0], weight.shape[-1]
    if x.shape[1] == m:
        return np.einsum("nij,nj->ni", weight, x)
    return np.einsum("nil,nklj->nkij", weight, x.reshape(N, -1, m, m)).reshape(N, -1)


def unit_acceleration_effort(mass_matrices: list[np.ndarray]) -> float:
    """The effort that gives the arm a unit acceleration: median over states of the largest
    ``||M(q)||_inf`` (max entry) of the given engines' mass matrices (N, n, n), SI."""
    sizes = [np.abs(M).reshape(len(M), -1).max(axis=1) for M in mass_matrices if M is not None]
    if not sizes:
        return 0.0
    size = np.max(sizes, axis=0)
    size = size[np.isfinite(size)]
    return float(np.median(size)) if size.size else 0.0


class Accumulator:
    """One :class:`QuantityComparison` built chunk by chunk of states, in memory that does not
    grow with the number of states: the histogram, the maxima and the worst state with its
    inputs and both engines' values.

    The floor of the relative error (module docstring) is fixed by the first chunk added (a
    run's first chunk is :data:`zrp.validation.states.CHUNK` states: a median over them is
    stable), so that every state of the run is judged by the same measure.

    Args:
        quantity: one of :data:`QUANTITIES`.
        engine_a, engine_b, model: names for the record.
        tolerance: relative tolerance.
        seed: the state set's seed.
    """

    def __init__(self, quantity: str, engine_a: str, engine_b: str, *, model: str,
                 tolerance: float, seed: int):
        if quantity not in QUANTITY_INPUTS:
            raise ValueError(f"unknown quantity {quantity!r}; valid: {list(TABLE)}")
        self.quantity, self.engine_a, self.engine_b = quantity, engine_a, engine_b
        self.model, self.tolerance, self.seed = model, float(tolerance), int(seed)
        self.floor: float | None = None
        self.histogram = ErrorHistogram.empty()
        self.max_abs, self.max_rel = 0.0, -1.0
        self.states = 0
        self.worst_index = 0
        self.worst_state: dict[str, list[float]] = {}
        self.worst_values: dict[str, list[float]] = {}

    def add(self, start: int, a: np.ndarray | None, b: np.ndarray | None,
            states: dict[str, np.ndarray], *, scale: float = 0.0,
            weight: np.ndarray | None = None) -> np.ndarray:
        """Add the states ``start, start + 1, ...`` of a chunk.

        Args:
            start: index of the chunk's first state in the run.
            a, b: the engines' values on the chunk, (N, ...), SI; None: that engine produced
                nothing on the chunk (every state counts as not finite).
            states: the chunk's state arrays (``q``, ``qd``, ``qdd``, ``tau``), each (N, n);
                the quantity's inputs (:data:`QUANTITY_INPUTS`) go into ``worst_state``.
            scale: the quantity's natural size (module docstring), SI; used by the first chunk.
            weight: for forward dynamics, the chunk's mass matrices (module docstring).

        Returns:
            The chunk's per-state relative errors (N,).
        """
        N = len(states["q"])
        if a is None or b is None:
            rel = err = np.full(N, np.inf)
        else:
            rel, err, self.floor = relative_errors(a, b, scale, weight, self.floor)
        self.histogram = self.histogram + ErrorHistogram.of(rel)
        self.max_abs = max(self.max_abs, float(err.max(initial=0.0)))
        k = int(np.argmax(rel)) if N else 0
        if N and rel[k] > self.max_rel:
            self.max_rel = float(rel[k])
            self.worst_index = start + k
            self.worst_state = {q: _floats(states[q][k]) for q in QUANTITY_INPUTS[self.quantity]}
            self.worst_values = {} if a is None or b is None else {
                self.engine_a: _floats(np.asarray(a, float).reshape(N, -1)[k]),
                self.engine_b: _floats(np.asarray(b, float).reshape(N, -1)[k]),
            }
        self.states += N
        return rel

    def merge(self, later: Accumulator) -> None:
        """Add what ``later`` (the same comparison, its floor fixed, on the chunks after this
        one's, evaluated elsewhere) accumulated: the result is that of adding its chunks here,
        so a run merging its chunks in order gives what a single process gives, bit for bit
        (on a tie the earlier state stays the worst, as :meth:`add` keeps it)."""
        self.histogram = self.histogram + later.histogram
        self.max_abs = max(self.max_abs, later.max_abs)
        if later.states and later.max_rel > self.max_rel:
            self.max_rel, self.worst_index = later.max_rel, later.worst_index
            self.worst_state, self.worst_values = later.worst_state, later.worst_values
        if self.floor is None:
            self.floor = later.floor
        self.states += later.states

    def result(self) -> QuantityComparison:
        """The comparison over every state added."""
        max_rel = max(self.max_rel, 0.0)
        return QuantityComparison(
            quantity=self.quantity, engine_a=self.engine_a, engine_b=self.engine_b,
            model=self.model, tolerance=self.tolerance, max_abs=self.max_abs, max_rel=max_rel,
            passed=bool(max_rel <= self.tolerance), histogram=self.histogram,
            worst_index=self.worst_index, worst_state=self.worst_state, seed=self.seed,
            floor=float(self.floor or 0.0), worst_values=self.worst_values, states=self.states)


def compare_values(
    quantity: str,
    a: np.ndarray,
    b: np.ndarray,
    *,
    engine_a: str,
    engine_b: str,
    model: str,
    tolerance: float,
    states: dict[str, np.ndarray],
    seed: int,
    scale: float = 0.0,
    weight: np.ndarray | None = None,
) -> QuantityComparison:
    """Compare two engines' values of ``quantity`` on the same states, all at once (a run
    compares chunk by chunk with an :class:`Accumulator`).

    Args:
        quantity: one of :data:`QUANTITIES`.
        a, b: the engines' values, shape (N, ...), SI.
        engine_a, engine_b, model: names for the record.
        tolerance: relative tolerance.
        states: the state arrays (``q``, ``qd``, ``qdd``, ``tau``), each (N, n), SI; the ones the
            quantity uses (:data:`QUANTITY_INPUTS`) go into ``worst_state``.
        seed: the state set's seed.
        scale: the quantity's natural size (see the module docstring), SI.
        weight: for forward dynamics, the mass matrices (N, n, n) the accelerations are
            compared through (see the module docstring).
    """
    acc = Accumulator(quantity, engine_a, engine_b, model=model, tolerance=tolerance, seed=seed)
    acc.add(0, a, b, states, scale=scale, weight=weight)
    return acc.result()


