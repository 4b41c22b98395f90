"""Reproducible random joint states."""

from __future__ import annotations

import numpy as np

from zrp.arm import Arm


def random_states(arm: Arm, count: int, seed: int = 0, scale: float = 1.0):
    """Reproducible random (q, qd, qdd), each of shape ``(count, n)``.

    Joint values are uniform within the arm's limits where it has them, else in [-pi, pi] for
    revolute joints and [-0.5, 0.5] length units (SI: m) for prismatic ones; rates and
    accelerations are normal with standard deviation ``scale`` (rad/s, rad/s^2 or length).
    """
    rng = np.random.default_rng(seed)
    n = arm.n
    default = np.where(arm.prismatic, 0.5 / arm.units.length_to_si, np.pi)
    lo = np.where(np.isfinite(arm.limits[:, 0]), arm.limits[:, 0], -default)
    hi = np.where(np.isfinite(arm.limits[:, 1]), arm.limits[:, 1], default)
    q = lo + (hi - lo) * rng.random((count, n))
    qd = scale * rng.standard_normal((count, n))
    qdd = scale * rng.standard_normal((count, n))
    return q, qd, qdd
