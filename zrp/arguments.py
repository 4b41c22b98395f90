"""Argument checks shared by the public numeric functions.

Public functions check only what they are given (shapes, finiteness) and name the argument:
"q has trailing size 5; this arm has 6 joints". The arm itself was validated when built.
"""

from __future__ import annotations

import numpy as np

from .arm import MAX_MAGNITUDE, Arm
from .errors import StateError


def _check_range(a: np.ndarray, name: str) -> None:
    """NaN, inf and magnitudes beyond MAX_MAGNITUDE (where the dynamics' products of a few
    such numbers would overflow to inf or NaN) are refused, naming the first index."""
    ok = np.abs(a) <= MAX_MAGNITUDE  # False for NaN too: one pass for all three
    if not ok.all():
        idx = tuple(int(i) for i in np.argwhere(~ok)[0])
        x = float(a[idx])
        what = "NaN or inf" if not np.isfinite(x) else f"beyond {MAX_MAGNITUDE:g} in magnitude"
        raise StateError(f"{name}: {what} at index {idx}: {x!r}"
                         + ("" if not np.isfinite(x) else "; the results would overflow"))


def joint_array(arm: Arm, value, name: str) -> np.ndarray:
    """``value`` as a float array of shape ``(..., n)``, finite, or a StateError."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise StateError(f"{name}: not numeric: {value!r}") from None
    if a.ndim == 0 or a.shape[-1] != arm.n:
        raise StateError(
            f"{name} has shape {a.shape}, trailing size {a.shape[-1] if a.ndim else 'none'}; "
            f"this arm has {arm.n} joints"
        )
    _check_range(a, name)
    return a


def vector_array(value, name: str, size: int = 3) -> np.ndarray:
    """``value`` as a float array of shape ``(..., size)``, finite, or a StateError."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise StateError(f"{name}: not numeric: {value!r}") from None
    if a.ndim == 0 or a.shape[-1] != size:
        raise StateError(f"{name} has shape {a.shape}; expected trailing size {size}")
    _check_range(a, name)
    return a


def broadcast(*arrays: np.ndarray) -> tuple[tuple[int, ...], list[np.ndarray]]:
    """Broadcast arrays over their leading (batch) axes, keeping each one's trailing axes.

    Returns the batch shape and each array reshaped to ``(N, *trailing)``, C-contiguous.
    """
    cores = [a.shape[-1:] if a.ndim else () for a in arrays]
    try:
        batch = np.broadcast_shapes(*(a.shape[:-1] for a in arrays))
    except ValueError:
        shapes = ", ".join(str(a.shape) for a in arrays)
        raise StateError(f"batch shapes do not broadcast: {shapes}") from None
    out = [
        np.ascontiguousarray(np.broadcast_to(a, batch + core).reshape((-1,) + core))
        for a, core in zip(arrays, cores, strict=True)
    ]
    return batch, out


def kernel_array(a: np.ndarray) -> np.ndarray:
    """``a`` as a C-contiguous, writable float array (a copy only when needed).

    One array type per kernel argument, so numba compiles each kernel once: a read-only or
    non-contiguous array would be another type, and another compilation.
    """
    a = np.ascontiguousarray(a, dtype=float)
    return a if a.flags.writeable else a.copy()


def dynamics_arguments(arm: Arm, per_state: list[np.ndarray], gravity=None, hand_wrench=None):
    """The arguments of a dynamics kernel: checked states, gravity and hand wrench, flattened.

    Args:
        arm: the arm (``arm.gravity`` is the default gravity).
        per_state: arrays already checked (:func:`joint_array`, :func:`vector_array`), each
            ``(..., k)``; they broadcast against each other and against batched loads.
        gravity: acceleration of gravity, ``(3,)`` or ``(..., 3)``, or None for the arm's.
        hand_wrench: (force, moment) on the hand, ``(6,)`` or ``(..., 6)``, or None.

    Returns:
        ``(batch, states, g, wrench)``: the batch shape; the states as C-contiguous
        ``(N, k)`` arrays; gravity as ``(1, 3)`` (shared) or ``(N, 3)`` rows; the wrench as
        ``(1, 6)`` or ``(N, 6)`` rows, or ``(0, 6)`` for none.

    Raises:
        StateError: a load of the wrong shape or not finite, or batches that do not broadcast.
    """
    g = np.asarray(arm.gravity, float) if gravity is None else vector_array(gravity, "gravity")
    w = None if hand_wrench is None else vector_array(hand_wrench, "hand_wrench", 6)
    extra = [a for a in (g, w) if a is not None and a.ndim > 1]
    shape = per_state[0].shape
    if not extra and all(a.shape == shape for a in per_state):
        # the common case, without the cost of general broadcasting (single-state latency)
        batch = shape[:-1]
        flat = [a.reshape(-1, shape[-1]) for a in per_state]
    else:
        batch, flat = broadcast(*per_state, *extra)
    flat = [kernel_array(a) for a in flat]
    states, batched_loads = flat[: len(per_state)], iter(flat[len(per_state):])
    g_rows = next(batched_loads) if g.ndim > 1 else kernel_array(g.reshape(1, 3))
    if w is None:
        w_rows = np.zeros((0, 6))
    else:
        w_rows = next(batched_loads) if w.ndim > 1 else kernel_array(w.reshape(1, 6))
    return batch, states, g_rows, w_rows
