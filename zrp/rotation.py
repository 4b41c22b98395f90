"""Rotations about zero-position axes: R(theta, u) of eq 1b, skew matrices [u].

All functions take arrays with any leading batch shape and work on the trailing axes.
"""

from __future__ import annotations

import numpy as np


def skew(v: np.ndarray) -> np.ndarray:
    """Skew matrix [v] with [v] w = v x w (eq 1b), shape ``(..., 3) -> (..., 3, 3)``."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def rotation_matrix(theta: np.ndarray, u: np.ndarray) -> np.ndarray:
    """R(theta, u) = I + [u] sin(theta) + [u]^2 (1 - cos(theta))  (eq 1b).

    Args:
        theta: angles in rad, shape ``(...)``.
        u: unit axes, shape ``(..., 3)`` (broadcast against ``theta``).

    Returns:
        Rotation matrices, shape ``(..., 3, 3)``.
    """
    theta = np.asarray(theta, dtype=float)
    U = skew(u)
    s = np.sin(theta)[..., None, None]
    c = np.cos(theta)[..., None, None]
    return np.eye(3) + U * s + (U @ U) * (1.0 - c)


def rotation_from_hand_vectors(axial: np.ndarray, transverse: np.ndarray) -> np.ndarray:
    """Tool frame with x = transverse u_t, y = axial x transverse, z = axial u_a.

    Shape ``(..., 3), (..., 3) -> (..., 3, 3)``, the frame's axes as columns.
    """
    axial = np.asarray(axial, dtype=float)
    transverse = np.asarray(transverse, dtype=float)
    return np.stack([transverse, np.cross(axial, transverse), axial], axis=-1)


def rpy_matrix(rpy) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(x) for x in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])
