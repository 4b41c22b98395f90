"""File formats by suffix: the one table every command and :func:`zrp.load` / :func:`zrp.save`
read.

=======  ======================  ==========================================================
format   suffixes                read by (a chain; the whole model) / written by
=======  ======================  ==========================================================
zrp      ``.toml``               :func:`read_toml`; :func:`zrp.io.load` / :func:`zrp.io.dumps`
urdf     ``.urdf``               ``zrp.converters.urdf.import_urdf``; ``load_urdf`` /
                                 ``zrp.converters.to_urdf``; a robot: ``robot_to_urdf``
mjcf     ``.xml``, ``.mjcf``     ``zrp.converters.mjcf.import_mjcf``; ``load_mjcf`` /
                                 ``zrp.converters.to_mjcf``; a robot: ``robot_to_mjcf``
=======  ======================  ==========================================================

URDF and MJCF describe trees of links: their chain readers take the chain's ``base_link`` and
``tip_link`` (bodies in MJCF) and say which chain they took (a ``zrp.converters.Chain``); they are
written in SI. A ZRP file is one chain, unless it is in the tree form (:mod:`zrp.io`). The
model readers give the whole model (:func:`load`): a :class:`zrp.Robot`, or an :class:`zrp.Arm`
where the file is one serial chain on a fixed base. Adding a format is one entry here and its
readers and writer.

>>> import zrp
>>> zrp.load(zrp.examples.path()).n                  # the paper's arm, by suffix
6
>>> of("robot.URDF").name, of("arm.mjcf").title
('urdf', 'MJCF')
"""

from __future__ import annotations

import contextlib
import importlib
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

from .arm import Arm
from .errors import ModelError, NonPhysicalInertiaWarning, one_line
from .robot import Robot


@dataclass(frozen=True)
class FileFormat:
    """One file format (see the module docstring).

    Attributes:
        name: ``"zrp"``, ``"urdf"`` or ``"mjcf"``.
        title: how it is spelled for people.
        suffixes: file suffixes, lower case, the first the one written by default.
        reader: ``"module:function"``, ``(path, *, base_link, tip_link) -> (Arm, Chain | None)``.
        writer: ``"module:function"``, ``arm -> text``.
        chains: whether every file of the format is a tree that base and tip links choose a
            chain of.
        model_reader: ``"module:function"``, ``(path, *, floating_base) -> Arm | Robot``: the
            whole model (:func:`load`).
        robot_writer: ``"module:function"``, ``(robot, *, directory) -> text``: a whole
            :class:`zrp.Robot` (``directory``: where the file goes, which mesh paths are
            relative to); empty: the format writes robots with ``writer``.
        shapes: whether the format holds a robot's geometry (:class:`zrp.robot.Geom`) and
            mimic joints.
        robot_reader: ``"module:function"``, ``(path, *, floating_base) -> Robot``: the whole
            tree as a robot even where it is one chain; empty: ``model_reader``.
    """

    name: str
    title: str
    suffixes: tuple[str, ...]
    reader: str
    writer: str
    chains: bool
    model_reader: str
    robot_writer: str = ""
    shapes: bool = False
    robot_reader: str = ""

    def read(self, path: Path, base_link: str | None = None, tip_link: str | None = None):
        """``(arm, chain)`` from ``path`` (chain None for a format without chains, whose one
        chain's ends, if given, must be the file's own names)."""
        if self.chains:
            return _call(self.reader)(path, base_link=base_link, tip_link=tip_link)
        arm, chain = _call(self.reader)(path, base_link=base_link, tip_link=tip_link)
        if chain is not None:  # a tree file: the chain it took
            return arm, chain
        for what, given, own in (("base", base_link, arm.base_link),
                                 ("tip", tip_link, arm.tip_link)):
            if given is not None and given != own:
                raise ModelError(f"{path}: a {self.title} file is one chain, from "
                                 f"{arm.base_link!r} to {arm.tip_link!r}; it has no {what} "
                                 f"link {given!r}")
        return arm, chain

    def dumps(self, arm: Arm | Robot, directory: str | None = None) -> str:
        """The arm or robot as text of this format (``directory``: where the file goes)."""
        if isinstance(arm, Robot) and self.robot_writer:
            return _call(self.robot_writer)(arm, directory=directory)
        return _call(self.writer)(arm)


def _call(target: str):
    module, func = target.split(":")
    return getattr(importlib.import_module(module), func)


def read_toml(path: Path, *, base_link: str | None = None, tip_link: str | None = None):
    """The ZRP TOML chain reader in the table's form: ``(arm, None)`` for a file in the serial
    form, the chain from ``base_link`` to ``tip_link`` and its ``Chain`` for the tree form."""
    from .io import load as load_toml

    model = load_toml(path)
    if isinstance(model, Robot):
        from .converters.tree import chain_from_robot

        return chain_from_robot(model, base=base_link, tip=tip_link)
    return model, None


def load_toml(path: Path, *, floating_base: bool = False) -> Arm | Robot:
    """The ZRP TOML model reader: the file's arm or robot; ``floating_base`` frees its base."""
    from .io import load as load_file

    model = load_file(path)
    if floating_base:
        model = (model if isinstance(model, Robot) else Robot.from_arm(model)).replace(
            floating=True)
    return model


#: every format, in the order they are listed to users
FORMATS: tuple[FileFormat, ...] = (
    FileFormat("zrp", "ZRP", (".toml",), "zrp.formats:read_toml", "zrp.io:dumps", False,
               "zrp.formats:load_toml"),
    FileFormat("urdf", "URDF", (".urdf",), "zrp.converters.urdf:import_urdf",
               "zrp.converters.urdf:to_urdf", True, "zrp.converters.urdf:load_urdf",
               "zrp.converters.urdf:robot_to_urdf", True, "zrp.converters.urdf:robot_from_urdf"),
    FileFormat("mjcf", "MJCF", (".xml", ".mjcf"), "zrp.converters.mjcf:import_mjcf",
               "zrp.converters.mjcf:to_mjcf", True, "zrp.converters.mjcf:load_mjcf",
               "zrp.converters.mjcf:robot_to_mjcf", True, "zrp.converters.mjcf:read_robot_mjcf"),
)

#: suffix -> format
BY_SUFFIX: dict[str, FileFormat] = {s: f for f in FORMATS for s in f.suffixes}


def suffixes() -> str:
    """The valid suffixes, for messages: ``".toml, .urdf, .xml, .mjcf"``."""
    return ", ".join(BY_SUFFIX)


def of(path: str | os.PathLike) -> FileFormat:
    """The format of a file, by its suffix (any case).

    Raises:
        ModelError: an unknown suffix, naming the valid ones.
    """
    path = Path(path)
    fmt = BY_SUFFIX.get(path.suffix.lower())
    if fmt is None:
        raise ModelError(f"{path}: unknown file type {path.suffix or '(none)'!r}; valid: "
                         f"{suffixes()}")
    return fmt


def named(name: str) -> FileFormat:
    """The format called ``name`` (``"zrp"``, ``"urdf"``, ``"mjcf"``)."""
    for f in FORMATS:
        if f.name == name:
            return f
    raise ModelError(f"unknown format {name!r}; valid: {', '.join(f.name for f in FORMATS)}")


#: separates a model file from its chain on the command line: ``arm.urdf::base_link..tool0``
CHAIN_SEPARATOR = "::"


def split_chain(argument: str | os.PathLike) -> tuple[Path, str | None, str | None]:
    """A model argument ``PATH`` or ``PATH::BASE..TIP`` -> (path, base, tip).

    Either end may be left out (``PATH::..tool0``, ``PATH::base_link..``): the importer's
    default, or the command's ``--base-link``/``--tip-link``.

    >>> split_chain("ur10_robot.urdf::base_link..tool0")
    (PosixPath('ur10_robot.urdf'), 'base_link', 'tool0')
    >>> split_chain("panda.xml::..hand")
    (PosixPath('panda.xml'), None, 'hand')

    Raises:
        ModelError: a chain without ``..``.
    """
    text = os.fspath(argument)
    if CHAIN_SEPARATOR not in text:
        return Path(text), None, None
    path, chain = text.rsplit(CHAIN_SEPARATOR, 1)
    if ".." not in chain:
        raise ModelError(f"{text}: a model's chain is written PATH::BASE..TIP (either end may "
                         f"be left out), got {chain!r}")
    base, tip = chain.split("..", 1)
    return Path(path), base or None, tip or None


def read(path: str | os.PathLike, *, base_link: str | None = None,
         tip_link: str | None = None, strict: bool = False):
    """``(arm, chain)`` from a file of any format (chain: the ``zrp.converters.Chain`` a URDF or
    MJCF import took, None for ZRP files), by the one chain rule of every command:

    1. the ends a ``PATH::BASE..TIP`` argument gives (:func:`split_chain`), else
    2. ``base_link``/``tip_link`` (a command's ``--base-link``/``--tip-link``), else
    3. the file's own: a URDF's root link, an MJCF's world body, and the only leaf below.

    No built-in table is consulted (a known robot's ends are defaults of ``--robot NAME``
    only), so a file means the same chain wherever it lies. A ZRP file is one chain: ends
    given for it must be its own names (``base_link``, ``tip_link``).

    Args:
        path: the file (``PATH::BASE..TIP``: with its chain); its suffix says the format.
        base_link, tip_link: the chain's first and last link (body), unless ``path`` gives
            them.
        strict: refuse an inertia violating the triangle inequality (ModelError) instead of
            warning (:class:`zrp.NonPhysicalInertiaWarning`).

    Raises:
        ModelError: unknown suffix, missing file, ends a ZRP file does not have, or whatever
            the reader refuses.
    """
    path, base, tip = split_chain(path)
    base_link = base if base is not None else base_link
    tip_link = tip if tip is not None else tip_link
    fmt = _existing(path)
    with _strictly(strict):
        return fmt.read(path, base_link, tip_link)


def _existing(path: Path) -> FileFormat:
    """The format of a file that must exist (zrp's TOML reader says so itself)."""
    fmt = of(path)
    if fmt.chains and not path.is_file():
        raise ModelError(f"{path}: no such file")
    return fmt


@contextlib.contextmanager
def _strictly(strict: bool):
    """With ``strict``, a :class:`zrp.NonPhysicalInertiaWarning` is a ModelError."""
    with warnings.catch_warnings():
        if strict:
            warnings.simplefilter("error", NonPhysicalInertiaWarning)
        try:
            yield
        except NonPhysicalInertiaWarning as w:
            raise ModelError(f"{w} (strict)") from None


def load(path: str | os.PathLike, *, strict: bool = False, base_link: str | None = None,
         tip_link: str | None = None, floating_base: bool = False) -> Arm | Robot:
    """The model in a ZRP (``.toml``), URDF (``.urdf``) or MJCF (``.xml``, ``.mjcf``) file.

    Without a chain, the whole model: a :class:`zrp.Robot`, or the :class:`zrp.Arm` the chain
    readers give where the file is one serial chain on a fixed base (a URDF or MJCF without
    branches or a free joint, a ZRP file in the serial form). With a chain
    (``PATH::BASE..TIP``, or ``base_link``/``tip_link``), the arm of that chain (:func:`read`).

    Args:
        path: the file; its suffix says the format.
        strict: turn the triangle-inequality warning into a :class:`zrp.ModelError`.
        base_link, tip_link: the chain's first and last link (body) or frame.
        floating_base: give the base a free joint (a URDF's root link; an MJCF says itself,
            with a ``<freejoint>``): a Robot.

    Raises:
        ModelError: naming the file, and the joint and field of the first problem found.
    """
    file, base, tip = split_chain(path)
    if (base, tip, base_link, tip_link) != (None,) * 4:
        if floating_base:
            raise ModelError(f"{file}: floating_base: a chain's base is fixed; load the whole "
                             f"robot (no base_link, tip_link or ::BASE..TIP) to float it")
        return read(path, base_link=base_link, tip_link=tip_link, strict=strict)[0]
    fmt = _existing(file)
    with _strictly(strict):
        return _call(fmt.model_reader)(file, floating_base=floating_base)


def dumps(arm: Arm | Robot, fmt: str) -> str:
    """The arm (or robot) as text of the format named ``fmt``."""
    return named(fmt).dumps(arm)


#: What a written file must read back as: the arm, to the SI round trip of shortest-repr floats.
READ_BACK_RTOL = 1e-12


def read_back(arm, text: str, fmt: FileFormat, dst: Path) -> None:
    """Refuse to write ``text`` unless zrp's reader of ``fmt`` reads it back as ``arm``, and
    the engine a URDF is for (Pinocchio; MuJoCo compiles every MJCF read) loads it.

    Raises:
        ModelError: ``dst: not written: ...`` with the reader's reason.
    """
    import numpy as np

    from .io import loads

    if isinstance(arm, Robot):
        return read_back_robot(arm, text, fmt, dst)

    def refuse(reason: str):
        return ModelError(f"{dst}: not written: {fmt.title} that {reason}")

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # said once already, when the input was read
        try:
            back = (loads(text, source=str(dst)) if fmt.name == "zrp"
                    else _call(fmt.reader)(text)[0])
        except ModelError as exc:
            raise refuse(f"zrp would not read back: {str(exc).replace('<string>: ', '')}") \
                from None
        if fmt.name == "urdf":
            import pinocchio as pin

            try:
                pin.buildModelFromXML(text)
            except (RuntimeError, ValueError) as exc:
                raise refuse(f"Pinocchio refuses: {one_line(exc)}") from None
    back, arm = back.to_si(), arm.to_si()
    a, b = arm.limits, back.limits
    same_limits = (a.shape == b.shape and np.array_equal(np.isinf(a), np.isinf(b)) and
                   np.allclose(np.where(np.isinf(a), 0.0, a), np.where(np.isinf(b), 0.0, b),
                               rtol=READ_BACK_RTOL, atol=0.0))
    if type(back) is not type(arm) or not (back.isclose(arm, rtol=READ_BACK_RTOL) and
                                           same_limits):
        raise refuse(f"reads back as another {'robot' if isinstance(arm, Robot) else 'arm'} (a "
                     f"value the format cannot hold)")


#: What a whole robot written must read back as: its tree dynamics (inverse dynamics, mass
#: matrix at random states) to this relative tolerance, every name and shape kept.
ROBOT_READ_BACK_RTOL = 1e-10


def robot_difference(robot: Robot, back: Robot, *, shapes: bool = True,
                     rtol: float = ROBOT_READ_BACK_RTOL, states: int = 3,
                     implicit: frozenset[str] = frozenset()) -> str | None:
    """How ``back`` differs from ``robot`` as a whole robot, or None: names of joints, links
    and frames (but the ``implicit`` ones a format always has, MJCF's world body), the base,
    mimic joints, the tree dynamics and the named frames' poses at random states (relative to
    each quantity's largest entry), and with ``shapes`` the shapes per link and role, their
    poses and sizes."""
    import numpy as np

    from . import trees

    for what in ("joint_names", "link_names", "base_link", "floating"):
        if getattr(robot, what) != getattr(back, what):
            return f"has other {what.replace('_', ' ')}"
    # a link's own frame is there either way (a file may give it at the joint's centre in
    # base axes, where a frame of its name is not needed): the other frames are compared
    ours, theirs = ({f.name for f in r.frames} - set(r.links) - implicit for r in (robot, back))
    if ours != theirs:
        lost = ours ^ theirs
        return f"has other frames ({', '.join(sorted(lost)[:5])})"
    robot, back = robot.to_si(), back.to_si()
    def coupling(r):
        return [(mm.joint, mm.leader) for mm in r.mimics], np.array(
            [(mm.multiplier, mm.offset) for mm in r.mimics]).reshape(-1, 2)

    (pairs, numbers), (pairs_back, numbers_back) = coupling(robot), coupling(back)
    if pairs != pairs_back or not np.allclose(numbers, numbers_back, rtol=1e-12, atol=1e-15):
        return "has other mimic joints"
    rng = np.random.default_rng(0)
    for _ in range(states):
        q = robot.neutral()
        q[robot.nq - robot.n:] = rng.uniform(-1, 1, robot.n)
        if robot.floating:
            q[:3] = rng.uniform(-1, 1, 3)
            quat = rng.standard_normal(4)
            q[3:7] = quat / np.linalg.norm(quat)
        v, a = rng.uniform(-1, 1, robot.nv), rng.uniform(-1, 1, robot.nv)
        pairs = [("inverse dynamics", trees.inverse_dynamics(robot, q, v, a),
                  trees.inverse_dynamics(back, q, v, a)),
                 ("mass matrix", trees.mass_matrix(robot, q), trees.mass_matrix(back, q))]
        if ours:  # the named frames (feet, hands, tools) where they were
            names = sorted(ours)
            shown = ", ".join(names[:3]) + ("..." if len(names) > 3 else "")
            pairs.append((f"poses of frames {shown}", *(
                np.concatenate([x.ravel() for x in trees.frame_poses(r, q, names)])
                for r in (robot, back))))
        for name, x, y in pairs:
            err = np.abs(x - y).max() / max(np.abs(x).max(), 1e-300)
            if not err <= rtol:
                return f"has other dynamics ({name}: relative difference {err:.3g})"
    if shapes:
        def count(r):
            out: dict = {}
            for g in r.geometry:
                out[(g.link, g.role)] = out.get((g.link, g.role), 0) + 1
            return out

        a, b = count(robot), count(back)
        if a != b:
            key = next(k for k in {*a, *b} if a.get(k, 0) != b.get(k, 0))
            return (f"has {b.get(key, 0)} {key[1]} shapes on link {key[0]!r}, not "
                    f"{a.get(key, 0)}")
        for g, h in zip(robot.geometry, back.geometry, strict=True):
            x, y = (np.concatenate([k.position, k.rotation.ravel(), k.size]) for k in (g, h))
            scale = max(1.0, float(np.abs(g.position).max()))
            if x.shape != y.shape or np.abs(x - y).max() > rtol * scale:
                return f"has a {g.role} {g.kind} of link {g.link!r} elsewhere or of another size"
    return None


def read_back_robot(robot: Robot, text: str, fmt: FileFormat, dst: Path) -> None:
    """:func:`read_back` of a whole robot: the text is written beside ``dst`` (so that mesh
    paths relative to it resolve) and read by zrp's reader of ``fmt``, whose MJCF reader is
    MuJoCo's compiler, and by Pinocchio for a URDF (a free flyer for a floating base); the
    robot read back must be ``robot`` (:func:`robot_difference`) but for the shapes ``fmt``
    cannot hold (:func:`zrp.converters.mjcf.mujoco_shapes`: MuJoCo reads no COLLADA mesh)."""
    import tempfile

    def refuse(reason: str):
        return ModelError(f"{dst}: not written: {fmt.title} that {reason}")

    expected = robot if fmt.shapes else robot.replace(geometry=(), mimics=())
    if fmt.name == "mjcf":
        from .converters.mjcf import mujoco_shapes

        expected = robot.replace(geometry=mujoco_shapes(robot.geometry))
    directory = dst.parent if str(dst.parent) else Path(".")
    # beside dst, under a name of its own: the very text, its mesh paths resolving as they will
    handle, name = tempfile.mkstemp(dir=directory, prefix=".zrp-", suffix=dst.suffix)
    path = Path(name)
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as f:
            f.write(text)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # said once already, when the input was read
            try:
                back = _call(fmt.robot_reader or fmt.model_reader)(
                    path, floating_base=robot.floating and fmt.name != "mjcf")
            except ModelError as exc:
                raise refuse(f"zrp would not read back: {one_line(exc)}") from None
            if fmt.name == "urdf":
                import pinocchio as pin

                try:
                    if robot.floating:
                        pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
                    else:
                        pin.buildModelFromUrdf(str(path))
                except (RuntimeError, ValueError) as exc:
                    raise refuse(f"Pinocchio refuses: {one_line(exc)}") from None
    finally:
        path.unlink(missing_ok=True)
    if isinstance(back, Arm):
        back = Robot.from_arm(back)
    implicit = frozenset({"world"}) if fmt.name == "mjcf" else frozenset()
    why = robot_difference(expected, back, shapes=fmt.shapes, implicit=implicit)
    if why is not None:
        raise refuse(f"reads back as another robot: it {why}")


def save(arm: Arm | Robot, path: str | os.PathLike) -> None:
    """Write an arm or a whole robot to a file, the format by suffix; URDF and MJCF in
    SI (a robot's mesh paths relative to the file). The file is written
    whole or not at all (through a temporary file renamed onto it), and only once zrp's reader
    reads the text back as the same arm (:func:`read_back`).

    Raises:
        ModelError: an unknown suffix, an output that is an input or has no directory, or
            text that would not read back (``path: not written: ...``).
    """
    from .files import check_output_file, write_atomically

    path = Path(path)
    fmt = of(path)
    text = fmt.dumps(arm, directory=str(path.parent if str(path.parent) else Path(".")))
    check_output_file(path)
    read_back(arm, text, fmt, path)
    write_atomically(path, text)

