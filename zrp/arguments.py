"""Argument checks shared by the public numeric functions.

Public functions check only what they are given (shapes, finiteness) and name the argument:
"q has trailing size 5; this arm has 6 joints". The arm itself was validated when built.
"""

from __future__ import annotations

import numpy as np

from .arm import Arm
from .errors import StateError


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
    if not np.all(np.isfinite(a)):
        idx = tuple(int(i) for i in np.argwhere(~np.isfinite(a))[0])
        raise StateError(f"{name}: NaN or inf at index {idx}: {a[idx]!r}")
    return a


def vector_array(value, name: str, size: int = 3) -> np.ndarray:
    """``value`` as a float array of shape ``(..., size)``, finite, or a StateError."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise StateError(f"{name}: not numeric: {value!r}") from None
    if a.ndim == 0 or a.shape[-1] != size:
        raise StateError(f"{name} has shape {a.shape}; expected trailing size {size}")
    if not np.all(np.isfinite(a)):
        raise StateError(f"{name}: NaN or inf in {a.tolist() if a.size < 20 else 'array'}")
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
