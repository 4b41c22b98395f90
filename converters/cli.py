"""``zrp convert IN OUT [--base-link L] [--tip-link L] [--floating-base]``: formats by extension.

``IN`` without a chain (no ``::BASE..TIP``, ``--base-link`` or ``--tip-link``) that is a tree
(branches, or a floating base: an MJCF ``<freejoint>``, a URDF with ``--floating-base``) is
converted as the whole robot (:class:`zrp.Robot`): every link, joint and frame by name, the
passive terms, the shapes (meshes named relative to ``OUT``). The output is read back by zrp
and its engine (MuJoCo compiles an MJCF, Pinocchio reads a URDF) and must have the input's
tree dynamics (:func:`zrp.formats.robot_difference`) before it is put in place.

``IN`` may carry its chain, ``IN::BASE..TIP`` (:func:`zrp.converters.split_chain`); the chain rule
is :func:`zrp.converters.import_model`'s, the same for every command. Link, joint and tool frame
names are kept, so the chain's ends have the same names in ``OUT``.

``.toml`` (ZRP), ``.urdf``, ``.xml``/``.mjcf`` (MJCF). The output is written to a temporary file
beside OUT and renamed onto it once the conversion has succeeded, so bad input leaves no file
(and never a half-written one). One line is printed on success, with what the conversion did
(locked branches, lumped links, inertias MuJoCo would refuse, ...).
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

from zrp import formats
from zrp.errors import ModelError, printable
from zrp.files import check_output_file, write_atomically
from zrp.robot import Robot

__all__ = ["convert", "convert_command", "write_atomically"]

def convert(src: Path, dst: Path, *, base_link: str | None = None,
            tip_link: str | None = None, floating_base: bool = False
            ) -> tuple[object, list[str]]:
    """Convert ``src`` to ``dst`` (see the module docstring).

    Returns:
        (the arm, or the whole robot, and notes on what the conversion did).

    Raises:
        ModelError: unknown extensions, unreadable or invalid input, an output directory that
            does not exist.
    """
    from . import import_model, split_chain

    path, base, tip = split_chain(src)
    formats.of(path)  # an unknown input suffix is named before the output's
    out_fmt = formats.of(dst)
    check_output_file(dst, [path])  # before reading: never onto the input, nor into nowhere
    if formats.CHAIN_SEPARATOR not in str(src) and (base_link, tip_link) == (None, None):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            model = formats.load(path, floating_base=floating_base)
        if isinstance(model, Robot):
            return _convert_robot(model, dst, out_fmt, [str(w.message) for w in caught])
    elif floating_base:
        raise ModelError(f"{src}: --floating-base: a chain's base is fixed; convert the whole "
                         f"robot (no --base-link, --tip-link or ::BASE..TIP) to float it")
    notes: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        arm, chain = import_model(src, base_link=base_link, tip_link=tip_link)
        if chain is not None:
            notes.append(f"chain {chain.base} -> {chain.tip}")
            if chain.locked:
                notes.append("locked at zero: " + ", ".join(chain.locked))
            lumped = [f"{'+'.join(b)}" for b in chain.links if len(b) > 1]
            if lumped:
                notes.append("lumped: " + ", ".join(lumped))
            notes.extend(chain.notes)
        text = out_fmt.dumps(arm)
        if out_fmt.name == "mjcf":
            from .mjcf import file_notes

            notes.extend(file_notes(arm))
    notes = [str(w.message) for w in caught] + notes
    formats.read_back(arm, text, out_fmt, dst)
    write_atomically(dst, text)
    return arm, notes


def _convert_robot(robot: Robot, dst: Path, out_fmt, notes: list[str]):
    """:func:`convert` of a whole robot."""
    directory = str(dst.parent if str(dst.parent) else Path("."))
    text = out_fmt.dumps(robot, directory=directory)
    if out_fmt.name == "mjcf":
        from .mjcf import robot_notes
    elif out_fmt.name == "urdf":
        from .urdf import robot_notes
    else:
        def robot_notes(robot):
            return ["the shapes are not written (a ZRP file has none)"] if robot.geometry \
                else []
    notes = notes + robot_notes(robot)
    formats.read_back(robot, text, out_fmt, dst)
    write_atomically(dst, text)
    return robot, notes


def convert_command(args: argparse.Namespace) -> int:
    """Handler of ``zrp convert`` (arguments: see :func:`zrp.cli.build_parser`)."""
    src, dst = args.input, Path(args.output)
    arm, notes = convert(src, dst, base_link=args.base_link, tip_link=args.tip_link,
                         floating_base=getattr(args, "floating_base", False))
    line = (f"{src} -> {dst}: {arm.name!r}, {arm.n} joints ({''.join(arm.joint_types)}), "
            f"{formats.of(dst).name.upper()}")
    if isinstance(arm, Robot):
        line += (f", whole robot ({'floating' if arm.floating else 'fixed'} base, "
                 f"{len(arm.links)} links, {len(arm.frames)} frames, {len(arm.geometry)} shapes)")
    if notes:
        line += " (" + "; ".join(n.replace("\n", " ") for n in notes) + ")"
    print(printable(line))  # names from the input file: escaped
    return 0
