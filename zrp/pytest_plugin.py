"""The pytest plugin of zrp (registered through the ``pytest11`` entry point on install).

Fixtures:

- ``zrp_agree``: :func:`zrp.testing.assert_dynamics_agree`, writing the test's HTML report into
  ``DIR/<test name>/`` when pytest runs with ``--zrp-report DIR``;
- ``zrp_report_dir``: that directory for the test (None without ``--zrp-report``).

Option: ``--zrp-report DIR``, a report per test that calls ``zrp_agree`` (a second call in the
same test writes ``<test name>-2``, and so on).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("zrp", "zrp: engines agreeing on robot descriptions")
    group.addoption("--zrp-report", metavar="DIR", default=None,
                    help="write the HTML report of each test's zrp comparison into DIR/<test>/")


def pytest_report_header(config: pytest.Config) -> str | None:
    folder = config.getoption("zrp_report")
    return f"zrp: reports in {folder}" if folder else None


@pytest.fixture
def zrp_report_dir(request: pytest.FixtureRequest) -> Path | None:
    """This test's report directory under ``--zrp-report DIR``, or None."""
    folder = request.config.getoption("zrp_report")
    if not folder:
        return None
    name = re.sub(r"[^A-Za-z0-9_.-]+", "-", request.node.name).strip("-") or "test"
    return Path(folder) / name


@pytest.fixture
def zrp_agree(zrp_report_dir):
    """:func:`zrp.testing.assert_dynamics_agree`, reporting into :func:`zrp_report_dir`."""
    from zrp.testing import assert_dynamics_agree

    calls = []

    def agree(*models, **kw):
        __tracebackhide__ = True
        if zrp_report_dir is not None and "report" not in kw:
            calls.append(None)
            n = len(calls)
            kw["report"] = zrp_report_dir.with_name(
                zrp_report_dir.name + (f"-{n}" if n > 1 else ""))
        return assert_dynamics_agree(*models, **kw)

    return agree
