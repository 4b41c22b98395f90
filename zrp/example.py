"""The paper's worked example (section 3): the PUMA-type arm on its circular hand trajectory.

Steps, as in the paper:

1. the hand motion at each time: pose, velocity and acceleration (eqs 30-38,
   :func:`zrp.hand_trajectory`);
2. joint values by inverse kinematics, starting from the branch nearest the zero position
   (there are eight at t = 0) and followed continuously (:func:`zrp.follow_path`);
3. joint rates and accelerations from eqs 4a and 4b (:func:`zrp.joint_rates`,
   :func:`zrp.joint_accelerations`);
4. the actuator torques by inverse dynamics (eqs 18-29, :func:`zrp.inverse_dynamics`).

``zrp example --out DIR`` writes ``DIR/trajectory.csv`` and the paper's Figures 5 to 8.
What the paper reports, and :mod:`tests.test_example` asserts: q4 makes a full turn while the
other joints return to their start; q3 does not change at all (the wrist centre stays at a
fixed distance from joint 2); the torques at t = 0 and t = 9 s are the static ones; joints 2
and 3 carry most of the gravity load.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .arm import Arm
from .errors import StateError
from .ik import follow_path, inverse_kinematics_branches, joint_accelerations, joint_rates
from .trajectory import T_END, T_START, HandTrajectory, hand_trajectory

#: time step of the paper's figures and of trajectory.csv, s
DT = 0.01
#: file names written by ``zrp example``
CSV_NAME = "trajectory.csv"
FIGURES = {
    "fig5_joint_values.png": ("q", "Figure 5: joint values", "q_{k}", "joint value (rad)"),
    "fig6_joint_rates.png": ("qd", "Figure 6: joint rates", r"\dot q_{k}", "joint rate (rad/s)"),
    "fig7_joint_accelerations.png": (
        "qdd", "Figure 7: joint accelerations", r"\ddot q_{k}", "joint acceleration (rad/s$^2$)"),
    "fig8_joint_torques.png": ("tau", "Figure 8: joint torques", r"\tau_{k}", "torque (lbf in)"),
}
# Samples at t = k dt are recomputed as k * dt; t_end must be a whole number of steps to this
# relative tolerance (so that 9.0 / 0.01 counts as 900 steps despite round-off).
_STEP_RTOL = 1e-9
# The path is solved sample by sample (~1 ms each): a million steps is already a long run.
_MAX_STEPS = 1_000_000


@dataclass(frozen=True)
class WorkedExample:
    """The worked example's results at times ``t`` (shape ``(T,)``), joints in columns.

    Attributes:
        arm: the paper's arm (inches, lbf).
        t: times, s, ``(T,)``.
        path: the hand trajectory at ``t``.
        q, qd, qdd: joint values (rad), rates (rad/s), accelerations (rad/s^2), ``(T, 6)``.
        tau: actuator torques, lbf in, ``(T, 6)``.
        branches: the inverse-kinematics branches at t = 0, nearest the zero position first.
    """

    arm: Arm
    t: np.ndarray
    path: HandTrajectory
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    branches: np.ndarray


def sample_times(dt: float = DT, t_end: float = T_END) -> np.ndarray:
    """Times 0, dt, 2 dt, ..., t_end (t_end a whole number of steps, at most 9 s)."""
    try:
        dt, t_end = float(dt), float(t_end)
    except (TypeError, ValueError):
        raise StateError(f"dt and t_end must be numbers, got {dt!r} and {t_end!r}") from None
    if not (np.isfinite(dt) and dt > 0):
        raise StateError(f"dt: must be a positive number of seconds, got {dt!r}")
    if not (np.isfinite(t_end) and T_START < t_end <= T_END):
        raise StateError(f"t_end: must be in ({T_START:g}, {T_END:g}] s, got {t_end!r}")
    steps = round(t_end / dt)
    if steps < 1 or abs(steps * dt - t_end) > _STEP_RTOL * t_end:
        raise StateError(f"t_end = {t_end:g} s is not a whole number of steps dt = {dt:g} s")
    if steps > _MAX_STEPS:
        raise StateError(f"dt = {dt:g} s gives {steps} steps; at most {_MAX_STEPS} are allowed")
    return np.minimum(np.arange(steps + 1) * dt, t_end)


def worked_example(dt: float = DT, t_end: float = T_END) -> WorkedExample:
    """Compute the worked example: q, qd, qdd along the path and the torques.

    Args:
        dt: time step, s.
        t_end: end time, s (the trajectory ends at 9 s).

    Returns:
        A :class:`WorkedExample`.

    Raises:
        StateError: a bad dt or t_end.
        IKError: a trajectory point is unreachable (cannot happen for the paper's data).
    """
    from .examples import puma_type
    from .inverse_dynamics import inverse_dynamics  # = zrp.inverse_dynamics

    arm = puma_type()
    t = sample_times(dt, t_end)
    path = hand_trajectory(t)
    # the eight branches at t = 0; start from the one nearest the zero position
    branches = inverse_kinematics_branches(arm, path.R[0], path.p[0])
    q = follow_path(arm, path, branches[0])
    # J qd = (v_h, omega_h)   (eq 4a)
    qd = joint_rates(arm, q, path.v, path.omega)
    # J qdd = (a_h, alpha_h) - Jdot qd   (eq 4b)
    qdd = joint_accelerations(arm, q, qd, path.a, path.alpha)
    tau = inverse_dynamics(arm, q, qd, qdd)
    return WorkedExample(arm, t, path, q, qd, qdd, np.asarray(tau, dtype=float), branches)


def csv_text(result: WorkedExample) -> str:
    """``t,q1..q6,qd1..qd6,qdd1..qdd6,tau1..tau6``, one row per time, full precision."""
    n = result.q.shape[1]
    header = ",".join(
        ["t"] + [f"{name}{k}" for name in ("q", "qd", "qdd", "tau") for k in range(1, n + 1)]
    )
    # + 0.0 turns -0.0 (e.g. rates of exactly zero at rest) into 0
    table = np.column_stack([result.t, result.q, result.qd, result.qdd, result.tau]) + 0.0
    buf = io.StringIO()
    np.savetxt(buf, table, delimiter=",", fmt="%.17g", header=header, comments="")
    return buf.getvalue()


def figure_png(result: WorkedExample, field: str, title: str, symbol: str, ylabel: str) -> bytes:
    """One of Figures 5 to 8 as PNG bytes: (a) joints 1-3 and (b) joints 4-6, as the paper."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    values = getattr(result, field)
    n = values.shape[1]
    fig = Figure(figsize=(8, 6.5), layout="constrained")
    FigureCanvasAgg(fig)
    halves = [range(0, min(3, n)), range(3, n)] if n > 3 else [range(n)]
    axes = fig.subplots(len(halves), 1, sharex=True, squeeze=False)[:, 0]
    for part, (ax, joints) in enumerate(zip(axes, halves, strict=True)):
        for j in joints:
            label = f"${symbol.replace('{k}', '{' + str(j + 1) + '}')}$"
            ax.plot(result.t, values[:, j], label=label)
        ax.set_ylabel(ylabel)
        ax.set_title(f"({'ab'[part]}) joints {joints[0] + 1}-{joints[-1] + 1}", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best")
    axes[-1].set_xlabel("time t (s)")
    fig.suptitle(f"{title}, PUMA-type arm on the circular hand trajectory (eqs 30-38)")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return buf.getvalue()


def _prepare_out_dir(out: str) -> tuple[Path, Path | None]:
    """Make sure ``out`` is a writable directory, creating it if it is missing.

    Writability is probed by creating and removing a file: permission bits do not tell for
    root or on read-only mounts.

    Returns:
        The directory, and the topmost directory this call created (None if ``out``
        existed), for :func:`_remove_created` when a later step fails.

    Raises:
        zrp.cli.BadInput: ``out`` is a file, under a file, or not writable.
    """
    from .cli import BadInput

    path = Path(out)
    if path.exists() and not path.is_dir():
        raise BadInput(f"--out {out}: exists and is not a directory")
    created = None
    if not path.exists():
        top = path.absolute()
        while not top.parent.exists():
            top = top.parent
        if not top.parent.is_dir():
            raise BadInput(f"--out {out}: {top.parent} is not a directory")
        try:
            path.mkdir(parents=True)
        except OSError as exc:
            raise BadInput(f"--out {out}: cannot create it ({exc.strerror or exc})") from None
        created = top
    probe = path / f".zrp-write-test.{os.getpid()}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        _remove_created(path, created)
        raise BadInput(f"--out {out}: not writable ({exc.strerror or exc})") from None
    return path, created


def _remove_created(path: Path, created: Path | None) -> None:
    """Remove the (empty) directories from ``path`` up to ``created``, if this run made them."""
    if created is None:
        return
    d = path.absolute()
    while True:
        try:
            d.rmdir()
        except OSError:
            return
        if d == created or d.parent == d:
            return
        d = d.parent


def write_outputs(result: WorkedExample, out: Path) -> list[Path]:
    """Write the CSV and the figures into ``out`` (created if missing), all or nothing.

    Everything is rendered in memory first, then placed by :func:`zrp.files.write_files`
    (temporary names, renames with interrupts held back, put back on a failure); if that fails
    and this call created ``out``, ``out`` is removed again, so no partial output is left.
    """
    from .files import write_files

    files = {CSV_NAME: csv_text(result).encode()}
    for name, spec in FIGURES.items():
        files[name] = figure_png(result, *spec)
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    try:
        return write_files(out, files)
    except BaseException:
        if created:
            try:
                out.rmdir()
            except OSError:
                pass
        raise


def example_command(args) -> int:
    """``zrp example --out DIR``: write trajectory.csv and Figures 5-8 into DIR."""
    out, created = _prepare_out_dir(args.out)
    try:
        paths = write_outputs(worked_example(), out)
    except BaseException:
        _remove_created(out, created)
        raise
    for path in paths:
        print(path)
    return 0
