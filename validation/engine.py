"""The engine interface every dynamics library is wrapped in for comparison: on a serial arm
(:class:`Engine`) and on a whole robot (:class:`RobotEngine`).

An engine computes six quantities for a batch of N states of an n-joint serial arm, all in SI
units (rad, m, s, kg, N, N m) and in the arm's base axes:

==================  =========================  =======================================
method              returns                    meaning
==================  =========================  =======================================
inverse_dynamics    tau (N, n)                 joint efforts giving qdd at (q, qd)
forward_dynamics    qdd (N, n)                 accelerations under efforts tau
mass_matrix         M (N, n, n)                joint-space inertia, symmetric
bias_forces         h (N, n)                   tau at qdd = 0: Coriolis, centrifugal, gravity
hand_pose           R (N, 3, 3), p (N, 3)      tool frame in base axes; hand point
hand_jacobian       J (N, 6, n)                rows: velocity of the hand point, then
                                               angular velocity, base axes
==================  =========================  =======================================

The tool frame is zrp's: ``R = R_n(q) @ arm.hand_rotation`` (columns u_t, u_a x u_t, u_a), the
orientation a URDF tip link or an MJCF site has. Each adapter converts its library's
conventions (Pinocchio's spatial vectors and frames, MuJoCo's qpos offsets, sparse mass matrix,
body frames) into these inside the adapter, so that results are compared like for like. No
engine adds joint friction, damping, armature, limits or contacts: the comparison is of rigid
body dynamics alone.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from typing import Protocol, runtime_checkable

import numpy as np
from zrp.converters.tree import rpy_matrix


@runtime_checkable
class Engine(Protocol):
    """A dynamics library wrapped for comparison (see the module docstring for conventions).

    Attributes:
        name: unique in a run, e.g. ``"pinocchio[ur5_robot.urdf]"``.
        version: the library's version string.
        model: name of the model (:class:`zrp.validation.compare.ModelInfo`) it computes.
        n: number of joints.
        notes: how the engine got its model (converter, locked joints, changed settings).
    """

    name: str
    version: str
    model: str
    n: int
    notes: list[str]

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """tau (N, n) from q, qd, qdd (N, n)."""
        ...

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """qdd (N, n) from q, qd, tau (N, n)."""
        ...

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M (N, n, n) from q (N, n)."""
        ...

    def bias_forces(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """h (N, n) from q, qd (N, n)."""
        ...

    def hand_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(R (N, 3, 3), p (N, 3)) from q (N, n)."""
        ...

    def hand_jacobian(self, q: np.ndarray) -> np.ndarray:
        """J (N, 6, n) from q (N, n)."""
        ...


@runtime_checkable
class RobotEngine(Protocol):
    """A dynamics library wrapped for comparison on a whole robot (:class:`zrp.Robot`).

    States are in zrp's coordinates, MuJoCo's: ``q`` (N, nq) is, for a floating base, its
    position, its unit quaternion (w, x, y, z) and the joints; ``qd``, ``qdd``, ``tau`` (N, nv)
    the base origin's velocity in world axes, the base's angular velocity in base axes, the
    joint rates (and their derivatives, and the generalized forces dual to them). A fixed
    base has the joints alone (nq = nv). Each adapter maps its library's floating-base
    convention to these. The efforts, accelerations and mass matrix are as for
    :class:`Engine` with n = nv; the hand is replaced by frames:

    ==========================  ==========================  =================================
    method                      returns                     meaning
    ==========================  ==========================  =================================
    frame_poses                 R (N, k, 3, 3), p (N, k, 3) each frame in world axes
    frame_jacobians             J (N, k, 6, nv)             each frame origin's velocity,
                                                            then angular velocity, world axes
    center_of_mass              c (N, 3)                    the whole robot's, base included
    centroidal_momentum_matrix  A (N, 6, nv)                linear, then angular momentum
                                                            about c, world axes
    ==========================  ==========================  =================================

    Attributes:
        nq, nv: sizes of q and of v; ``n`` is nv.
        available_frames: the frame names the engine can compute (its links, bodies, named
            frames).
        frames: the k frames computed, set by the run with :meth:`use_frames` to those every
            engine of the run has.
    """

    name: str
    version: str
    model: str
    n: int
    nq: int
    nv: int
    notes: list[str]
    available_frames: list[str]
    frames: list[str]

    def use_frames(self, names: list[str]) -> None:
        """Compute the frame quantities of these frames, in this order."""
        ...


def states_2d(*arrays: np.ndarray, n: int) -> list[np.ndarray]:
    """Arrays as float, C-contiguous (N, n), checked; for the per-state adapters' loops."""
    out = []
    for a in arrays:
        a = np.ascontiguousarray(a, dtype=float)
        if a.ndim != 2 or a.shape[1] != n:
            raise ValueError(f"expected states of shape (N, {n}), got {a.shape}")
        out.append(a)
    return out


class BaseFrame:
    """Pose of the arm's base frame in an engine's world, to express results in base axes.

    Engines loading a file directly put their world at the file's root; when the chain starts
    at another link (``--base-link``), zrp's base axes are that link's. ``R0`` (3, 3) and ``p0``
    (3,) are the base frame's orientation and origin in world axes.
    """

    def __init__(self, R0: np.ndarray | None = None, p0: np.ndarray | None = None):
        self.R0 = np.eye(3) if R0 is None else np.asarray(R0, dtype=float)
        self.p0 = np.zeros(3) if p0 is None else np.asarray(p0, dtype=float)
        self.identity = bool(np.array_equal(self.R0, np.eye(3)) and not self.p0.any())

    def pose(self, R: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World pose (R, p) -> base pose: (R0^T R, R0^T (p - p0))."""
        if self.identity:
            return R, p
        return self.R0.T @ R, (p - self.p0) @ self.R0

    def jacobian(self, J: np.ndarray) -> np.ndarray:
        """World-axes J (N, 6, n) -> base axes (both 3-row blocks rotated by R0^T)."""
        if self.identity:
            return J
        out = np.empty_like(J)
        out[:, :3] = self.R0.T @ J[:, :3]
        out[:, 3:] = self.R0.T @ J[:, 3:]
        return out

    def to_world(self, v: np.ndarray) -> np.ndarray:
        """A base-axes vector (gravity) in world axes."""
        return self.R0 @ np.asarray(v, dtype=float)


def urdf_for_dynamics(path, movable=None) -> tuple[str, str]:
    """A URDF file's text without what dynamics does not need and a parser may trip on:
    ``<visual>`` and ``<collision>`` (meshes that often cannot be found), ``<mimic>``
    (constraints; the joints are off the chain, locked) and ``<transmission>``. Inertials,
    joints and links are untouched, except that with ``movable`` (joint names) every other
    joint is made fixed (locked at zero). Returns (text, what was changed, for the notes).

    Raises:
        ModelError: the file is not XML.
    """
    from lxml import etree

    from zrp.errors import ModelError

    try:
        root = etree.parse(str(path), etree.XMLParser(resolve_entities=False, no_network=True,
                                                      remove_comments=True)).getroot()
    except (OSError, etree.XMLSyntaxError) as exc:
        raise ModelError(f"{path}: not valid XML: {exc}") from None
    dropped = []
    for tag in ("visual", "collision", "mimic", "transmission"):
        found = root.findall(f".//{tag}")
        for el in found:
            el.getparent().remove(el)
        if found:
            dropped.append(f"<{tag}>")
    changed = ["dropped " + ", ".join(dropped)] if dropped else []
    if movable is not None:
        fixed = [j for j in root.findall("joint")
                 if j.get("type") != "fixed" and j.get("name") not in movable]
        for j in fixed:
            j.set("type", "fixed")
        if fixed:
            changed.append("made fixed (locked at zero): "
                           + ", ".join(j.get("name") for j in fixed))
    return etree.tostring(root, encoding="unicode"), "; ".join(changed)


def mjcf_gravity(path) -> np.ndarray:
    """The gravity of an MJCF file's ``<option>`` in world axes, SI (MuJoCo's default when
    absent): what a parser other than MuJoCo's is given, as MuJoCo reads the file."""
    import xml.etree.ElementTree as ET

    option = ET.parse(path).getroot().find("option")
    g = option.get("gravity") if option is not None else None
    return np.array([float(x) for x in g.split()]) if g else np.array([0.0, 0.0, -9.81])


def urdf_root_and_joints(text: str) -> tuple[str, list[str]]:
    """The root link of URDF text (the link no joint has as child) and its moving joints in
    file order (for ``zrp.converters.to_urdf``'s output: the arm's, base to tip)."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(text)
    # the robot's own joints and links: a <transmission> names joints of its own
    joints = root.findall("joint")
    children = {j.find("child").get("link") for j in joints if j.find("child") is not None}
    links = [link.get("name") for link in root.findall("link")
             if link.get("name") not in children]
    moving = [j.get("name") for j in joints if j.get("type") != "fixed"]
    return links[0], moving


@contextlib.contextmanager
def captured_output(said: list[str] | None = None, marker: str = "b3Warning"):
    """What a library prints to file descriptors 1 and 2 from C or C++ (PyBullet's build time
    and URDF importer warnings, iDynTree's errors) into ``said`` (one entry per ``marker``)
    instead of the terminal."""
    import ctypes
    import sys

    libc = ctypes.CDLL(None)
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with tempfile.TemporaryFile(mode="w+b") as out:
        os.dup2(out.fileno(), 1)
        os.dup2(out.fileno(), 2)
        try:
            yield
        finally:
            libc.fflush(None)  # C stdio buffers what it prints while fd 1 is not a terminal
            for fd, old in zip((1, 2), saved, strict=True):
                os.dup2(old, fd)
                os.close(old)
            out.seek(0)
            text = out.read().decode(errors="replace")
    if said is not None:
        for w in text.split(marker)[1:]:
            said.append(" ".join(w.split("]:", 1)[-1].split()))


def urdf_inertials(root) -> dict[str, tuple[float, np.ndarray, np.ndarray]]:
    """Each link's inertial of a parsed URDF (an lxml root): link -> (mass, mass centre in the
    link's frame, inertia about the mass centre in the link's axes), SI as the file's."""
    out = {}
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass = inertial.find("mass")
        el = inertial.find("inertia")
        origin = inertial.find("origin")
        xyz = [float(x) for x in origin.get("xyz", "0 0 0").split()] if origin is not None \
            else [0.0, 0.0, 0.0]
        rpy = [float(x) for x in origin.get("rpy", "0 0 0").split()] if origin is not None \
            else [0.0, 0.0, 0.0]
        v = {k: float(el.get(k, 0)) if el is not None else 0.0
             for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
        I = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]],
                      [v["ixz"], v["iyz"], v["izz"]]])
        R = rpy_matrix(rpy)
        out[link.get("name")] = (float(mass.get("value", 0)) if mass is not None else 0.0,
                                 np.array(xyz), R @ I @ R.T)
    return out
