"""The engine registry: every engine the harness can compare, by name.

An entry (:class:`EngineSpec`) says what its adapter needs and gives: the library and its pip
distribution (whose installed version is the library's), how to build the adapter on an arm
(``from_arm``: the arm written by zrp's converters) and on a user's file (``from_file``: the
library's own parser, for the formats in ``readers``), the quantities it computes
(:mod:`zrp.validation.quantities`), and its tolerance class: the least relative tolerance its
comparisons are held to where its arithmetic warrants more than the run's, and why.

The runner, the report and ``zrp engines`` read only this table. The built-in engines are below;
others register through the entry-point group ``zrp.engines`` (the entry point is an
:class:`EngineSpec`, or a callable returning one), or are passed to
``zrp.validation.validate(..., engines=[spec, "pinocchio", ...])`` directly.

>>> [s.name for s in builtin()][:3]
['zrp', 'pinocchio', 'mujoco']
>>> get("mujoco").readers["mjcf"]
"MuJoCo's MJCF compiler"
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from importlib import metadata

from .quantities import CHAIN, DERIVATIVES, ROBOT

#: the entry-point group third-party engines register in
ENTRY_POINT_GROUP = "zrp.engines"


@dataclass(frozen=True)
class EngineSpec:
    """One engine of the registry (see the module docstring).

    Attributes:
        name: registry name, also the engine's name in a run (``"drake[ur5.urdf]"``).
        library: the library's own spelling, e.g. ``"MuJoCo"``.
        distribution: pip distribution of the library (its version is reported; not installed
            means the engine is unavailable); None for zrp itself.
        from_arm: ``(arm, *, name, model_name) -> Engine`` on a :class:`zrp.Arm`.
        arm_reader: how ``from_arm`` gets the arm to the library, for the report.
        arm_format: the format ``from_arm`` gives the library (``"urdf"``, ``"mjcf"``).
        from_file: ``(path, *, joint_names, tip_link, base_link, gravity, name, model_name)
            -> Engine`` on a user's file of a format in ``readers`` (``gravity``: base axes, SI,
            or None for the file's own); None when the engine reads no files.
        readers: file format (``"urdf"``, ``"mjcf"``) -> the library's parser that reads it.
        quantities: the quantities it computes on a chain (default: every one of a chain in
            the table but the derivatives, which an engine computes only when listed).
        from_robot: ``(robot, path, *, gravity, name, model_name) -> Engine`` on a whole robot
            (:class:`zrp.Robot` as zrp reads the file, SI; ``path`` the user's file, read with
            the library's own parser); None: the adapter compares chains only, and a
            whole-robot run leaves it out, saying so in its notes and coverage.
        robot_quantities: the quantities it computes on a whole robot (same default rule).
        tolerances: quantity -> least relative tolerance of its comparisons.
        tolerance_note: why those tolerances (stated in the report).
        extra: the pip extra of zrp that installs the library (``pip install 'zrp[drake]'``).
        version: the library's version, when no distribution gives it.
    """

    name: str
    library: str
    distribution: str | None
    from_arm: Callable
    arm_reader: str
    arm_format: str = "urdf"
    from_file: Callable | None = None
    readers: Mapping[str, str] = field(default_factory=dict)
    quantities: tuple[str, ...] = tuple(q for q in CHAIN if q not in DERIVATIVES)
    from_robot: Callable | None = None
    robot_quantities: tuple[str, ...] = tuple(q for q in ROBOT if q not in DERIVATIVES)
    tolerances: Mapping[str, float] = field(default_factory=dict)
    tolerance_note: str = ""
    extra: str | None = None
    version: str | None = None

    def library_version(self) -> str:
        """The installed version (PackageNotFoundError when not installed)."""
        if self.version is not None:
            return self.version
        if self.distribution is None:
            import zrp

            return zrp.__version__
        return metadata.version(self.distribution)

    def reads(self, fmt: str) -> bool:
        """Whether the library parses files of format ``fmt`` itself."""
        return self.from_file is not None and fmt in self.readers

    def tolerance(self, quantity: str, run_tolerance: float) -> float:
        """The relative tolerance of this engine's comparisons on ``quantity``."""
        return max(run_tolerance, self.tolerances.get(quantity, 0.0))


#: MuJoCo differentiates its dynamics by finite differences; see MUJOCO_FD_NOTE
MUJOCO_FD_TOLERANCE = 1e-3
MUJOCO_FD_NOTE = (
    "MuJoCo's derivatives are finite differences (mjd_inverseFD one-sided, mjd_transitionFD "
    "centred, step 1e-6): truncation error ~1e-6 of the second derivatives, which can exceed "
    "the first by 100 (1.4e-4 seen on random arms), and round-off amplified by 1/step, so "
    "they are held to 1e-3, not to the run's tolerance")


def _lazy(target: str) -> Callable:
    """``"module:function"`` called on first use: the library is imported only when built."""
    module, func = target.split(":")

    def call(*args, **kwargs):
        return getattr(importlib.import_module(module), func)(*args, **kwargs)

    call.__name__ = func
    call.__qualname__ = target
    return call


def _zrp(arm, *, name: str, model_name: str):
    from .zrp_engine import ZrpEngine

    return ZrpEngine(arm, name=name, model=model_name)


def _zrp_paper(arm, *, name: str, model_name: str):
    from .zrp_engine import ZrpPaperEngine

    return ZrpPaperEngine(arm, name=name, model=model_name)


def _zrp_robot(robot, path, *, gravity, name: str, model_name: str):
    from .zrp_engine import ZrpRobotEngine

    return ZrpRobotEngine(robot, name=name, model=model_name)


def _zrp_paper_robot(robot, path, *, gravity, name: str, model_name: str):
    from .zrp_engine import ZrpPaperRobotEngine

    return ZrpPaperRobotEngine(robot, name=name, model=model_name)


def builtin() -> list[EngineSpec]:
    """The engines shipped with zrp, in report order."""
    return [
        EngineSpec(
            "zrp", "zrp", None, _zrp, "zrp's own algorithms on the arm, converted to SI",
            quantities=CHAIN, from_robot=_zrp_robot),
        EngineSpec(
            "pinocchio", "Pinocchio", "pin", _lazy("zrp.validation.pinocchio_engine:from_arm"),
            "zrp.converters.to_urdf, then pinocchio.buildModelFromXML",
            from_file=_lazy("zrp.validation.pinocchio_engine:from_file"),
            readers={"urdf": "pinocchio.buildModelFromUrdf",
                     "mjcf": "pinocchio.buildModelFromMJCF"},
            quantities=CHAIN,
            from_robot=_lazy("zrp.validation.pinocchio_engine:from_robot")),
        EngineSpec(
            "mujoco", "MuJoCo", "mujoco", _lazy("zrp.validation.mujoco_engine:from_arm"),
            "zrp.converters.to_mjcf, then MuJoCo's compiler (exact inertias restored)", "mjcf",
            from_file=_lazy("zrp.validation.mujoco_engine:from_file"),
            readers={"urdf": "MuJoCo's URDF importer", "mjcf": "MuJoCo's MJCF compiler"},
            quantities=CHAIN,
            from_robot=_lazy("zrp.validation.mujoco_engine:from_robot"),
            tolerances={q: MUJOCO_FD_TOLERANCE for q in DERIVATIVES},
            tolerance_note=MUJOCO_FD_NOTE),
        EngineSpec(
            "drake", "Drake", "drake", _lazy("zrp.validation.drake_engine:from_arm"),
            "zrp.converters.to_urdf, then Drake's URDF parser (exact inertias in its context)",
            from_file=_lazy("zrp.validation.drake_engine:from_file"),
            readers={"urdf": "Drake's URDF parser", "mjcf": "Drake's MJCF parser"},
            from_robot=_lazy("zrp.validation.drake_engine:from_robot"),
            extra="drake"),
        EngineSpec(
            "idyntree", "iDynTree", "idyntree", _lazy("zrp.validation.idyntree_engine:from_arm"),
            "zrp.converters.to_urdf, then iDynTree's URDF parser",
            from_file=_lazy("zrp.validation.idyntree_engine:from_file"),
            readers={"urdf": "iDynTree's URDF parser (loadReducedModelFromString)"},
            extra="idyntree"),
        EngineSpec(
            "pybullet", "PyBullet", "pybullet", _lazy("zrp.validation.pybullet_engine:from_arm"),
            "zrp.converters.to_urdf, then pybullet.loadURDF",
            from_file=_lazy("zrp.validation.pybullet_engine:from_file"),
            readers={"urdf": "pybullet.loadURDF (URDF_USE_INERTIA_FROM_FILE)"},
            tolerances={**dict.fromkeys(("inverse_dynamics", "forward_dynamics", "mass_matrix",
                                         "bias_forces"), 1e-8),
                        "hand_pose": 1e-6, "hand_jacobian": 1e-8},
            tolerance_note="Bullet keeps each link's inertia as principal moments in a rotated "
                           "frame, whose eigen-decomposition costs about 1e-10 relative; "
                           "forward dynamics is a difference quotient of one step; "
                           "getLinkState reports link poses in single precision (6e-8 "
                           "relative per entry)",
            extra="pybullet"),
        # the paper's direct dynamics (eqs 39-44 and LDL^T), which "zrp" computes by other
        # recursions: compared in every run, as zrp itself, with no library to install
        EngineSpec(
            "zrp-paper", "zrp", None, _zrp_paper,
            "the paper's method on the arm, converted to SI: H and C + g by eqs 39-44 "
            "(zrp.mass_matrix_and_bias), qdd by the LDL^T solve of H "
            "(zrp.forward_dynamics, method=\"paper\")",
            quantities=("forward_dynamics", "mass_matrix", "bias_forces"),
            # on a robot the paper's method is its qdd; H is zrp's, the weight qdd is judged by
            from_robot=_zrp_paper_robot, robot_quantities=("forward_dynamics", "mass_matrix")),
    ]


def _entry_points() -> tuple[list[EngineSpec], dict[str, str]]:
    """Engines registered in :data:`ENTRY_POINT_GROUP`, and entry points that failed to load
    (name -> why)."""
    specs, broken = [], {}
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        try:
            obj = ep.load()
            spec = obj if isinstance(obj, EngineSpec) else obj()
            if not isinstance(spec, EngineSpec):
                raise TypeError(f"{ep.value} gives a {type(spec).__name__}, not an EngineSpec")
        except Exception as exc:  # a broken plug-in is reported, not fatal to the others
            broken[ep.name] = f"its entry point {ep.value!r} failed to load: {exc}"
            continue
        specs.append(spec)
    return specs, broken


def engines() -> tuple[list[EngineSpec], dict[str, str]]:
    """Every registered engine, built-in first, and every one that cannot be used here
    (name -> why: not installed, or a broken entry point)."""
    specs = builtin()
    plugged, broken = _entry_points()
    names = {s.name for s in specs}
    for s in plugged:
        if s.name in names:
            broken[s.name] = (f"an entry point in {ENTRY_POINT_GROUP!r} registers a second "
                              f"engine named {s.name!r}; it is not used")
            continue
        names.add(s.name)
        specs.append(s)
    usable = []
    for s in specs:
        try:
            s.library_version()
        except metadata.PackageNotFoundError:
            hint = f"pip install 'zrp[{s.extra}]'" if s.extra else f"pip install {s.distribution}"
            broken[s.name] = f"{s.library} is not installed ({hint})"
            continue
        usable.append(s)
    return usable, broken


def get(name: str) -> EngineSpec:
    """The usable engine ``name`` (ValueError naming the usable ones, or why it is not)."""
    return select([name])[0]


def select(requested: Iterable[str | EngineSpec]) -> list[EngineSpec]:
    """The engines of a run, in the given order: registry names or :class:`EngineSpec` objects
    (an engine that is not registered at all, passed through the Python API).

    Raises:
        ValueError: a name that is unknown, not usable here or given twice (naming it and why).
    """
    usable, broken = engines()
    by_name = {s.name: s for s in usable}
    out: list[EngineSpec] = []
    for r in requested:
        if isinstance(r, EngineSpec):
            spec = r
        elif r in by_name:
            spec = by_name[r]
        elif r in broken:
            raise ValueError(f"engine {r!r} cannot be used: {broken[r]}")
        else:
            raise ValueError(f"unknown engine {r!r}; registered: "
                             + ", ".join([*by_name, *broken]))
        if any(s.name == spec.name for s in out):
            raise ValueError(f"engine {spec.name!r} requested twice")
        out.append(spec)
    if not out:
        raise ValueError("no engines requested")
    return out
