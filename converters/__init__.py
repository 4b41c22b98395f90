"""Converters between the ZRP description and URDF, MJCF and DH tables.

=============================  ==========================================================
function                       what
=============================  ==========================================================
``to_urdf(arm)``               URDF text, SI (:mod:`converters.urdf`)
``from_urdf(src, ...)``        the serial chain of a URDF (yourdfpy parses it)
``to_mjcf(arm)``               MJCF text, SI (:mod:`converters.mjcf`)
``from_mjcf(src, ...)``        the serial chain of an MJCF model (MuJoCo compiles it)
``pinocchio_model(arm)``       Pinocchio's model of ``to_urdf(arm)`` and the hand frame id
``mujoco_model(arm)``          MuJoCo's model of ``to_mjcf(arm)``, exact inertias restored
``from_dh(table)``             an arm from Denavit-Hartenberg parameters (:mod:`converters.dh`)
``to_dh(arm)``                 DH parameters of an arm (warns when ill-conditioned)
``load_model(path)``           any of ``.toml``, ``.urdf``, ``.xml``/``.mjcf`` by suffix
                               (:func:`zrp.load`; the table: :mod:`zrp.formats`)
``import_model(path)``         the same and its chain, by the one chain rule of every command
``split_chain(arg)``           ``PATH::BASE..TIP`` -> (path, base, tip)
``save_model(arm, path)``      the same, writing (:func:`zrp.save`)
``chain(path)``                which chain an import takes (base, tip, joints, lumped links)
``load_robot(name)``           a robot of example-robot-data (:mod:`converters.robots`)
=============================  ==========================================================

>>> import converters, zrp
>>> converters.to_urdf(zrp.examples.puma_type()).splitlines()[1]
'<robot name="puma-type">'
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path

from zrp import formats
from zrp.arm import Arm
from zrp.errors import ModelError

_LAZY = {
    "to_urdf": "urdf",
    "from_urdf": "urdf",
    "pinocchio_model": "urdf",
    "pinocchio_configuration": "urdf",
    "to_mjcf": "mjcf",
    "from_mjcf": "mjcf",
    "mujoco_model": "mjcf",
    "MujocoModel": "mjcf",
    "from_dh": "dh",
    "to_dh": "dh",
    "DHRow": "dh",
    "DHTable": "dh",
    "DHConditioningWarning": "dh",
    "Chain": "tree",
    "ConversionWarning": "tree",
    "load_robot": "robots",
    "robot_path": "robots",
    "robot_names": "robots",
}

#: file suffix -> format name (a view of :data:`zrp.formats.BY_SUFFIX`)
FORMATS = {suffix: f.name for suffix, f in formats.BY_SUFFIX.items()}

__all__ = ["CHAIN_SEPARATOR", "FORMATS", "chain", "dumps_model", "import_model", "load_model",
           "save_model", "split_chain", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        module = importlib.import_module(f".{_LAZY[name]}", __name__)
        value = getattr(module, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'converters' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)


def _format(path: Path) -> str:
    return formats.of(path).name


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


def import_model(path: str | os.PathLike, *, base_link: str | None = None,
                 tip_link: str | None = None):
    """The arm of a file and the chain it is, by the one rule every command uses (show,
    convert, diff, validate):

    1. the ends a ``PATH::BASE..TIP`` argument gives (:func:`split_chain`), else
    2. ``base_link``/``tip_link`` (the command's ``--base-link``/``--tip-link``), else
    3. the file's own: a URDF's root link, an MJCF's world body, and the only leaf below.

    No built-in table is consulted (a known robot's ends are defaults of ``--robot NAME``
    only), so a file means the same chain wherever it lies. A ZRP file is one chain: ends
    given for it must be its own (``base_link``, ``tip_link`` of the file, by default
    ``base`` and ``hand``).

    Returns:
        ``(arm, chain)``; ``chain`` (:class:`Chain`) is None for a ZRP file.

    Raises:
        ModelError: unknown extension (listing the valid ones), a missing file, ends a ZRP
            file does not have, or whatever the reader refuses.
    """
    path, base, tip = split_chain(path)
    base = base if base is not None else base_link
    tip = tip if tip is not None else tip_link
    if formats.of(path).chains:
        return formats.read(path, base_link=base, tip_link=tip)
    arm, chain = formats.read(path)
    for what, given, own in (("base", base, arm.base_link), ("tip", tip, arm.tip_link)):
        if given is not None and given != own:
            raise ModelError(f"{path}: a ZRP file is one chain, from {arm.base_link!r} to "
                             f"{arm.tip_link!r}; it has no {what} link {given!r}")
    return arm, chain


def load_model(path: str | os.PathLike, *, base_link: str | None = None,
               tip_link: str | None = None) -> Arm:
    """An arm from a file, by suffix (:func:`zrp.load`), the chain by :func:`import_model`'s
    rule.

    Raises:
        ModelError: unknown suffix (listing the valid ones), or whatever the reader refuses.
    """
    return import_model(path, base_link=base_link, tip_link=tip_link)[0]


def dumps_model(arm: Arm, fmt: str) -> str:
    """The arm as text in a format of :data:`FORMATS` ("zrp", "urdf" or "mjcf")."""
    return formats.dumps(arm, fmt)


def save_model(arm: Arm, path: str | os.PathLike) -> None:
    """Write an arm to a file, the format by suffix (:func:`zrp.save`). URDF and MJCF are
    written in SI."""
    formats.save(arm, path)


def chain(source, *, base_link: str | None = None, tip_link: str | None = None):
    """The chain :func:`from_urdf` / :func:`from_mjcf` take from a file: a :class:`Chain` with
    the base and tip links, the chain's joints, the links lumped into each ZRP link and the
    joints locked in branches. URDF or MJCF is told by the extension (``.urdf``) or, for text,
    by the root element (``<robot>``)."""
    from .tree import read_source

    is_path = not (isinstance(source, (str, bytes)) and
                   (source.lstrip()[:1] in ("<", b"<")))
    if is_path:
        urdf = _format(Path(source)) == "urdf"
    else:
        from lxml import etree

        data, _, _ = read_source(source)
        try:
            urdf = etree.fromstring(data).tag == "robot"
        except etree.XMLSyntaxError:
            urdf = True  # the URDF reader says what is malformed
    if urdf:
        from .urdf import import_urdf

        return import_urdf(source, base_link=base_link, tip_link=tip_link)[1]
    from .mjcf import import_mjcf

    return import_mjcf(source, base_link=base_link, tip_link=tip_link)[1]
