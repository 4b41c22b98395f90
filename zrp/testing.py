"""Testing helpers for robot-description repositories: do zrp and the engines agree on my files?

One test file in a repository of URDF, MJCF or ZRP files is enough::

    from zrp.testing import assert_dynamics_agree

    def test_urdf_and_mjcf_describe_the_same_arm():
        assert_dynamics_agree("arm.urdf", "arm.xml", tip_link="tool0")

It runs :func:`zrp.validation.validate` (every engine on every model, the same random states) and
raises an AssertionError whose message is the digest ``zrp validate`` prints: one line per
quantity, then each disagreeing quantity with its worst engine pair and state, and the verdict.
With the pytest plugin (:mod:`zrp.pytest_plugin`, installed with zrp) the fixture ``zrp_agree``
is the same function, writing each test's HTML report under ``pytest --zrp-report DIR``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path


def assert_dynamics_agree(
    *models,
    states: int = 1000,
    tolerance: float = 1e-9,
    engines: Sequence[str] | None = None,
    base_link: str | None = None,
    tip_link: str | None = None,
    seed: int = 0,
    report: str | Path | None = None,
):
    """Assert that zrp, Pinocchio and MuJoCo agree on ``models`` (descriptions of one arm).

    Args:
        models: what :func:`zrp.validation.validate` takes: paths to ZRP, URDF or MJCF files,
            :class:`zrp.validation.ModelFile`, :class:`zrp.Arm` objects; none: the paper's arm.
        states: random states (the run takes about a second per thousand on a 6-joint arm).
        tolerance: relative tolerance (:mod:`zrp.validation.compare`).
        engines: the engines to compare, by registry name (``"zrp"``, ``"pinocchio"``,
            ``"mujoco"``, :mod:`zrp.validation.registry`); None: every one installed.
        base_link, tip_link: URDF/MJCF: the chain's ends (default: the importer's).
        seed: seed of the states.
        report: a directory to write the HTML report and ``run.json`` as (replaced whole,
            :func:`zrp.validation.report.write_report`); None: none.

    Returns:
        The :class:`zrp.validation.ValidationRun`, when every comparison agrees and every expected
        one was made.

    Raises:
        AssertionError: some engine pair disagrees, a round trip failed or a comparison is
            missing; the message is the digest (module docstring).
        zrp.ModelError: a model that cannot be read.
    """
    __tracebackhide__ = True  # pytest shows the caller's line, not this function's
    from zrp.validation.cli import causes, digest, failure_lines, verdict_lines
    from zrp.validation.report import write_report
    from zrp.validation.run import validate

    run = validate(list(models), states=states, seed=seed, tolerance=tolerance, progress=False,
                   base_link=base_link, tip_link=tip_link, worked=False, engines=engines)
    if report is not None:
        index = write_report(run, report)
    if run.exit_code != 0:
        lines = [*causes(run), digest(run), *failure_lines(run)]
        if report is not None:
            lines.append(f"report: {index}")
        raise AssertionError("\n".join([*lines, *verdict_lines(run)]))
    return run
