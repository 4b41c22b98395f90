"""``zrp convert IN OUT [--base-link L] [--tip-link L]``: formats by extension.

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

import numpy as np

from zrp import formats
from zrp.errors import ModelError, printable
from zrp.files import check_output_file, write_atomically

from .tree import one_line

__all__ = ["convert", "convert_command", "read_back", "write_atomically"]

# What a written file reads back as: the arm, to the SI round trip of shortest-repr floats.
_READ_BACK_RTOL = 1e-12


def convert(src: Path, dst: Path, *, base_link: str | None = None,
            tip_link: str | None = None) -> tuple[object, list[str]]:
    """Convert ``src`` to ``dst`` (see the module docstring).

    Returns:
        (the arm, notes on what the conversion did).

    Raises:
        ModelError: unknown extensions, unreadable or invalid input, an output directory that
            does not exist.
    """
    from . import import_model, split_chain

    path = split_chain(src)[0]
    formats.of(path)  # an unknown input suffix is named before the output's
    out_fmt = formats.of(dst)
    check_output_file(dst, [path])  # before reading: never onto the input, nor into nowhere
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
    read_back(arm, text, out_fmt, dst)
    write_atomically(dst, text)
    return arm, notes


def read_back(arm, text: str, fmt: formats.FileFormat, dst: Path) -> None:
    """Refuse to write ``text`` unless zrp's reader of ``fmt`` reads it back as ``arm``, and
    the engine a URDF is for (Pinocchio; MuJoCo compiles every MJCF read) loads it.

    Raises:
        ModelError: ``dst: not written: ...`` with the reader's reason.
    """
    from zrp.io import loads

    def refuse(reason: str):
        return ModelError(f"{dst}: not written: {fmt.title} that {reason}")

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # said once already, when the input was read
        try:
            back = (loads(text, source=str(dst)) if fmt.name == "zrp"
                    else formats._call(fmt.reader)(text)[0])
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
                               rtol=_READ_BACK_RTOL, atol=0.0))
    if not (back.isclose(arm, rtol=_READ_BACK_RTOL) and same_limits):
        raise refuse("reads back as another arm (a value the format cannot hold)")


def convert_command(args: argparse.Namespace) -> int:
    """Handler of ``zrp convert`` (arguments: see :func:`zrp.cli.build_parser`)."""
    src, dst = args.input, Path(args.output)
    arm, notes = convert(src, dst, base_link=args.base_link, tip_link=args.tip_link)
    line = (f"{src} -> {dst}: {arm.name!r}, {arm.n} joints ({''.join(arm.joint_types)}), "
            f"{formats.of(dst).name.upper()}")
    if notes:
        line += " (" + "; ".join(n.replace("\n", " ") for n in notes) + ")"
    print(printable(line))  # names from the input file: escaped
    return 0
