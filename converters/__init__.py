"""Converters between the ZRP description and URDF, MJCF and DH tables.

=============================  ==========================================================
function                       what
=============================  ==========================================================
``to_urdf(arm)``               URDF text, SI (:mod:`zrp.converters.urdf`)
``from_urdf(src, ...)``        the serial chain of a URDF (yourdfpy parses it)
``to_mjcf(arm)``               MJCF text, SI (:mod:`zrp.converters.mjcf`)
``from_mjcf(src, ...)``        the serial chain of an MJCF model (MuJoCo compiles it)
``robot_from_urdf(src)``       the whole URDF as a :class:`zrp.Robot` (``floating_base=True``)
``robot_from_mjcf(src)``       the whole MJCF model as a :class:`zrp.Robot`
``pinocchio_model(arm)``       Pinocchio's model of ``to_urdf(arm)`` and the hand frame id
``mujoco_model(arm)``          MuJoCo's model of ``to_mjcf(arm)``, exact inertias restored
``from_dh(table)``             an arm from Denavit-Hartenberg parameters (:mod:`zrp.converters.dh`)
``to_dh(arm)``                 DH parameters of an arm (warns when ill-conditioned)
``load_model(path)``           any of ``.toml``, ``.urdf``, ``.xml``/``.mjcf`` by suffix
                               (:func:`zrp.load`; the table: :mod:`zrp.formats`)
``import_model(path)``         the same and its chain, by the one chain rule of every command
``split_chain(arg)``           ``PATH::BASE..TIP`` -> (path, base, tip)
``save_model(arm, path)``      the same, writing (:func:`zrp.save`)
``chain(path)``                which chain an import takes (base, tip, joints, lumped links)
``load_robot(name)``           a robot of example-robot-data (:mod:`zrp.converters.robots`)
=============================  ==========================================================

>>> import zrp, zrp.converters
>>> zrp.converters.to_urdf(zrp.examples.puma_type()).splitlines()[1]
'<robot name="puma-type">'
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path

from zrp import formats
from zrp.arm import Arm

_LAZY = {
    "to_urdf": "urdf",
    "from_urdf": "urdf",
    "pinocchio_model": "urdf",
    "pinocchio_configuration": "urdf",
    "to_mjcf": "mjcf",
    "from_mjcf": "mjcf",
    "robot_from_urdf": "urdf",
    "robot_from_mjcf": "mjcf",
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
    raise AttributeError(f"module 'zrp.converters' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)


def _format(path: Path) -> str:
    return formats.of(path).name


CHAIN_SEPARATOR = formats.CHAIN_SEPARATOR
split_chain = formats.split_chain
#: ``(arm, chain)`` of a file by the one chain rule of every command (:func:`zrp.formats.read`)
import_model = formats.read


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
