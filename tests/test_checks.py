"""Model plausibility checks: each finding on an arm made to have it, none on a clean arm."""

from __future__ import annotations

import numpy as np
import pytest
from zrp.validation.checks import (
    FAR_FRACTION,
    GYRATION_FACTOR,
    MAX_DENSITY,
    ModelWarning,
    check_arm,
)


def _kinds(arm) -> list[tuple[str, str]]:
    return [(w.link, w.kind) for w in check_arm(arm)]


@pytest.fixture(scope="module")
def clean(puma):
    """The paper's arm with link 4's inertia made physical (1.405 + 0.034 < 1.585 fixed)."""
    inertia = puma.inertia.copy()
    inertia[2] = np.diag([1.405, 1.585, 0.2])
    return puma.replace(inertia=inertia)


def test_clean_arm_has_no_warnings(clean):
    assert check_arm(clean) == []


def test_paper_arm_link_4_violates_triangle_inequality(puma):
    warnings = check_arm(puma)
    assert [(w.link, w.kind) for w in warnings] == [("link 4 (joint 3 'elbow')", "triangle")]
    assert "triangle inequality" in warnings[0].message
    assert str(warnings[0]).startswith("link 4 (joint 3 'elbow'): principal moments")


def test_massless_moving_link(clean):
    mass, inertia = clean.mass.copy(), clean.inertia.copy()
    mass[5], inertia[5] = 0.0, 0.0
    warnings = check_arm(clean.replace(mass=mass, inertia=inertia))
    assert [(w.link, w.kind) for w in warnings] == [("link 7 (joint 6 'wrist_yaw')", "massless")]
    assert "mass matrix is singular" in warnings[0].message


def test_mass_out_of_proportion(clean):
    # link 3 (upper arm, 7.3 kg, 0.23 m): a factor 1000 (grams written as kilograms) makes it
    # heavier than a tungsten block its size
    si = clean.to_si()
    size = max(np.linalg.norm(si.c[1]), np.linalg.norm(si.d[1]))
    assert si.mass[1] * 1000 > MAX_DENSITY * (2 * size) ** 3 > si.mass[1]
    mass, inertia = clean.mass.copy(), clean.inertia.copy()
    mass[1] *= 1000
    inertia[1] *= 1000  # radius of gyration unchanged
    assert _kinds(clean.replace(mass=mass, inertia=inertia)) == [
        ("link 3 (joint 2 'shoulder')", "mass")]


def test_radius_of_gyration_larger_than_link(clean):
    # inertia x 100: radius of gyration x 10, 2.1 in -> 21 in, on link 7, whose size counts
    # as 4.9 in (a tenth of the reach: its joint-centre distances are 3 and 2 in)
    inertia = clean.inertia.copy()
    inertia[5] *= 100
    warnings = check_arm(clean.replace(inertia=inertia))
    assert [(w.link, w.kind) for w in warnings] == [("link 7 (joint 6 'wrist_yaw')", "gyration")]
    radius = np.sqrt(np.linalg.eigvalsh(clean.to_si().inertia[5]).max() * 100
                     / clean.to_si().mass[5])
    assert f"{radius:.3g} m" in warnings[0].message
    assert GYRATION_FACTOR > 1


def test_mass_centre_far_outside_the_arm(clean):
    # moving G_3 by half the arm's reach sideways, d compensating so the joints stay put
    reach = np.linalg.norm(clean.b, axis=1).sum()
    shift = np.array([0.0, 0.0, 0.5 * reach])
    c, d = clean.c.copy(), clean.d.copy()
    c[1] += shift
    d[1] -= shift
    assert 0.5 > FAR_FRACTION
    assert _kinds(clean.replace(c=c, d=d)) == [("link 3 (joint 2 'shoulder')", "mass_centre")]


def test_warning_record_is_plain_data():
    w = ModelWarning("link 2 (joint 1 'a')", "massless", "no mass")
    assert w.to_dict() == {"link": "link 2 (joint 1 'a')", "kind": "massless",
                           "message": "no mass"}
