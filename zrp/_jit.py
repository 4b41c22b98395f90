"""Compiled kernels.

The hot paths (inverse and direct dynamics) are written as scalar, component-wise arithmetic
on one state, one equation per line, and compiled with numba; the public functions loop over
the batch inside compiled code. Because a kernel is plain Python arithmetic, the same source
can also be run uncompiled on counting numbers (:mod:`zrp.opcount`), which is how zrp counts
its multiplications, additions and trigonometric evaluations on the real code path.
"""

from __future__ import annotations

import numba

KERNELS: dict[str, object] = {}


def kernel(fn):
    """Compile ``fn`` with numba (cached on disk) and register it for operation counting."""
    compiled = numba.njit(cache=True, nogil=True, error_model="numpy")(fn)
    KERNELS[f"{fn.__module__}.{fn.__qualname__}"] = compiled
    return compiled
