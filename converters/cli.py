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

from zrp import formats
from zrp.errors import printable
from zrp.files import check_output_file, write_atomically

__all__ = ["convert", "convert_command", "write_atomically"]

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
    formats.read_back(arm, text, out_fmt, dst)
    write_atomically(dst, text)
    return arm, notes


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
