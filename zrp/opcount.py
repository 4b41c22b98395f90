"""Operation counts of zrp's dynamics, counted on the real code path (paper section 3, 4).

The paper measures its formulation by the arithmetic it needs per state: multiplications m,
additions a and trigonometric evaluations t, e.g. r(136m + 118a + 2t) + p(139m + 118a + 2t)
for the inverse dynamics of an arm with r revolute and p prismatic joints, and
2468m + 1879a + 12t for the direct dynamics of a 6R arm before integration.

zrp's numbers are not a hand-written tally. Its hot paths are numba kernels written as
scalar arithmetic (:mod:`zrp._jit`); this module runs the *uncompiled Python source* of those
kernels (``dispatcher.py_func``) on :class:`Counted` numbers that count every operation done
on them, and returns the numeric result as well, so a test can check that the counted run
computed the right answer. Functions are rebuilt (``types.FunctionType``) with globals in
which

* every numba dispatcher a kernel calls is replaced by its own rebuilt, counting source,
* ``math`` and ``numpy`` (and functions imported from them) are replaced by counting shims:
  ``math.sin`` counts a trigonometric evaluation, ``np.empty``/``np.zeros`` make arrays of
  counted numbers, and ``numba.prange`` becomes ``range``;

and a public function such as :func:`zrp.inverse_dynamics` is rebuilt so that each kernel it
calls receives counted copies of its float arguments (written back afterwards, as the
compiled kernel would have written them). The count per state is the difference between a
run on two copies of a state and a run on one, so work done once per call (model constants,
allocation) is not charged to the states.

Conventions (the usual ones of operation counts such as the paper's): a subtraction counts as
an addition; a division is reported separately and included in ``m`` as the paper's
convention for m does; a negation (unary minus) is free: it is reported as ``neg`` but in
neither m nor a; ``abs`` and comparisons are free; ``sqrt`` is reported separately. Integer
index arithmetic is not counted (it is not floating point). Multiplying by a constant such
as 2 counts as a multiplication.

Kernels are countable when they call other kernels and math/numpy by global name (as
``cross(...)`` or ``math.sin(...)``), never turn a value into a plain ``float(...)``, and do
their floating-point work with Python operators.
"""

from __future__ import annotations

import builtins
import math
import types
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

# ------------------------------------------------------------------------------------------
# Counted numbers
# ------------------------------------------------------------------------------------------


class _Tally:
    """Running totals of one counting run."""

    __slots__ = ("mul", "add", "div", "neg", "trig", "sqrt", "other")

    def __init__(self):
        self.mul = self.add = self.div = self.neg = self.trig = self.sqrt = self.other = 0


_TALLY = _Tally()


def _v(x):
    return x.v if isinstance(x, Counted) else x


class Counted:
    """A float that counts the operations done on it (into the current tally).

    Every arithmetic operator returns a new :class:`Counted`, so whole computations are counted
    as long as one operand is counted. ``float(x)`` gives the value.
    """

    __slots__ = ("v",)

    def __init__(self, v):
        self.v = float(v)

    def __repr__(self) -> str:
        return f"Counted({self.v!r})"

    def __float__(self) -> float:
        return self.v

    def __bool__(self) -> bool:
        return self.v != 0.0

    def __add__(self, o):
        _TALLY.add += 1
        return Counted(self.v + _v(o))

    def __radd__(self, o):
        _TALLY.add += 1
        return Counted(_v(o) + self.v)

    def __sub__(self, o):
        _TALLY.add += 1
        return Counted(self.v - _v(o))

    def __rsub__(self, o):
        _TALLY.add += 1
        return Counted(_v(o) - self.v)

    def __mul__(self, o):
        _TALLY.mul += 1
        return Counted(self.v * _v(o))

    def __rmul__(self, o):
        _TALLY.mul += 1
        return Counted(_v(o) * self.v)

    def __truediv__(self, o):
        _TALLY.div += 1
        return Counted(self.v / _v(o))

    def __rtruediv__(self, o):
        _TALLY.div += 1
        return Counted(_v(o) / self.v)

    def __pow__(self, o):
        e = _v(o)
        if e == 0.5:
            _TALLY.sqrt += 1
        elif float(e).is_integer() and e >= 1:
            _TALLY.mul += int(e) - 1
        else:
            _TALLY.other += 1
        return Counted(self.v ** e)

    def __neg__(self):
        _TALLY.neg += 1
        return Counted(-self.v)

    def __pos__(self):
        return self

    def __abs__(self):
        return Counted(abs(self.v))

    def __lt__(self, o):
        return self.v < _v(o)

    def __le__(self, o):
        return self.v <= _v(o)

    def __gt__(self, o):
        return self.v > _v(o)

    def __ge__(self, o):
        return self.v >= _v(o)

    def __eq__(self, o):
        return self.v == _v(o)

    def __ne__(self, o):
        return self.v != _v(o)

    __hash__ = None


def _counted_unary(fn: Callable, field: str) -> Callable:
    def wrapped(x, *rest):
        setattr(_TALLY, field, getattr(_TALLY, field) + 1)
        return Counted(fn(_v(x), *(_v(r) for r in rest)))

    wrapped.__name__ = getattr(fn, "__name__", "counted")
    return wrapped


_TRIG = ("sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh")
_OTHER = ("exp", "log", "log10", "expm1", "log1p", "hypot")


class _MathShim(types.SimpleNamespace):
    """``math`` with counting trigonometric and other functions."""

    def __getattr__(self, name):
        return getattr(math, name)


_MATH = _MathShim(
    **{f: _counted_unary(getattr(math, f), "trig") for f in _TRIG},
    **{f: _counted_unary(getattr(math, f), "other") for f in _OTHER},
    sqrt=_counted_unary(math.sqrt, "sqrt"),
    fabs=lambda x: abs(x),
)


def _filled(shape, value: float) -> np.ndarray:
    out = np.empty(shape, dtype=object)
    out.fill(Counted(value))
    return out


def _is_float_dtype(dtype) -> bool:
    return dtype is None or dtype is float or np.dtype(dtype) == np.float64


class _NumpyShim(types.SimpleNamespace):
    """``numpy`` whose float arrays hold counted numbers; other names are numpy's own."""

    def __getattr__(self, name):
        return getattr(np, name)


def _np_alloc(value: float, real: Callable) -> Callable:
    def alloc(shape, dtype=None):
        return _filled(shape, value) if _is_float_dtype(dtype) else real(shape, dtype=dtype)

    return alloc


def _np_alloc_like(value: float) -> Callable:
    def alloc_like(a, dtype=None):
        return _filled(np.shape(a), value)

    return alloc_like


_NUMPY = _NumpyShim(
    empty=_np_alloc(math.nan, np.empty),
    zeros=_np_alloc(0.0, np.zeros),
    ones=_np_alloc(1.0, np.ones),
    empty_like=_np_alloc_like(math.nan),
    zeros_like=_np_alloc_like(0.0),
    sin=_counted_unary(math.sin, "trig"),
    cos=_counted_unary(math.cos, "trig"),
    tan=_counted_unary(math.tan, "trig"),
    arctan2=_counted_unary(math.atan2, "trig"),
    sqrt=_counted_unary(math.sqrt, "sqrt"),
)

#: math/numpy callables that a kernel may have imported by name -> counting replacements
_FUNCTION_SHIMS = {id(getattr(math, f)): getattr(_MATH, f) for f in (*_TRIG, *_OTHER, "sqrt")}
_FUNCTION_SHIMS.update({id(getattr(np, f)): getattr(_NUMPY, f)
                        for f in ("empty", "zeros", "ones", "empty_like", "zeros_like", "sqrt",
                                  "sin", "cos", "tan", "arctan2")})


# ------------------------------------------------------------------------------------------
# Rebuilding functions so that they count
# ------------------------------------------------------------------------------------------


def _is_dispatcher(value) -> bool:
    """A numba-compiled function with its Python source (``py_func``)."""
    return hasattr(value, "py_func") and type(value).__module__.startswith("numba")


def _global_names(code: types.CodeType) -> set[str]:
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _global_names(const)
    return names


def _rebuild(fn: types.FunctionType, replace: Callable[[Any], Any], memo: dict,
             key) -> types.FunctionType:
    """``fn`` with a copy of its globals, each referenced global passed through ``replace``.

    The new function is entered in ``memo[key]`` before its globals are replaced, so that
    (mutually) recursive functions find it.
    """
    g = dict(fn.__globals__)
    new = types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)
    new.__kwdefaults__ = fn.__kwdefaults__
    memo[key] = new
    for name in _global_names(fn.__code__):
        if name in g:
            g[name] = replace(g[name])
    return new


class _Rebuilder:
    """Counting versions of kernels (run on counted numbers) and of the Python around them."""

    def __init__(self):
        self._kernels: dict[int, types.FunctionType] = {}
        self._callers: dict[int, Any] = {}

    # kernels: their py_func, calling other kernels' counting py_func
    def kernel(self, dispatcher) -> types.FunctionType:
        key = id(dispatcher)
        if key not in self._kernels:
            _rebuild(dispatcher.py_func, self._in_kernel, self._kernels, key)
        return self._kernels[key]

    def _in_kernel(self, value):
        if value is math:
            return _MATH
        if value is np:
            return _NUMPY
        if _is_dispatcher(value):
            return self.kernel(value)
        if getattr(value, "__name__", None) == "prange" and \
                getattr(value, "__module__", "").startswith("numba"):
            return builtins.range
        return _FUNCTION_SHIMS.get(id(value), value)

    # Python code that calls kernels: kernels get counted arguments through a proxy
    def caller(self, fn):
        if _is_dispatcher(fn):
            return _KernelProxy(self.kernel(fn))
        if not isinstance(fn, types.FunctionType):
            return fn
        key = id(fn)
        if key not in self._callers:
            if self._calls_kernels(fn, set()):
                _rebuild(fn, self._around_kernel, self._callers, key)
            else:
                self._callers[key] = fn
        return self._callers[key]

    def _around_kernel(self, value):
        if _is_dispatcher(value):
            return _KernelProxy(self.kernel(value))
        if isinstance(value, types.FunctionType):
            return self.caller(value)
        return value

    def _calls_kernels(self, fn: types.FunctionType, seen: set[int]) -> bool:
        if id(fn) in seen:
            return False
        seen.add(id(fn))
        g = fn.__globals__
        for name in _global_names(fn.__code__):
            value = g.get(name)
            if _is_dispatcher(value):
                return True
            if isinstance(value, types.FunctionType) and self._calls_kernels(value, seen):
                return True
        return False


def _to_counted(value, memo: dict[int, Any]):
    if isinstance(value, np.ndarray):
        if value.dtype != np.float64:
            return value
        if id(value) not in memo:  # the same array passed twice stays one array
            out = np.empty(value.shape, dtype=object)
            out.flat[:] = [Counted(x) for x in value.flat]
            memo[id(value)] = out
        return memo[id(value)]
    if isinstance(value, (float, np.floating)):
        return Counted(value)
    if isinstance(value, tuple):
        return tuple(_to_counted(v, memo) for v in value)
    return value


def _to_float(value):
    if isinstance(value, Counted):
        return value.v
    if isinstance(value, np.ndarray) and value.dtype == object:
        return np.array([_v(x) for x in value.flat], dtype=float).reshape(value.shape)
    if isinstance(value, tuple):
        return tuple(_to_float(v) for v in value)
    return value


class _KernelProxy:
    """Stands in for a compiled kernel: counted copies in, results written back out."""

    def __init__(self, counting_fn: types.FunctionType):
        self.fn = counting_fn

    def __call__(self, *args, **kwargs):
        memo: dict[int, Any] = {}
        cargs = [_to_counted(a, memo) for a in args]
        ckw = {k: _to_counted(v, memo) for k, v in kwargs.items()}
        result = self.fn(*cargs, **ckw)
        for a in (*args, *kwargs.values()):
            if isinstance(a, np.ndarray) and id(a) in memo and a.flags.writeable:
                a[...] = _to_float(memo[id(a)])
        return _to_float(result)


# ------------------------------------------------------------------------------------------
# Public API
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class OpCount:
    """Floating-point operations of one state (or one call, for :func:`count_call`).

    Attributes:
        mul, add, div, trig, sqrt, neg, other: counts by kind (see the module docstring).
        result: what the counted run returned (for :func:`count_operations`: on one state).
    """

    mul: int
    add: int
    trig: int
    div: int = 0
    sqrt: int = 0
    neg: int = 0
    other: int = 0
    result: Any = field(default=None, compare=False, repr=False)

    @property
    def m(self) -> int:
        """Multiplications in the paper's sense (divisions included)."""
        return self.mul + self.div

    @property
    def a(self) -> int:
        """Additions and subtractions."""
        return self.add

    @property
    def t(self) -> int:
        """Trigonometric evaluations."""
        return self.trig

    def __sub__(self, other: OpCount) -> OpCount:
        return OpCount(*(getattr(self, f) - getattr(other, f) for f in _FIELDS))

    def __str__(self) -> str:
        text = f"{self.m}m + {self.a}a + {self.t}t"
        extra = [f"{getattr(self, f)} {f}" for f in ("sqrt", "neg", "other") if getattr(self, f)]
        return text + (f" ({', '.join(extra)})" if extra else "")


_FIELDS = ("mul", "add", "trig", "div", "sqrt", "neg", "other")


def count_call(func: Callable, *args, **kwargs) -> OpCount:
    """Count the floating-point operations of one call ``func(*args, **kwargs)``.

    ``func`` is a numba kernel (its Python source runs on counted numbers) or a Python function
    that calls kernels (each kernel it reaches runs counted; its own numpy work on plain floats
    is not counted). Returns the counts with ``result`` set to the call's return value.
    """
    global _TALLY
    counting = _Rebuilder().caller(func)
    saved, _TALLY = _TALLY, _Tally()
    try:
        result = counting(*args, **kwargs)
        tally = _TALLY
    finally:
        _TALLY = saved
    return OpCount(*(getattr(tally, f) for f in _FIELDS), result=result)


def paper_inverse_dynamics(arm) -> OpCount:
    """The paper's count for this arm: r(136m + 118a + 2t) + p(139m + 118a + 2t)."""
    p = int(np.count_nonzero(arm.prismatic))
    r = arm.n - p
    return OpCount(mul=136 * r + 139 * p, add=118 * (r + p), trig=2 * (r + p))


#: the paper's direct dynamics (H, C + g, solution before integration) for a 6R arm
PAPER_DIRECT_DYNAMICS_6R = OpCount(mul=2468, add=1879, trig=12)


def _resolve(func) -> Callable:
    if callable(func):
        return func
    import zrp
    from zrp._jit import KERNELS

    if func in KERNELS:
        return KERNELS[func]
    if func in zrp.__all__ and callable(getattr(zrp, func)):
        return getattr(zrp, func)
    raise ValueError(f"unknown function {func!r}; expected a public zrp function or a "
                     f"registered kernel {sorted(KERNELS)}")


def count_operations(func, arm, *, state: dict | None = None, seed: int = 0,
                     **kwargs) -> OpCount:
    """Operations per state of a zrp dynamics function on ``arm``, counted on its code path.

    The function is called as ``func(arm, q, qd, ..., **kwargs)``: its parameters named ``q``,
    ``qd``, ``qdd`` and ``tau`` are filled with one state (random from ``seed``, or taken from
    ``state``), once as a batch of one and once as a batch of two copies; the count per state
    is the difference, so per-call work is not included.

    Args:
        func: a public name (``"inverse_dynamics"``, ``"mass_matrix_and_bias"``, ...), a
            registered kernel's name (see :data:`zrp._jit.KERNELS`) or a callable.
        arm: the arm.
        state: ``{"q": (n,), "qd": (n,), ...}`` to use instead of a random state.
        seed: seed of the random state.
        **kwargs: passed to ``func`` (e.g. ``gravity``, ``hand_wrench``).

    Returns:
        The count per state, with ``result`` the function's value on the batch of one.

    >>> import zrp
    >>> from zrp.opcount import count_operations
    >>> print(count_operations("inverse_dynamics", zrp.examples.puma_type()))
    753m + 645a + 12t
    """
    import inspect

    fn = _resolve(func)
    rng = np.random.default_rng(seed)
    n = arm.n
    default = {"q": rng.uniform(-np.pi, np.pi, n), "qd": rng.standard_normal(n),
               "qdd": rng.standard_normal(n), "tau": rng.standard_normal(n)}
    default.update(state or {})
    names = [p.name for p in list(inspect.signature(fn).parameters.values())[1:]
             if p.name in default and p.default is inspect.Parameter.empty]
    one = [np.asarray(default[k], dtype=float)[None] for k in names]
    two = [np.concatenate([a, a]) for a in one]
    c1 = count_call(fn, arm, *one, **kwargs)
    c2 = count_call(fn, arm, *two, **kwargs)
    per_state = c2 - c1
    return OpCount(*(getattr(per_state, f) for f in _FIELDS), result=_first(c1.result))


def _first(result):
    """The single state of a batch-of-one result (arrays or tuples of arrays)."""
    if isinstance(result, tuple):
        return tuple(_first(r) for r in result)
    if isinstance(result, np.ndarray) and result.ndim >= 1 and result.shape[0] == 1:
        return result[0]
    return result


def _fmt(label: str, c: OpCount | None, ref: OpCount | None = None) -> str:
    if c is None:
        return f"  {label:<44} {'-':>6} {'-':>6} {'-':>5}"
    line = f"  {label:<44} {c.m:>6} {c.a:>6} {c.t:>5}"
    if ref is not None:
        dm = 100.0 * (c.m - ref.m) / ref.m
        da = 100.0 * (c.a - ref.a) / ref.a
        line += f"   {dm:+5.1f}% m  {da:+5.1f}% a"
    return line


def opcount_command(args) -> int:
    """``zrp opcount [ARM]``: operations per state of zrp's dynamics next to the paper's.

    ``args.arm`` is a ZRP (.toml), URDF or MJCF file, or None for the paper's arm.
    """
    import zrp
    from zrp.errors import StateError

    if args.arm is None:
        arm, notes = zrp.examples.puma_type(), []
    else:
        from .show import load_any

        arm, notes = load_any(args.arm, base_link=args.base_link, tip_link=args.tip_link)
    types_ = "".join(arm.joint_types)
    r = types_.count("R")
    p = types_.count("P")
    lines = [f"zrp opcount: {arm.name} ({arm.n} joints, {types_}), floating-point operations "
             "per state",
             "  (m: multiplications and divisions, a: additions and subtractions, "
             "t: sin/cos; negations free)",
             "",
             f"  {'':<44} {'m':>6} {'a':>6} {'t':>5}   zrp vs paper"]
    ours = count_operations("inverse_dynamics", arm)
    paper = paper_inverse_dynamics(arm)
    lines.append("inverse dynamics")
    lines.append(_fmt("zrp.inverse_dynamics", ours, paper))
    lines.append(_fmt(f"paper: {r}(136m+118a+2t) + {p}(139m+118a+2t)", paper))
    lines.append("direct dynamics")
    ref = PAPER_DIRECT_DYNAMICS_6R if types_ == "RRRRRR" else None
    for name, label, kwargs in (
            ("mass_matrix", "zrp.mass_matrix (H, composite rigid body)", {}),
            ("mass_matrix_and_bias", "zrp.mass_matrix_and_bias (H, C + g)", {}),
            ("forward_dynamics", "zrp.forward_dynamics paper (H, C + g, LDL^T)",
             {"method": "paper"}),
            ("forward_dynamics", "zrp.forward_dynamics articulated (O(n))",
             {"method": "articulated"})):
        try:
            lines.append(_fmt(label, count_operations(name, arm, **kwargs),
                              None if name == "mass_matrix" else ref))
        except (ImportError, AttributeError) as exc:
            lines.append(f"  zrp.{name}: not available ({exc})")
        except StateError as exc:  # e.g. H not positive definite on a massless chain end
            lines.append(f"  zrp.{name}: not counted on this arm: {exc}")
    if ref is not None:
        lines.append(_fmt("paper, 6R: H, C + g and solution", ref))
    else:
        lines.append("  paper: 2468m + 1879a + 12t, given for a 6R arm only")
    lines.append("derivatives (d/dq, d/dqd; the paper has none)   times zrp.inverse_dynamics")
    for name, label in (("inverse_dynamics_derivatives", "zrp.inverse_dynamics_derivatives"),
                        ("forward_dynamics_derivatives", "zrp.forward_dynamics_derivatives")):
        try:
            c = count_operations(name, arm)
            lines.append(_fmt(label, c) + f"   {c.m / ours.m:5.1f}x m  {c.a / ours.a:5.1f}x a")
        except StateError as exc:
            lines.append(f"  zrp.{name}: not counted on this arm: {exc}")
    lines.extend(f"note: {n}" for n in notes)
    print("\n".join(lines))
    return 0
