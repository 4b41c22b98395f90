"""Errors and warnings raised by zrp.

Every invalid description raises :class:`ModelError` (a ``ValueError``) whose message names
the file, the joint and the field, so that a user can fix the input without reading a
traceback.
"""

from __future__ import annotations

import unicodedata


class ModelError(ValueError):
    """An arm description that is malformed or not physical."""


class IKError(RuntimeError):
    """Inverse kinematics did not reach the requested pose.

    Attributes:
        residual: norm of the final pose error (position in length units, orientation in rad).
        q: the last iterate, shape ``(n,)``.
    """

    def __init__(self, message: str, residual: float = float("nan"), q=None):
        super().__init__(message)
        self.residual = residual
        self.q = q


class StateError(ValueError):
    """Joint states or other numeric arguments of the wrong shape or with NaN/inf."""


class NonPhysicalInertiaWarning(UserWarning):
    """An inertia whose principal moments violate the triangle inequality.

    No rigid body has such an inertia, but the paper's own Table 2 does (link 4), so it is a
    warning unless ``strict=True`` is asked for.
    """


def printable(text: object) -> str:
    """``text`` with control characters escaped (``\\n``, ``\\x1b``): safe on a terminal."""
    out = []
    for ch in str(text):
        if unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") and ch != " ":
            out.append(repr(ch)[1:-1] if ch.isascii() else f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return "".join(out)


def one_line(message: object) -> str:
    """A library's (possibly multi-line) error message as one line: lines joined by "; "."""
    return "; ".join(line.strip() for line in str(message).splitlines() if line.strip())
