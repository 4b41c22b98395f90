"""The raw arrays of a validation run, streamed to an ``.npz`` file (``--save-states``).

A run keeps only summaries in memory (:class:`zrp.validation.compare.Accumulator`); the states and
the per-state relative errors of every comparison are written chunk by chunk to ``.npy`` files
in a temporary directory and packed into one ``.npz`` at the end (renamed into place, so a
failed run leaves no file). Arrays of the file, for N states, n joints and C comparisons:

- ``q``, ``qd``, ``qdd``, ``tau``: (N, n), SI, the states of
  :func:`zrp.validation.states.state_set`;
- ``rel_errors``: (N, C), the relative error of each state and comparison;
- ``comparisons``: (C,), the comparisons' names, ``"<quantity>: <engine a> vs <engine b>"``.

>>> import tempfile
>>> from zrp.validation.run import validate
>>> path = Path(tempfile.mkdtemp()) / "states.npz"
>>> run = validate([], states=20, progress=False, worked=False, save_states=path,
...                engines=["zrp", "pinocchio", "mujoco"])
>>> raw = np.load(path)
>>> raw["q"].shape, raw["rel_errors"].shape, str(raw["comparisons"][0])
((20, 6), (20, 24), 'inverse_dynamics: zrp[puma-type] vs pinocchio[puma-type]')
>>> bool(raw["rel_errors"].max(axis=0).tolist() == [c.max_rel for c in run.comparisons])
True
"""

from __future__ import annotations

import tempfile
import zipfile
from pathlib import Path

import numpy as np

from zrp.files import write_atomically

STATE_KEYS = ("q", "qd", "qdd", "tau")


class RawWriter:
    """Collects a run's states and relative errors chunk by chunk (see the module docstring).

    Args:
        path: the ``.npz`` file to write.
        count: number of states N.
        n: number of joints (a whole robot's nv).
        nq: a whole robot's nq (the size of q), when not ``n``.
        comparisons: the comparisons' names, in the order of the columns of ``rel_errors``.
    """

    def __init__(self, path: str | Path, count: int, n: int, comparisons: list[str], *,
                 nq: int | None = None):
        self.path = Path(path)
        self._dir = tempfile.TemporaryDirectory(prefix="zrp-states-")
        self._files = {}
        shapes = {k: (count, n) for k in STATE_KEYS} | {"rel_errors": (count, len(comparisons))}
        if nq is not None:  # a whole robot's q: nq coordinates, the others nv
            shapes["q"] = (count, nq)
        for key, shape in shapes.items():
            f = open(Path(self._dir.name) / f"{key}.npy", "wb")  # noqa: SIM115 (closed in close)
            np.lib.format.write_array_header_1_0(
                f, {"descr": np.lib.format.dtype_to_descr(np.dtype(float)),
                    "fortran_order": False, "shape": shape})
            self._files[key] = f
        self._names = np.array(comparisons, dtype=str)

    def add(self, states: dict[str, np.ndarray], rel_errors: np.ndarray) -> None:
        """One chunk: its state arrays (N_k, n) and relative errors (N_k, C), in run order."""
        for k in STATE_KEYS:
            self._files[k].write(np.ascontiguousarray(states[k], dtype=float).tobytes())
        self._files["rel_errors"].write(np.ascontiguousarray(rel_errors, dtype=float).tobytes())

    def close(self, write: bool = True) -> None:
        """Pack the arrays into :attr:`path` (``write``) and remove the temporary files."""
        try:
            for f in self._files.values():
                f.close()
            if write:
                np.save(Path(self._dir.name) / "comparisons.npy", self._names)
                write_atomically(self.path, self._pack)
        finally:
            self._dir.cleanup()

    def _pack(self, f) -> None:
        with zipfile.ZipFile(f, "w", zipfile.ZIP_STORED, allowZip64=True) as z:
            for key in (*STATE_KEYS, "rel_errors", "comparisons"):
                z.write(Path(self._dir.name) / f"{key}.npy", f"{key}.npy")
