"""Reproducible random joint states, drawn in chunks.

A set of ``count`` states is drawn in chunks of :data:`CHUNK` states: chunk 0 from
``numpy.random.default_rng(seed)``, chunk ``k`` from ``numpy.random.default_rng([seed, k])``,
each in a fixed order (q, qd, qdd, then tau). A validation run holds one chunk at a time, so its
memory does not grow with the number of states, and a state named in a report by its count,
seed and index is drawn again from its chunk alone (:func:`state_at`):

>>> from zrp.examples import puma_type
>>> s = state_set(puma_type().to_si(), 100, seed=7)
>>> s.state(42)["q"] == random_states(puma_type().to_si(), 100, 7)[0][42].tolist()
True
>>> state_at(puma_type().to_si(), 100, 7, 42) == s.state(42)
True
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from zrp.arm import Arm
from zrp.errors import StateError


def random_states(arm: Arm, count: int, seed: int = 0, scale: float = 1.0):
    """Reproducible random (q, qd, qdd), each of shape ``(count, n)``.

    Joint values are uniform within the arm's limits where it has them, else in [-pi, pi] for
    revolute joints and [-0.5, 0.5] length units (SI: m) for prismatic ones; rates and
    accelerations are normal with standard deviation ``scale`` (rad/s, rad/s^2 or length).

    A revolute joint whose range is wider than a turn is drawn over one turn of it, the one
    about zero where the range allows (:func:`sampling_ranges`): the dynamics repeat every turn,
    so nothing is lost, and a file's stand-in for "unlimited" (iris.urdf's rotors: +-1e16 rad)
    does not give angles at which sin and cos keep few digits and a finite-difference step of
    1e-6 rad is lost in the angle's own round-off.
    """
    return _draw(arm, count, np.random.default_rng(seed), scale)


def sampling_ranges(arm: Arm) -> tuple[np.ndarray, np.ndarray]:
    """The ranges joint values are drawn from (see :func:`random_states`): ``(lo, hi)``, each
    ``(n,)``, in the arm's units."""
    default = np.where(arm.prismatic, 0.5 / arm.units.length_to_si, np.pi)
    lo = np.where(np.isfinite(arm.limits[:, 0]), arm.limits[:, 0], -default)
    hi = np.where(np.isfinite(arm.limits[:, 1]), arm.limits[:, 1], default)
    # one turn, centred on zero if the range allows, else at the range's nearer end
    wide = ~arm.prismatic & (hi - lo > 2.0 * np.pi)
    centre = np.clip(0.0, lo + np.pi, hi - np.pi)
    return np.where(wide, centre - np.pi, lo), np.where(wide, centre + np.pi, hi)


def _draw(arm: Arm, count: int, rng: np.random.Generator, scale: float = 1.0):
    """q, qd, qdd as in :func:`random_states`, from ``rng``."""
    n = arm.n
    lo, hi = sampling_ranges(arm)
    q = lo + (hi - lo) * rng.random((count, n))
    qd = scale * rng.standard_normal((count, n))
    qdd = scale * rng.standard_normal((count, n))
    return q, qd, qdd


def effort_scale(arm: Arm) -> np.ndarray:
    """Typical effort per joint, shape (n,), in the arm's units.

    What a joint needs to hold up and accelerate (at 1 rad/s^2 or 1 length/s^2) everything it
    carries: for a revolute joint m g r + (I + m r^2) x 1, for a prismatic one m g + m x 1, with
    m the carried mass, r the reach beyond the joint (sum of body vector lengths), I the sum of
    the carried links' largest principal moments and g the gravity's magnitude. Random efforts
    of this size neither vanish against the bias forces nor swamp them.
    """
    g = float(np.linalg.norm(arm.gravity))
    unit = 1.0  # length/s^2 or rad/s^2
    carried = np.cumsum(arm.mass[::-1])[::-1]
    reach = np.cumsum(np.linalg.norm(arm.b, axis=1)[::-1])[::-1]
    moments = np.linalg.eigvalsh(arm.inertia)[:, -1]
    spin = np.cumsum(moments[::-1])[::-1]
    revolute = carried * g * reach + (spin + carried * reach**2) * unit
    prismatic = carried * (g + unit)
    scale = np.where(arm.prismatic, prismatic, revolute)
    # a joint carrying nothing (massless tail): the arm's own scale, so that tau is not 0
    return np.where(scale > 0, scale, max(float(scale.max()), 1.0))


@dataclass(frozen=True)
class StateSet:
    """N reproducible random states of an arm, in its units (SI when drawn on ``arm.to_si()``).

    Each chunk's ``q``, ``qd``, ``qdd`` are drawn as by :func:`random_states` (a set of at most
    :data:`CHUNK` states: exactly ``random_states(arm, count, seed)``); its ``tau`` is drawn
    after them from the same generator, normal with standard deviation :func:`effort_scale` per
    joint (for forward dynamics).
    """

    seed: int
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray

    @property
    def count(self) -> int:
        return self.q.shape[0]

    def arrays(self) -> dict[str, np.ndarray]:
        """``{"q": ..., "qd": ..., "qdd": ..., "tau": ...}``."""
        return {"q": self.q, "qd": self.qd, "qdd": self.qdd, "tau": self.tau}

    def state(self, index: int) -> dict[str, list[float]]:
        """State ``index`` as lists."""
        return {k: v[index].tolist() for k, v in self.arrays().items()}


#: states per chunk: a validation run holds this many at a time (a 7-joint arm's mass matrices
#: of one chunk are 4 MB per engine), and its first chunk sets the error floors
#: (:mod:`zrp.validation.compare`); a set of at most this many is one chunk, drawn exactly as
#: :func:`random_states`
CHUNK = 10_000


def _check(count: int, seed: int) -> None:
    if count < 1:
        raise StateError(f"count: must be >= 1, got {count}")
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise StateError(f"seed: must be a whole number >= 0, got {seed!r}")


def state_chunk(arm: Arm, count: int, seed: int, k: int) -> StateSet:
    """Chunk ``k`` of the set of ``count`` states of ``seed`` (module docstring), drawn from
    its own generator alone: any process draws any chunk, the same wherever it is drawn (a run
    spread over processes draws each chunk where it is evaluated)."""
    rng = np.random.default_rng(seed if k == 0 else [seed, k])
    size = min(CHUNK, count - k * CHUNK)
    # Same draws, same order as random_states, so that its q, qd, qdd are reproduced exactly.
    q, qd, qdd = _draw(arm, size, rng)
    tau = effort_scale(arm) * rng.standard_normal((size, arm.n))
    return StateSet(seed=int(seed), q=q, qd=qd, qdd=qdd, tau=tau)


def state_chunks(arm: Arm, count: int, seed: int = 0) -> Iterator[tuple[int, StateSet]]:
    """The set of ``count`` states chunk by chunk: ``(index of the chunk's first state,
    chunk)``, each chunk at most :data:`CHUNK` states."""
    _check(count, seed)
    for k in range(-(-count // CHUNK)):
        yield k * CHUNK, state_chunk(arm, count, seed, k)


def state_set(arm: Arm, count: int, seed: int = 0) -> StateSet:
    """Draw a :class:`StateSet` of ``count`` >= 1 states (see there and the module docstring),
    all of them at once."""
    parts = [c for _, c in state_chunks(arm, count, seed)]
    if len(parts) == 1:
        return parts[0]
    return StateSet(int(seed), *(np.concatenate([getattr(c, k) for c in parts])
                                 for k in ("q", "qd", "qdd", "tau")))


def state_at(arm: Arm, count: int, seed: int, index: int) -> dict[str, list[float]]:
    """State ``index`` of the set of ``count`` states of ``seed``, as lists (``q``, ``qd``,
    ``qdd``, ``tau``), drawing only its chunk: ``state_set(arm, count, seed).state(index)``."""
    _check(count, seed)
    if not 0 <= index < count:
        raise StateError(f"index: must be in [0, {count}), got {index}")
    return state_chunk(arm, count, seed, index // CHUNK).state(index % CHUNK)
