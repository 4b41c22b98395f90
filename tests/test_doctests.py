"""Every `>>>` example in the docstrings runs and prints what it says."""

from __future__ import annotations

import doctest
import importlib
import pkgutil
import warnings

import pytest

PACKAGES = ("zrp", "zrp.converters", "zrp.validation")


def _modules() -> list[str]:
    names = []
    for package in PACKAGES:
        module = importlib.import_module(package)
        names.append(package)
        names += [f"{package}.{m.name}" for m in pkgutil.iter_modules(module.__path__)]
    return names


def _examples(name: str) -> int:
    tests = doctest.DocTestFinder().find(importlib.import_module(name))
    return sum(len(t.examples) for t in tests)


WITH_EXAMPLES = [name for name in _modules() if _examples(name)]


@pytest.mark.parametrize("name", WITH_EXAMPLES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the paper's arm warns about link 4 as it loads
        flags = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
        result = doctest.testmod(module, optionflags=flags)
    assert result.attempted > 0
    assert result.failed == 0, f"{name}: {result.failed} of {result.attempted} examples failed"


def test_the_public_algorithms_have_examples():
    for name in ("zrp", "zrp.kinematics", "zrp.jacobian", "zrp.ik", "zrp.inverse_dynamics",
                 "zrp.direct_dynamics", "zrp.simulate", "zrp.trajectory", "zrp.converters"):
        assert name in WITH_EXAMPLES, name
