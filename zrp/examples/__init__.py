"""Arms shipped with zrp."""

from __future__ import annotations

import warnings
from importlib import resources
from pathlib import Path

from ..arm import Arm
from ..errors import NonPhysicalInertiaWarning


def path(name: str = "puma_type") -> Path:
    """Path of a shipped example file (``zrp/examples/<name>.toml``)."""
    return Path(str(resources.files(__package__) / f"{name}.toml"))


def puma_type(*, quiet: bool = True) -> Arm:
    """The paper's PUMA-type arm (Tables 1 and 2), inches and lbf, exactly as printed.

    Link 4's inertia violates the triangle inequality (as printed in Table 2); with
    ``quiet=False`` the :class:`zrp.NonPhysicalInertiaWarning` is shown.

    >>> arm = puma_type()
    >>> arm.n, arm.hand_point.tolist()
    (6, [17.0, 10.0, -22.0])
    """
    from ..io import load

    with warnings.catch_warnings():
        if quiet:
            warnings.simplefilter("ignore", NonPhysicalInertiaWarning)
        return load(path("puma_type"))
