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
from zrp.robot import Robot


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
    return _ranges(arm.prismatic, arm.limits, 1.0 / arm.units.length_to_si)


def _ranges(prismatic: np.ndarray, limits: np.ndarray, metre: float
            ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`sampling_ranges` of joints with these types and limits (``metre``: one metre in
    the model's length unit)."""
    default = np.where(prismatic, 0.5 * metre, np.pi)
    lo = np.where(np.isfinite(limits[:, 0]), limits[:, 0], -default)
    hi = np.where(np.isfinite(limits[:, 1]), limits[:, 1], default)
    # one turn, centred on zero if the range allows, else at the range's nearer end
    wide = ~prismatic & (hi - lo > 2.0 * np.pi)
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


def robot_states(robot: Robot, count: int, rng: np.random.Generator):
    """Random (q, v, a) of a whole robot in zrp's coordinates: ``q`` (count, nq), ``v`` and
    ``a`` (count, nv).

    Joints as :func:`random_states` draws an arm's (within their limits, one turn of a wide
    revolute range; normal rates and accelerations); a floating base at a position uniform in
    [-1, 1] m per axis with a uniformly random orientation (a normal 4-vector normalised: a unit
    quaternion, w first), its velocity and acceleration normal like the joints'.
    """
    lo, hi = _ranges(robot.prismatic, robot.limits, 1.0 / robot.units.length_to_si)
    joints = lo + (hi - lo) * rng.random((count, robot.n))
    if robot.floating:
        p = rng.uniform(-1.0, 1.0, (count, 3))
        quat = rng.standard_normal((count, 4))
        quat /= np.linalg.norm(quat, axis=1, keepdims=True)
        q = np.concatenate([p, quat, joints], axis=1)
    else:
        q = joints
    return q, rng.standard_normal((count, robot.nv)), rng.standard_normal((count, robot.nv))


def robot_effort_scale(robot: Robot) -> np.ndarray:
    """Typical generalized force per velocity coordinate, (nv,), SI: what holds the robot at
    its zero position against gravity and gives it a unit acceleration there, ``|g(q0)| +
    diag H(q0)`` (zrp's own tree recursions, once); at least the largest of them where one is
    0 (a massless leaf), as :func:`effort_scale` does for an arm."""
    import zrp

    q0 = robot.neutral()
    scale = np.abs(zrp.bias_forces(robot, q0, np.zeros(robot.nv)))
    scale = scale + np.diag(zrp.mass_matrix(robot, q0))
    return np.where(scale > 0, scale, max(float(scale.max(initial=0.0)), 1.0))


def state_chunk(arm: Arm | Robot, count: int, seed: int, k: int) -> StateSet:
    """Chunk ``k`` of the set of ``count`` states of ``seed`` (module docstring), drawn from
    its own generator alone: any process draws any chunk, the same wherever it is drawn (a run
    spread over processes draws each chunk where it is evaluated). On a whole robot
    (:class:`zrp.Robot`), :func:`robot_states` and :func:`robot_effort_scale`."""
    rng = np.random.default_rng(seed if k == 0 else [seed, k])
    size = min(CHUNK, count - k * CHUNK)
    if isinstance(arm, Robot):
        q, qd, qdd = robot_states(arm, size, rng)
        tau = robot_effort_scale(arm) * rng.standard_normal((size, arm.nv))
        return StateSet(seed=int(seed), q=q, qd=qd, qdd=qdd, tau=tau)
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
