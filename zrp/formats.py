"""File formats by suffix: the one table every command and :func:`zrp.load` / :func:`zrp.save`
read.

=======  ======================  ==========================================================
format   suffixes                read by / written by
=======  ======================  ==========================================================
zrp      ``.toml``               :func:`zrp.io.load` / :func:`zrp.io.dumps`
urdf     ``.urdf``               ``converters.urdf.import_urdf`` / ``converters.to_urdf``
mjcf     ``.xml``, ``.mjcf``     ``converters.mjcf.import_mjcf`` / ``converters.to_mjcf``
=======  ======================  ==========================================================

URDF and MJCF describe trees of links: their readers take the chain's ``base_link`` and
``tip_link`` (bodies in MJCF) and say which chain they took (a ``converters.Chain``); they are
written in SI. Adding a format is one entry here and its reader and writer.

>>> import zrp
>>> zrp.load(zrp.examples.path()).n                  # the paper's arm, by suffix
6
>>> of("robot.URDF").name, of("arm.mjcf").title
('urdf', 'MJCF')
"""

from __future__ import annotations

import importlib
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

from .arm import Arm
from .errors import ModelError, NonPhysicalInertiaWarning


@dataclass(frozen=True)
class FileFormat:
    """One file format (see the module docstring).

    Attributes:
        name: ``"zrp"``, ``"urdf"`` or ``"mjcf"``.
        title: how it is spelled for people.
        suffixes: file suffixes, lower case, the first the one written by default.
        reader: ``"module:function"``, ``(path, *, base_link, tip_link) -> (Arm, Chain | None)``.
        writer: ``"module:function"``, ``arm -> text``.
        chains: whether the file is a tree that base and tip links choose a chain of.
    """

    name: str
    title: str
    suffixes: tuple[str, ...]
    reader: str
    writer: str
    chains: bool

    def read(self, path: Path, base_link: str | None = None, tip_link: str | None = None):
        """``(arm, chain)`` from ``path`` (chain None for a format without chains)."""
        if not self.chains and (base_link is not None or tip_link is not None):
            raise ModelError(f"{path}: base and tip links (--base-link, --tip-link) apply to "
                             f"URDF and MJCF files only")
        return _call(self.reader)(path, base_link=base_link, tip_link=tip_link)

    def dumps(self, arm: Arm) -> str:
        """The arm as text of this format."""
        return _call(self.writer)(arm)


def _call(target: str):
    module, func = target.split(":")
    return getattr(importlib.import_module(module), func)


def read_toml(path: Path, *, base_link: str | None = None, tip_link: str | None = None):
    """The ZRP TOML reader in the table's form: ``(arm, None)``."""
    from .io import load as load_toml

    return load_toml(path), None


#: every format, in the order they are listed to users
FORMATS: tuple[FileFormat, ...] = (
    FileFormat("zrp", "ZRP", (".toml",), "zrp.formats:read_toml", "zrp.io:dumps", False),
    FileFormat("urdf", "URDF", (".urdf",), "converters.urdf:import_urdf",
               "converters.urdf:to_urdf", True),
    FileFormat("mjcf", "MJCF", (".xml", ".mjcf"), "converters.mjcf:import_mjcf",
               "converters.mjcf:to_mjcf", True),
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


def read(path: str | os.PathLike, *, base_link: str | None = None,
         tip_link: str | None = None, strict: bool = False):
    """``(arm, chain)`` from a file of any format (chain: the ``converters.Chain`` a URDF or
    MJCF import took, None for ZRP files).

    Args:
        path: the file; its suffix says the format.
        base_link, tip_link: URDF/MJCF: the chain's first and last link (body).
        strict: refuse an inertia violating the triangle inequality (ModelError) instead of
            warning (:class:`zrp.NonPhysicalInertiaWarning`).

    Raises:
        ModelError: unknown suffix, missing file, or whatever the reader refuses.
    """
    path = Path(path)
    fmt = of(path)
    if fmt.chains and not path.is_file():
        raise ModelError(f"{path}: no such file")
    with warnings.catch_warnings():
        if strict:
            warnings.simplefilter("error", NonPhysicalInertiaWarning)
        try:
            return fmt.read(path, base_link, tip_link)
        except NonPhysicalInertiaWarning as w:
            raise ModelError(f"{w} (strict)") from None


def load(path: str | os.PathLike, *, strict: bool = False, base_link: str | None = None,
         tip_link: str | None = None) -> Arm:
    """An arm from a ZRP (``.toml``), URDF (``.urdf``) or MJCF (``.xml``, ``.mjcf``) file.

    Args:
        path: the file; its suffix says the format.
        strict: turn the triangle-inequality warning into a :class:`zrp.ModelError`.
        base_link, tip_link: URDF/MJCF: the chain's first and last link (body); default:
            the reader's (the root, and the one leaf of a serial chain).

    Raises:
        ModelError: naming the file, and the joint and field of the first problem found.
    """
    return read(path, base_link=base_link, tip_link=tip_link, strict=strict)[0]


def dumps(arm: Arm, fmt: str) -> str:
    """The arm as text of the format named ``fmt``."""
    return named(fmt).dumps(arm)


def save(arm: Arm, path: str | os.PathLike) -> None:
    """Write an arm to a file, the format by suffix; URDF and MJCF in SI. The file is written
    whole or not at all (through a temporary file renamed onto it)."""
    from .files import check_output_file, write_atomically

    path = Path(path)
    text = of(path).dumps(arm)
    check_output_file(path)
    write_atomically(path, text)

