"""The hand trajectory of the paper's worked example (section 3, eqs 30-38).

The hand point h runs once round a circle of radius 6 in in a plane parallel to the base YZ
plane, centred on the base X axis at x = 34 in; the hand's axial vector u_a keeps an angle of
pi/3 with the X axis and the transverse vector u_t stays tangent to the circle (eqs 30, 31).
The path angle psi goes from 0 (top of the circle) to 2 pi with a cam-type law (eqs 32-34): a
half-cycloidal start of 3 s, 3 s at constant rate and a half-cycloidal stop of 3 s.

The printed eqs 32-34 are consistent as printed: psi and psi_dot are continuous at t = 3 and
t = 6 (psi = pi/2 and 3 pi/2, psi_dot = pi/3), psi(9) = 2 pi and psi_dot(0) = psi_dot(9) = 0;
psi_ddot is continuous as well (zero at t = 0, 3, 6 and 9); only the jerk jumps.
The segment angles agree with the text: pi/2 = 2 pi T1 / (T + T2), pi = 4 pi T2 / (T + T2) for
T1 = T2 = T3 = 3 s, T = 9 s. The OCR garbles eqs 35-37 (see the reading notes); they are
omega_h = (-psi_dot, 0, 0), v_h = (0, 6 psi_dot cos psi, -6 psi_dot sin psi),
alpha_h = (-psi_ddot, 0, 0). The hand turns about -X by psi: R = R(psi, -x) R_0, where R_0
takes the zero-position hand vectors (u_0a, u_0t) to their values at psi = 0.

>>> import numpy as np
>>> path = hand_trajectory(np.array([0.0, 4.5, 9.0]))
>>> (np.round(path.p, 12) + 0.0).tolist()  # top, bottom, top again
[[34.0, 0.0, 6.0], [34.0, 0.0, -6.0], [34.0, 0.0, 6.0]]
>>> np.round(path.omega[1], 12).tolist()  # constant rate pi/3 about -X
[-1.047197551197, 0.0, 0.0]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import StateError
from .rotation import rotation_from_hand_vectors

#: start and end time of the trajectory, s (eqs 32-34)
T_START = 0.0
T_END = 9.0
#: circle centre on the base X axis and radius, in (eq 30)
CENTRE_X = 34.0
RADIUS = 6.0
#: angle between u_a and the X axis, rad (eq 31)
TILT = np.pi / 3
#: hand vectors of the paper's arm at the zero position (Table 1): axial u_0a, transverse u_0t
HAND_AXIAL_0 = np.array([0.0, 0.0, -1.0])
HAND_TRANSVERSE_0 = np.array([0.0, -1.0, 0.0])


@dataclass(frozen=True)
class HandTrajectory:
    """Hand pose, velocity and acceleration at a batch of times, base axes, in and s.

    Attributes:
        t: times, s, shape ``(...)``.
        psi, psi_dot, psi_ddot: path angle (rad) and its rates (eqs 32-34), ``(...)``.
        R: hand rotation from its zero position, ``(..., 3, 3)``: maps u_0a -> u_a and
            u_0t -> u_t (eq 31); the input of :func:`zrp.inverse_kinematics`.
        p: hand point h, ``(..., 3)`` (eq 30).
        v: velocity of h, ``(..., 3)`` (eq 36).
        omega: angular velocity of the hand, ``(..., 3)`` (eq 35).
        a: acceleration of h, ``(..., 3)`` (eq 38).
        alpha: angular acceleration of the hand, ``(..., 3)`` (eq 37).
        axial, transverse: u_a and u_t (eq 31), ``(..., 3)``.
    """

    t: np.ndarray
    psi: np.ndarray
    psi_dot: np.ndarray
    psi_ddot: np.ndarray
    R: np.ndarray
    p: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    a: np.ndarray
    alpha: np.ndarray
    axial: np.ndarray
    transverse: np.ndarray


def path_angle(t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """psi(t), psi_dot(t), psi_ddot(t) of the cam-type law, eqs 32-34 (rad, rad/s, rad/s^2).

    Args:
        t: times in s, any shape, within [0, 9].

    Raises:
        StateError: NaN, inf or a time outside [0, 9] s.
    """
    t = _times(t)
    w = np.pi / 3  # pi t / 3: the cycloid's phase rate, rad/s
    start, cruise = t < 3.0, t < 6.0
    s_start, c_start = np.sin(w * t), np.cos(w * t)
    s_stop, c_stop = np.sin(w * (9.0 - t)), np.cos(w * (9.0 - t))
    psi = np.select(
        [start, cruise],
        [
            np.pi * t / 6 - 0.5 * s_start,  # (eq 32)
            np.pi / 2 + np.pi / 3 * (t - 3.0),  # (eq 33)
        ],
        3 * np.pi / 2 + np.pi / 6 * (t - 6.0) + 0.5 * s_stop,  # (eq 34)
    )
    psi_dot = np.select(
        [start, cruise],
        [np.pi / 6 - np.pi / 6 * c_start, np.full_like(t, np.pi / 3)],
        np.pi / 6 - np.pi / 6 * c_stop,
    )
    psi_ddot = np.select(
        [start, cruise],
        [np.pi**2 / 18 * s_start, np.zeros_like(t)],
        -(np.pi**2) / 18 * s_stop,
    )
    return psi, psi_dot, psi_ddot


def _times(t) -> np.ndarray:
    try:
        t = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise StateError(f"t: not numeric: {t!r}") from None
    if not np.all(np.isfinite(t)):
        raise StateError("t: NaN or inf")
    if t.size and (t.min() < T_START or t.max() > T_END):
        raise StateError(
            f"t: the paper's trajectory is defined for {T_START:g} <= t <= {T_END:g} s, "
            f"got {t.min():g} .. {t.max():g}"
        )
    return t


def hand_trajectory(t) -> HandTrajectory:
    """The paper's circular hand trajectory at times ``t`` (eqs 30-38).

    Args:
        t: times in s, any shape, within [0, 9] s.

    Returns:
        A :class:`HandTrajectory` whose arrays have the shape of ``t`` plus the trailing
        vector/matrix axes. Lengths are inches (the paper's arm).

    Raises:
        StateError: NaN, inf or a time outside [0, 9] s.
    """
    psi, psi_dot, psi_ddot = path_angle(t)
    t = np.asarray(t, dtype=float)
    s, c = np.sin(psi), np.cos(psi)
    zero = np.zeros_like(psi)
    sin_tilt, cos_tilt = np.sin(TILT), np.cos(TILT)
    # h = (34, 6 sin psi, 6 cos psi)  (eq 30)
    p = np.stack([np.full_like(psi, CENTRE_X), RADIUS * s, RADIUS * c], axis=-1)
    # u_a = (cos pi/3, -sin pi/3 sin psi, -sin pi/3 cos psi), u_t = (0, cos psi, -sin psi)  (eq 31)
    axial = np.stack([np.full_like(psi, cos_tilt), -sin_tilt * s, -sin_tilt * c], axis=-1)
    transverse = np.stack([zero, c, -s], axis=-1)
    # R maps the zero-position tool frame (u_0t, u_0a x u_0t, u_0a) onto (u_t, u_a x u_t, u_a)
    R = rotation_from_hand_vectors(axial, transverse) @ rotation_from_hand_vectors(
        HAND_AXIAL_0, HAND_TRANSVERSE_0
    ).T
    # omega_h = (-psi_dot, 0, 0)  (eq 35)
    omega = np.stack([-psi_dot, zero, zero], axis=-1)
    # v_h = (0, 6 psi_dot cos psi, -6 psi_dot sin psi)  (eq 36)
    v = np.stack([zero, RADIUS * psi_dot * c, -RADIUS * psi_dot * s], axis=-1)
    # alpha_h = (-psi_ddot, 0, 0)  (eq 37)
    alpha = np.stack([-psi_ddot, zero, zero], axis=-1)
    # a_h = (0, -6 psi_dot^2 sin psi + 6 psi_ddot cos psi,
    #        -6 psi_dot^2 cos psi - 6 psi_ddot sin psi)  (eq 38)
    a = np.stack(
        [
            zero,
            -RADIUS * psi_dot**2 * s + RADIUS * psi_ddot * c,
            -RADIUS * psi_dot**2 * c - RADIUS * psi_ddot * s,
        ],
        axis=-1,
    )
    return HandTrajectory(t, psi, psi_dot, psi_ddot, R, p, v, omega, a, alpha, axial, transverse)
