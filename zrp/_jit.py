"""Compiled kernels, the arrays they read and the driver that runs them over a batch.

The hot paths (inverse and direct dynamics) are written as scalar, component-wise arithmetic
on one state, one equation per line, and compiled with numba; the public functions loop over
the batch inside compiled code. Because a kernel is plain Python arithmetic, the same source
can also be run uncompiled on counting numbers (:mod:`zrp.opcount`), which is how zrp counts
its multiplications, additions and trigonometric evaluations on the real code path.

* :func:`kernel` compiles and registers a kernel;
* :func:`model_arrays` is an arm's zero-position data as every kernel reads it (made once per
  arm);
* :func:`run_batch` runs a batch kernel ``kernel(*args, start, stop)`` over the states,
  split into chunks that the calling thread and a pool of helpers (one per further core)
  take in turn, so that a core slowed by other work takes fewer chunks instead of holding
  up the call.
"""

from __future__ import annotations

import math
import os
import threading
import weakref
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numba
import numpy as np

from .arm import MAX_MAGNITUDE, Arm

KERNELS: dict[str, object] = {}


#: Floating-point contraction only (a * b + c as one fused multiply-add, one rounding instead
#: of two): no reassociation, no assumption that values are finite, so every result is the
#: IEEE arithmetic of the source up to that last rounding, and the operation counts of
#: :mod:`zrp.opcount` (multiplications and additions of the source) are unchanged. About 10%
#: faster on an AVX2 machine. Numba's disk cache is keyed on the source, not on these flags:
#: after changing them, delete the ``__pycache__/*.nbi`` index files of the kernel modules.
FASTMATH = frozenset({"contract"})


def kernel(fn):
    """Compile ``fn`` with numba (cached on disk) and register it for operation counting."""
    compiled = numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=set(FASTMATH))(fn)
    KERNELS[f"{fn.__module__}.{fn.__qualname__}"] = compiled
    return compiled


@kernel
def row(a, i):
    """Row ``i`` of ``a``, or its only row: per-state or shared arguments such as gravity."""
    return a[i] if a.shape[0] > 1 else a[0]


# -- the kernels' view of an arm ---------------------------------------------------------------


class ModelArrays(NamedTuple):
    """An arm's zero-position data as the kernels read them (C-contiguous, read-only).

    Row j describes joint k = j + 1 and link k+1 (see :class:`zrp.Arm`).

    Attributes:
        u: u_0k, ``(n, 3)``.
        c: c_0,k+1, ``(n, 3)``.
        d: d_0,k+1, ``(n, 3)``.
        b: b_0,k+1 = c + d, ``(n, 3)``.
        mass: m_k+1, ``(n,)``.
        inertia: [I_0,k+1] as (Ixx, Iyy, Izz, Ixy, Ixz, Iyz), ``(n, 6)``.
        prismatic: ``(n,)`` bool.
        distal: prismatic joints whose collar is on link k+1, ``(n,)`` bool.
        proximal: prismatic joints whose collar is on link k (their centre is fixed in link k),
            ``(n,)`` bool.
    """

    u: np.ndarray
    c: np.ndarray
    d: np.ndarray
    b: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    prismatic: np.ndarray
    distal: np.ndarray
    proximal: np.ndarray


_MODEL_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def model_arrays(arm: Arm) -> ModelArrays:
    """The kernels' view of ``arm`` (computed once per arm and cached; arms are immutable).

    Read-only, always: numba compiles a kernel once per argument type, and a read-only array
    is another type than a writable one.
    """
    cached = _MODEL_CACHE.get(arm)
    if cached is None:
        I = arm.inertia  # noqa: E741
        prismatic = np.asarray(arm.prismatic, dtype=np.bool_)
        distal = prismatic & np.asarray(arm.distal, dtype=np.bool_)
        cached = ModelArrays(
            u=np.array(arm.axes, dtype=float),
            c=np.array(arm.c, dtype=float),
            d=np.array(arm.d, dtype=float),
            b=np.array(arm.b, dtype=float),
            mass=np.array(arm.mass, dtype=float),
            inertia=np.ascontiguousarray(
                np.stack([I[:, 0, 0], I[:, 1, 1], I[:, 2, 2], I[:, 0, 1], I[:, 0, 2], I[:, 1, 2]],
                         axis=1), dtype=float),
            prismatic=prismatic.copy(),
            distal=distal,
            proximal=prismatic & ~distal,
        )
        for a in cached:
            a.setflags(write=False)
        _MODEL_CACHE[arm] = cached
    return cached


# -- single states ----------------------------------------------------------------------------

_PACKED: dict[int, tuple] = {}
_F64 = np.dtype(np.float64)
_STRIDE = (8,)


def packed_model(arm: Arm) -> tuple[np.ndarray, np.ndarray, int]:
    """:func:`model_arrays` in two flat arrays, for single-state calls (cached per arm).

    A compiled call costs about 80 ns per argument to dispatch, which is most of a
    single-state call if the kernel takes the model arrays one by one; :func:`unpack` makes
    them again, inside compiled code, from these two. (Keyed by ``id(arm)``, the entry removed
    when the arm is collected: a plain dict look-up is a few times cheaper than a weak one.)

    Returns:
        ``(floats, flags, n)``: floats u, c, d, b (3n each), mass (n), inertia (6n), gravity
        (3), the largest magnitude a state may have (:data:`zrp.arm.MAX_MAGNITUDE`); flags
        prismatic, distal, proximal (n each); the number of joints.
    """
    cached = _PACKED.get(id(arm))
    if cached is None:
        m = model_arrays(arm)
        floats = np.concatenate([m.u.ravel(), m.c.ravel(), m.d.ravel(), m.b.ravel(), m.mass,
                                 m.inertia.ravel(), np.asarray(arm.gravity, dtype=float),
                                 [MAX_MAGNITUDE]])
        flags = np.concatenate([m.prismatic, m.distal, m.proximal])
        floats.setflags(write=False)
        flags.setflags(write=False)
        cached = _PACKED[id(arm)] = (floats, flags, arm.n)
        weakref.finalize(arm, _PACKED.pop, id(arm), None)
    return cached


@kernel
def unpack(floats, flags, n):
    """The :class:`ModelArrays` fields (u, c, d, b, mass, inertia, prismatic, distal,
    proximal) and the gravity as views of :func:`packed_model`'s arrays."""
    return (floats[0:3 * n].reshape((n, 3)), floats[3 * n:6 * n].reshape((n, 3)),
            floats[6 * n:9 * n].reshape((n, 3)), floats[9 * n:12 * n].reshape((n, 3)),
            floats[12 * n:13 * n], floats[13 * n:19 * n].reshape((n, 6)),
            flags[0:n], flags[n:2 * n], flags[2 * n:3 * n], floats[19 * n:19 * n + 3])


@kernel
def all_finite(a):
    """Whether every entry of the 1-D array ``a`` is finite."""
    for x in a:
        if not math.isfinite(x):
            return False
    return True


@kernel
def in_range(a, limit):
    """Whether every entry of the 1-D array ``a`` is at most ``limit`` in magnitude (False
    for NaN)."""
    for x in a:
        if not abs(x) <= limit:
            return False
    return True


@kernel
def inputs_in_range(a, b, c, floats):
    """Whether a single state's inputs a, b, c pass the checks of :func:`zrp.arguments.
    joint_array`: one value per joint (the arm's n, from the length 19 n + 4 of
    :func:`packed_model`'s floats), finite and within :data:`zrp.arm.MAX_MAGNITUDE` (the last
    of those floats, not a compiled-in constant)."""
    n = (floats.shape[0] - 4) // 19
    if a.shape[0] != n or b.shape[0] != n or c.shape[0] != n:
        return False
    limit = floats[floats.shape[0] - 1]
    return in_range(a, limit) and in_range(b, limit) and in_range(c, limit)


@kernel
def gravity_row(gravity, sign):
    """``sign * gravity`` as the one row ``(1, 3)`` the batch kernels take for all states."""
    g = np.empty((1, 3))
    for r in range(3):
        g[0, r] = sign * gravity[r]
    return g


def are_states(a, b, c) -> bool:
    """Whether a, b and c are each a contiguous 1-D float64 array: the single-state fast
    paths take them as they are (their sizes and values are checked in compiled code,
    :func:`inputs_in_range`)."""
    return (type(a) is np.ndarray and type(b) is np.ndarray and type(c) is np.ndarray
            and a.dtype is _F64 and b.dtype is _F64 and c.dtype is _F64
            and a.strides == _STRIDE and b.strides == _STRIDE and c.strides == _STRIDE)


# -- the batch driver --------------------------------------------------------------------------

#: Batches of at least this many states are split over the cores; below it the hand-off to
#: the threads (some tens of microseconds) costs more than it saves.
PARALLEL_MIN = 4096
#: Chunks per worker thread: the threads take the chunks in turn, so a core busy with other
#: work takes fewer of them instead of holding up the whole call (with one chunk per core the
#: call lasts as long as the slowest core's share). Each chunk keeps at least PARALLEL_MIN / 2
#: states, so the hand-off (~10 us a chunk) stays negligible.
CHUNKS_PER_WORKER = 8

_POOL: ThreadPoolExecutor | None = None
_POOL_PID = 0
_POOL_LOCK = threading.Lock()


def workers() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _pool(size: int) -> ThreadPoolExecutor:
    global _POOL, _POOL_PID
    with _POOL_LOCK:
        # a forked child inherits the pool object but not its threads: make its own
        if _POOL is None or _POOL_PID != os.getpid():
            _POOL = ThreadPoolExecutor(max_workers=size, thread_name_prefix="zrp")
            _POOL_PID = os.getpid()
        return _POOL


def run_batch(batch_kernel, args: tuple, count: int) -> int:
    """Run ``batch_kernel(*args, start, stop)`` over states 0..count-1, split over the cores.

    The kernels release the GIL (``nogil``), so the threads run in parallel; each writes its
    own rows of the output arrays. The calling thread takes chunks too, and returns as soon
    as every chunk is done: on a loaded machine a helper thread may not be scheduled for
    milliseconds, and then the caller simply does its share.

    Returns:
        The smallest non-negative kernel result (the first failing state), or -1.
    """
    cores = workers()
    if count < PARALLEL_MIN or cores < 2:
        result = batch_kernel(*args, 0, count) if count else None
        return -1 if result is None else int(result)
    chunks = min(CHUNKS_PER_WORKER * cores, max(cores, count // (PARALLEL_MIN // 2)))
    bounds = np.linspace(0, count, chunks + 1).astype(int).tolist()
    lock = threading.Lock()
    done = threading.Event()
    taken = [0]
    finished = [0]
    results: list = [None] * chunks
    errors: list[BaseException] = []

    def work() -> None:
        while True:
            with lock:
                k = taken[0]
                if k >= chunks:
                    return
                taken[0] = k + 1
            try:
                results[k] = batch_kernel(*args, bounds[k], bounds[k + 1])
            except BaseException as exc:  # noqa: BLE001 - passed to the caller below
                errors.append(exc)
            with lock:
                finished[0] += 1
                if finished[0] == chunks:
                    done.set()

    pool = _pool(cores - 1)
    for _ in range(cores - 1):
        pool.submit(work)
    work()
    done.wait()
    if errors:
        raise errors[0]
    failed = [int(r) for r in results if r is not None and r >= 0]
    return min(failed) if failed else -1
