"""Plausibility checks of an arm's mass data.

Engines agreeing on a model does not make the model physical: vendor files carry massless links,
inertias no rigid body can have and radii of gyration larger than the link. These checks look at
the numbers the way an engineer would and return warnings (never errors: the harness still
compares the engines on the model as written).

Each check's threshold is a named constant below, chosen loose enough that real arms (the
paper's, the UR5's links apart from its wrists, the Panda) pass and a mistake of a factor of
ten or a unit error shows.

>>> from zrp.examples import puma_type
>>> [w.kind for w in check_arm(puma_type())]
['triangle']
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from zrp.arm import _TRIANGLE_RTOL, Arm

# Densest engineering metal (tungsten, 19,300 kg/m^3), rounded up: a link heavier than a solid
# block of it the size of the link is a unit error (grams as kg, inches as metres).
MAX_DENSITY = 20_000.0  # kg/m^3
# A link's radius of gyration about any axis through its mass centre cannot exceed its largest
# distance from that centre; the link's size is at least its joint-centre distances and at
# least this fraction of the arm's reach (wrist links have joint centres that coincide).
MIN_LINK_SIZE_FRACTION = 0.1
# ... and is allowed to exceed that size by this factor (castings, motors sticking out).
GYRATION_FACTOR = 1.5
# A mass centre this far (fraction of the arm's reach) from every link's joint-to-joint segment
# lies outside the arm.
FAR_FRACTION = 0.25
# Below this fraction of the arm's total mass a link counts as massless: it gives the mass
# matrix a (nearly) zero row when it is the last link, and forward dynamics is then undefined.
MASSLESS_FRACTION = 1e-9


@dataclass(frozen=True)
class ModelWarning:
    """A plausibility finding.

    Attributes:
        link: which link, e.g. ``"link 4 (joint 3 'elbow')"`` (link k+1 moves with joint k).
        kind: ``"triangle"``, ``"mass"``, ``"gyration"``, ``"massless"`` or ``"mass_centre"``.
        message: one line for a person, with the numbers.
    """

    link: str
    kind: str
    message: str

    def __str__(self) -> str:
        return f"{self.link}: {self.message}"

    def to_dict(self) -> dict:
        return asdict(self)


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of each point (P, 3) from each segment a-b (S, 3), shape (P, S)."""
    ab = b - a
    length2 = np.einsum("si,si->s", ab, ab)
    ap = points[:, None, :] - a[None, :, :]
    t = np.einsum("psi,si->ps", ap, ab) / np.where(length2 > 0, length2, 1.0)
    t = np.clip(np.where(length2 > 0, t, 0.0), 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=-1)


def check_arm(arm: Arm) -> list[ModelWarning]:
    """Warnings about implausible mass data, in link order.

    Checks (thresholds: the module's constants):

    - ``triangle``: principal moments A + B < C (no rigid body has them);
    - ``massless``: a moving link with (nearly) no mass;
    - ``mass``: a link heavier than a solid tungsten block of its size (at least its radius of
      gyration);
    - ``gyration``: a radius of gyration sqrt(I/m) larger than the link (not checked when all
      joint centres and the hand point coincide);
    - ``mass_centre``: a mass centre far from every link of the arm (not checked when all
      joint centres and the hand point coincide).
    """
    si = arm.to_si()
    n = si.n
    lengths = np.linalg.norm(si.b, axis=1)
    reach = max(float(lengths.sum()), 1e-9)
    total = float(si.mass.sum())
    ends = np.vstack([si.joint_centres, si.hand_point])
    far = _segment_distance(si.mass_centres, ends[:-1], ends[1:]).min(axis=1)
    out: list[ModelWarning] = []
    floor = 1e-3 * si.moment_scale()  # round-off of a point mass's zero moments is no violation
    for j in range(n):
        link = f"link {j + 2} (joint {j + 1} '{si.joint_names[j]}')"
        m = float(si.mass[j])
        moments = np.linalg.eigvalsh(si.inertia[j])
        A, B, C = moments
        size = max(np.linalg.norm(si.c[j]), np.linalg.norm(si.d[j]),
                   MIN_LINK_SIZE_FRACTION * reach)
        if A + B < C - _TRIANGLE_RTOL * max(moments.sum(), floor):
            out.append(ModelWarning(link, "triangle", (
                f"principal moments {A:.4g} + {B:.4g} < {C:.4g} kg m^2 violate the triangle "
                f"inequality; no rigid body has this inertia")))
        if m <= MASSLESS_FRACTION * max(total, 1e-300):
            last = " (the last link: the mass matrix is singular)" if j == n - 1 else ""
            out.append(ModelWarning(link, "massless", (
                f"moving link with mass {m:.3g} kg and principal moments "
                f"{', '.join(f'{x:.3g}' for x in moments)} kg m^2{last}")))
            continue
        radius = float(np.sqrt(max(C, 0.0) / m))
        # The link reaches at least as far from its mass centre as its radius of gyration:
        # a rotor whose tip sits on its joint has no length, but it has a radius.
        extent = max(size, radius)
        block = MAX_DENSITY * (2.0 * extent) ** 3
        if m > block:
            out.append(ModelWarning(link, "mass", (
                f"mass {m:.4g} kg exceeds a solid tungsten block {2 * extent:.3g} m across "
                f"({block:.3g} kg): a unit error?")))
        if lengths.sum() > 0 and radius > GYRATION_FACTOR * size:  # a point arm has no size
            out.append(ModelWarning(link, "gyration", (
                f"radius of gyration {radius:.3g} m (sqrt({C:.4g} kg m^2 / {m:.4g} kg)) is "
                f"larger than the link ({size:.3g} m)")))
        if far[j] > FAR_FRACTION * reach and lengths.sum() > 0:  # a point arm has no outside
            out.append(ModelWarning(link, "mass_centre", (
                f"mass centre {np.round(si.mass_centres[j], 4).tolist()} m is {far[j]:.3g} m "
                f"from the arm (reach {reach:.3g} m)")))
    return out
