"""The compared quantities: one table of what each is computed from and how it is compared.

Each entry says which state arrays the engine method of the same name takes (``q``, ``qd``,
``qdd``, ``tau``, each (N, n), SI), how its result becomes one vector per state (``flatten``),
what the vector's components are called in the report, and how the comparison weighs it
(:mod:`zrp.validation.compare`): ``effort`` quantities are judged also against the effort of a unit
acceleration, and a quantity with a ``weight`` is compared after multiplying by the other
quantity's values (forward dynamics through the mass matrix). Adding a quantity is one entry
here plus the engine method of its name.

A quantity belongs to chains, to whole robots or to both (``scope``): a chain has a hand, a
whole robot (:class:`zrp.Robot`, ``nq`` coordinates, ``nv`` velocities) has named frames, a
mass centre and a centroidal momentum; its efforts, accelerations and mass matrix are of size
``nv`` (in zrp's floating-base coordinates, MuJoCo's). A run compares the quantities of its
models' scope only (:data:`CHAIN`, :data:`ROBOT`).

>>> [q.name for q in TABLE.values() if "qd" in q.inputs][:3]
['inverse_dynamics', 'forward_dynamics', 'bias_forces']
>>> TABLE["hand_pose"].components(12)[-3:]
['px', 'py', 'pz']
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


def _array(result) -> np.ndarray:
    a = np.asarray(result, dtype=float)
    return a.reshape(len(a), -1)


def _pose(result) -> np.ndarray:
    """(R (N, 3, 3), p (N, 3)) -> (N, 12): R row by row, then p."""
    R, p = result
    p = np.asarray(p, dtype=float)
    return np.concatenate([np.asarray(R, dtype=float).reshape(len(p), 9), p], axis=1)


def _indexed(symbol: str) -> Callable[[int], list[str]]:
    return lambda size: [f"{symbol}[{k + 1}]" for k in range(size)]


def _matrix(size: int) -> list[str]:
    n = int(round(size**0.5))
    return [f"M[{i + 1},{j + 1}]" for i in range(n) for j in range(n)]


def _pose_names(size: int) -> list[str]:
    return [f"R[{i + 1},{j + 1}]" for i in range(3) for j in range(3)] + ["px", "py", "pz"]


def _stacked(result) -> np.ndarray:
    """A tuple of (N, n, n) derivative matrices -> (N, k n^2), one matrix after the other."""
    parts = [np.asarray(r, dtype=float) for r in result]
    return np.concatenate([p.reshape(len(p), -1) for p in parts], axis=1)


def _derivative_names(output: str, inputs: tuple[str, ...]) -> Callable[[int], list[str]]:
    """Names d<output>[k]/d<input>[j] of the stacked matrices, row k = output, column j."""

    def names(size: int) -> list[str]:
        n = int(round((size / len(inputs)) ** 0.5))
        return [f"d{output}[{k + 1}]/d{x}[{j + 1}]" for x in inputs for k in range(n)
                for j in range(n)]

    return names


def _frames_pose(result) -> np.ndarray:
    """(R (N, k, 3, 3), p (N, k, 3)) of k frames -> (N, 12 k): per frame R row by row, then p."""
    R, p = (np.asarray(x, dtype=float) for x in result)
    return np.concatenate([R.reshape(*p.shape[:2], 9), p], axis=2).reshape(len(p), -1)


def _frame_pose_names(size: int) -> list[str]:
    return [f"X[{k + 1}].{c}" for k in range(size // 12) for c in _pose_names(12)]


def _rows(symbol: str, rows: tuple[str, ...]) -> Callable[[int], list[str]]:
    """Names ``symbol[row,j]`` of a matrix with the given rows, flattened row by row."""
    return lambda size: [f"{symbol}[{r},{j + 1}]" for r in rows
                         for j in range(size // len(rows))]


#: rows of a Jacobian: the point's velocity, then the angular velocity
_TWIST = ("vx", "vy", "vz", "wx", "wy", "wz")


def _jacobian(size: int) -> list[str]:
    rows = ("vx", "vy", "vz", "wx", "wy", "wz")
    return [f"J[{r},{j + 1}]" for r in rows for j in range(size // 6)]


@dataclass(frozen=True)
class Quantity:
    """One compared quantity (see the module docstring).

    Attributes:
        name: the engine method computing it, e.g. ``"mass_matrix"``.
        inputs: the state arrays it is computed from, in the method's argument order.
        meaning: one line for the documentation and the report.
        flatten: engine result -> (N, m) array, one vector per state.
        components: m -> the names of the vector's components (``M[2,3]``, ``J[vx,1]``).
        effort: judged also against the effort of a unit acceleration (joint efforts).
        weight: a quantity whose per-state matrices (N, m, m) multiply the vectors before the
            relative error is taken (forward dynamics: ``"mass_matrix"``), or None.
        scope: ``"both"``, ``"chain"`` (an arm's hand) or ``"robot"`` (a whole robot's frames,
            mass centre and momentum).
    """

    name: str
    inputs: tuple[str, ...]
    meaning: str
    flatten: Callable[[object], np.ndarray] = _array
    components: Callable[[int], list[str]] = _indexed("x")
    effort: bool = False
    weight: str | None = None
    scope: str = "both"


#: quantity name -> :class:`Quantity`, in report order
TABLE: dict[str, Quantity] = {q.name: q for q in (
    Quantity("inverse_dynamics", ("q", "qd", "qdd"), "joint efforts tau (n,) giving qdd",
             components=_indexed("tau"), effort=True),
    Quantity("forward_dynamics", ("q", "qd", "tau"), "accelerations qdd (n,) under tau",
             components=_indexed("qdd"), effort=True, weight="mass_matrix"),
    Quantity("mass_matrix", ("q",), "joint-space inertia M (n, n)", components=_matrix),
    Quantity("bias_forces", ("q", "qd"), "h (n,): Coriolis, centrifugal and gravity efforts",
             components=_indexed("h"), effort=True),
    Quantity("hand_pose", ("q",), "tool frame R (3, 3) and hand point p (3,)",
             flatten=_pose, components=_pose_names, scope="chain"),
    Quantity("hand_jacobian", ("q",), "J (6, n): hand point velocity, angular velocity",
             components=_jacobian, scope="chain"),
    Quantity("frame_poses", ("q",), "every shared frame's R (3, 3) and origin p (3,), world "
             "axes", flatten=_frames_pose, components=_frame_pose_names, scope="robot"),
    Quantity("frame_jacobians", ("q",), "every shared frame's J (6, nv): origin velocity, "
             "angular velocity, world axes (stacked frame by frame, then row by row: Jf[k])",
             components=_indexed("Jf"), scope="robot"),
    Quantity("center_of_mass", ("q",), "the whole robot's mass centre (3,), world",
             components=lambda size: ["cx", "cy", "cz"][:size], scope="robot"),
    Quantity("centroidal_momentum_matrix", ("q",), "A_g (6, nv): linear momentum, then "
             "angular momentum about the mass centre, world axes",
             components=_rows("A", _TWIST), scope="robot"),
    Quantity("inverse_dynamics_derivatives", ("q", "qd", "qdd"),
             "d tau / d q and d tau / d qd (n, n) each", flatten=_stacked,
             components=_derivative_names("tau", ("q", "qd")), effort=True),
    Quantity("forward_dynamics_derivatives", ("q", "qd", "tau"),
             "d qdd / d q, d qdd / d qd and d qdd / d tau = M^-1 (n, n) each",
             flatten=_stacked, components=_derivative_names("qdd", ("q", "qd", "tau")),
             effort=True, weight="mass_matrix"),
)}

#: quantities an engine computes only when its registry entry lists them (not every library
#: differentiates its dynamics); a run compares them when at least two of its engines do
DERIVATIVES = ("inverse_dynamics_derivatives", "forward_dynamics_derivatives")

#: the quantities of a chain (an arm with a hand), and of a whole robot, in the table's order
CHAIN = tuple(q.name for q in TABLE.values() if q.scope != "robot")
ROBOT = tuple(q.name for q in TABLE.values() if q.scope != "chain")


def of_scope(names, robot: bool) -> tuple[str, ...]:
    """The quantities of ``names`` a chain's run (``robot`` false) or a whole robot's
    compares."""
    keep = ROBOT if robot else CHAIN
    return tuple(q for q in names if q in keep)


def order(names) -> list[str]:
    """Quantity names in the table's order (unknown names last, sorted)."""
    names = set(names)
    return [q for q in TABLE if q in names] + sorted(names - set(TABLE))


def component_names(name: str, size: int) -> list[str]:
    """Names of the ``size`` components of a quantity's flattened value."""
    q = TABLE.get(name)
    names = q.components(size) if q is not None else []
    return names if len(names) == size else [f"x[{k + 1}]" for k in range(size)]
