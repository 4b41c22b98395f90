"""Comparisons shared by the converter tests."""

from __future__ import annotations

import numpy as np

import zrp

# Round trips through a file: lossless floats; what remains is the round-off of composing the
# frames again (~1e-16 of the arm's size); 1e-12 is the required bar.
ROUND_TRIP_RTOL = 1e-12


def assert_same_arm(back: zrp.Arm, arm: zrp.Arm, rtol: float = ROUND_TRIP_RTOL) -> None:
    """Round trip to ``rtol``: every field relative to its largest entry, except the vectors c
    and d, which are relative to the arm's size: the files hold b = c + d and c, so a d far
    below c's last digit is rounded away with b."""
    size = max(np.abs(arm.c).max(), np.abs(arm.d).max(), np.abs(arm.origin).max())
    assert np.abs(back.c - arm.c).max() <= rtol * size
    assert np.abs(back.d - arm.d).max() <= rtol * size
    assert back.replace(c=arm.c, d=arm.d).isclose(arm, rtol=rtol)


def rel(a, b) -> float:
    """Largest difference relative to the largest entry of the reference ``b``."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


# Two engines' torques and accelerations from the same numbers: only round-off of different
# recursions remains (~1e-14 seen); 1e-9 is the required bar.
DYNAMICS_RTOL = 1e-9
# Above this condition number of H, forward dynamics is compared through the backward error
# |H (a1 - a2)| (the accelerations themselves are then only defined to cond(H) * 1e-16).
WELL_CONDITIONED = 1e4


def assert_accelerations(a, a_ref, H, tau) -> None:
    """Forward dynamics agree: plainly when H is well conditioned, else by backward error."""
    for i in range(len(a)):
        if np.linalg.cond(H[i]) < WELL_CONDITIONED:
            assert rel(a[i], a_ref[i]) < DYNAMICS_RTOL
        else:
            scale = np.abs(tau[i]).max() + np.abs(H[i] @ a_ref[i]).max()
            assert np.abs(H[i] @ (a[i] - a_ref[i])).max() < DYNAMICS_RTOL * scale
