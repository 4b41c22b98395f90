"""The table of perturbations that ``zrp diff`` and ``zrp validate`` must name.

Each perturbation changes one quantity of one joint (or of the arm) of an arm and says which
``(where, quantity)`` a correct report names: ``where`` is ``"joint 3 'elbow'"`` or ``"arm"``
(the first words of a ``zrp diff`` line), ``quantity`` one of :data:`zrp.diff.QUANTITIES`, or
``"rounding"`` for a file printed with 6 significant digits.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from zrp.arm import Arm
from zrp.rotation import rotation_matrix


@dataclass(frozen=True)
class Perturbation:
    name: str
    quantity: str
    joint: Callable[[Arm], int | None]  # which joint it changes (None: the arm)
    apply: Callable[[Arm, int | None], Arm]

    def where(self, arm: Arm) -> str:
        j = self.joint(arm)
        return "arm" if j is None else f"joint {j + 1} {arm.joint_names[j]!r}"


def _heaviest(arm: Arm) -> int:
    """The joint of the heaviest moving link but the first (every joint carries it)."""
    return int(np.argmax(arm.mass[1:])) + 1 if arm.n > 1 else 0


def _perpendicular(u: np.ndarray) -> np.ndarray:
    p = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
    return p / np.linalg.norm(p)


def _mass(arm, j):
    return arm.replace(mass=arm.mass * np.where(np.arange(arm.n) == j, 1.01, 1.0))


def _mass_centre(arm, j):
    c, d = arm.c.copy(), arm.d.copy()
    move = 0.002 * _perpendicular(arm.axes[j])  # 2 mm, off the axis
    c[j] += move
    d[j] -= move
    return arm.replace(c=c, d=d)


def _rotated_inertia(arm, j):
    inertia = arm.inertia.copy()
    # about an axis across the principal ones (a rotation about a symmetry axis is no change)
    moments, axes = np.linalg.eigh(inertia[j])
    R = rotation_matrix(0.2, axes @ np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0))
    inertia[j] = R @ inertia[j] @ R.T
    return arm.replace(inertia=0.5 * (inertia + inertia.transpose(0, 2, 1)))


def _product_sign(arm, j):
    inertia = arm.inertia.copy()
    inertia[j][0, 1] = inertia[j][1, 0] = -inertia[j][0, 1]
    return arm.replace(inertia=inertia)


def _flippable(I: np.ndarray) -> float:
    """|I_xy| relative to the trace, when flipping its sign leaves a physical inertia; else -1."""
    F = I.copy()
    F[0, 1] = F[1, 0] = -I[0, 1]
    a, b, c = np.linalg.eigvalsh(F)
    physical = a >= 0 and a + b >= c
    return abs(I[0, 1]) / np.trace(I) if physical and np.trace(I) > 0 else -1.0


def _largest_product(arm: Arm) -> int:
    """The joint whose link has the largest flippable I_xy (:func:`_flippable`)."""
    return int(np.argmax([_flippable(I) for I in arm.inertia]))


def _axis(arm, j):
    axes = arm.axes.copy()
    axes[j] = -axes[j]
    return arm.replace(axes=axes)


def _centre(arm, j):
    # joint k's centre 5 mm off its axis; the mass centres and other centres stay
    d, c = arm.d.copy(), arm.c.copy()
    move = 0.005 * _perpendicular(arm.axes[j])
    d[j - 1] += move
    c[j] -= move
    return arm.replace(c=c, d=d)


def _gravity(arm, _):
    g = np.asarray(arm.gravity, float)
    norm = np.linalg.norm(g)
    direction = g / norm if norm > 0 else np.array([0.0, 0.0, -1.0])
    return arm.replace(gravity=9.81 * direction)


def _tool(arm, _):
    d = arm.d.copy()
    d[-1] += 0.01 * _perpendicular(arm.hand_axial)  # 1 cm
    return arm.replace(d=d)


def _tiny(arm, j):
    return arm.replace(mass=arm.mass * np.where(np.arange(arm.n) == j, 1 + 1e-13, 1.0))


def generic(arm: Arm) -> bool:
    """An arm on which every perturbation changes something: links of some size, inertias
    with distinct principal moments (a rotation about a symmetry axis is no change) and a
    product of inertia to flip."""
    moments = np.linalg.eigvalsh(arm.inertia)
    distinct = np.diff(moments, axis=1).min(axis=1) > 1e-2 * moments.sum(axis=1)
    products = max(_flippable(I) for I in arm.inertia) > 1e-2
    return bool(np.linalg.norm(arm.b, axis=1).min() > 0.05 and distinct.all() and products)


def _middle(arm: Arm) -> int:
    return max(1, arm.n // 2)


TABLE = [
    Perturbation("mass 1%", "mass", _heaviest, _mass),
    Perturbation("mass centre 2 mm", "mass centre", _heaviest, _mass_centre),
    Perturbation("inertia rotated 0.2 rad", "inertia", _heaviest, _rotated_inertia),
    Perturbation("inertia product sign", "inertia", _largest_product, _product_sign),
    Perturbation("axis flipped", "axis", _middle, _axis),
    Perturbation("joint centre moved 5 mm", "joint centre", _middle, _centre),
    Perturbation("gravity 9.81", "gravity", lambda arm: None, _gravity),
    Perturbation("tool frame moved 1 cm", "tool frame", lambda arm: None, _tool),
]

#: changes below the tolerance: nothing may be named
TINY = Perturbation("mass 1e-13", "", _heaviest, _tiny)

_NUMBER = re.compile(r"-?\d+\.\d+(?:[eE][-+]?\d+)?|-?\d+[eE][-+]?\d+")


def round_file(path: Path, digits: int = 6) -> Path:
    """The file with every decimal number printed with ``digits`` significant digits (what
    MuJoCo's ``mj_saveLastXML`` does), beside it."""
    out = path.with_name(f"{path.stem}-rounded{path.suffix}")
    head, _, body = path.read_text().partition("\n")  # the XML declaration's version stays
    if not head.startswith("<?xml"):
        head, body = "", head + "\n" + body
    rounded = _NUMBER.sub(lambda m: f"{float(m.group()):.{digits}g}", body)
    out.write_text(f"{head}\n{rounded}" if head else rounded)
    return out


def named(lines: list[str]) -> set[tuple[str, str]]:
    """(where, quantity) of each ``zrp diff`` line (``("", "rounding")`` for the rounding
    line); ``cause:`` prefixes (``cause: A vs B: ``) are removed first."""
    out = set()
    for line in lines:
        line = re.sub(r"^cause: [^:]+ vs [^:]+: ", "", line)
        line = re.sub(r"^cause: [^:]+\[[^\]]*\]: ", "", line)
        if line.startswith("rounding:"):
            out.add(("", "rounding"))
            continue
        m = re.match(r"^(joint \d+ '[^']*'|arm): ([a-z ]+):", line)
        if m:
            out.add((m.group(1), m.group(2)))
    return out
