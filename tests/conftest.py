"""Shared test settings: reproducible hypothesis profiles and the paper's arm."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

sys.path.insert(0, str(Path(__file__).parent))  # test helpers such as pin_direct

# Fixed, reproducible property tests: derandomized (same examples every run), no deadline
# (numba compiles on first call). "default" keeps the suite fast; "sweep" is the long one.
_COMMON = dict(
    derandomize=True,
    deadline=None,
    print_blob=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                           HealthCheck.filter_too_much],
)
settings.register_profile("default", max_examples=50, **_COMMON)
settings.register_profile("sweep", max_examples=2000, **_COMMON)
settings.load_profile(os.environ.get("ZRP_HYPOTHESIS_PROFILE", "default"))


@pytest.fixture(scope="session")
def puma():
    """The paper's arm (Tables 1 and 2), inches and lbf."""
    from zrp.examples import puma_type

    return puma_type()


@pytest.fixture(scope="session")
def massless_hand(puma):
    """The paper's arm with a massless hand link: H is singular, eq 39 has no solution."""
    import zrp

    mass = puma.mass.copy()
    inertia = puma.inertia.copy()
    mass[-1] = 0.0
    inertia[-1] = 0.0
    return zrp.Arm(axes=puma.axes, c=puma.c, d=puma.d, mass=mass, inertia=inertia,
                   prismatic=puma.prismatic, source="massless.toml")


# pytester: the pytest plugin is tested by running pytest on a temporary project
pytest_plugins = ["pytester"]
