"""Arms and robots shipped with zrp."""

from __future__ import annotations

import warnings
from importlib import resources
from pathlib import Path

from ..arm import Arm
from ..errors import NonPhysicalInertiaWarning
from ..robot import Robot


def path(name: str = "puma_type") -> Path:
    """Path of a shipped example file (``zrp/examples/<name>.toml``)."""
    return Path(str(resources.files(__package__) / f"{name}.toml"))


def puma_type(*, quiet: bool = True) -> Arm:
    """The paper's PUMA-type arm (Tables 1 and 2), inches and lbf, exactly as printed.

    Link 4's inertia violates the triangle inequality (as printed in Table 2); with
    ``quiet=False`` the :class:`zrp.NonPhysicalInertiaWarning` is shown.

    >>> arm = puma_type()
    >>> arm.n, arm.hand_point.tolist()
    (6, [17.0, 10.0, -22.0])
    """
    from ..io import load

    with warnings.catch_warnings():
        if quiet:
            warnings.simplefilter("ignore", NonPhysicalInertiaWarning)
        return load(path("puma_type"))


def torso() -> Robot:
    """A two-armed torso on a floating base (SI): a pelvis, a torso joint, two arms of three
    joints with hand frames; the tree form of the ZRP file (``zrp/examples/torso.toml``).

    >>> robot = torso()
    >>> robot.nq, robot.nv, robot.parents.tolist()
    (14, 13, [-1, 0, 1, 2, 0, 4, 5])
    >>> robot.chain("pelvis", "left_hand").joint_names
    ('torso_yaw', 'left_shoulder_pitch', 'left_shoulder_roll', 'left_elbow')
    """
    from ..io import load

    return load(path("torso"))


def random_chain(n: int, seed: int = 0, joint_types: str = "R") -> Arm:
    """A random SI chain of ``n`` joints whose size does not grow with n.

    For scaling studies: random joint axes; body vectors c, d of length up to 0.5/n m in
    random directions (the chain is at most 1 m long whatever n); link masses 1/n to 2/n kg
    (about 1.5 kg in all) with inertias of a body of that mass and size (triangle inequality
    satisfied); standard gravity along -z. Joint types are drawn from ``joint_types``
    ("R", "P" or "RP"), prismatic collars at random. Joint ranges: revolute [-pi, pi],
    prismatic [-0.5/n, 0.5/n] m (limited joints are plain revolute and prismatic joints in
    URDF, as most real arms have).

    >>> arm = random_chain(48, seed=1)
    >>> arm.n, bool(arm.mass.sum() < 2.0)
    (48, True)
    """
    import numpy as np

    rng = np.random.default_rng(seed)

    def directions(k):
        v = rng.standard_normal((k, 3))
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    size = 1.0 / n
    c = 0.5 * size * rng.random((n, 1)) * directions(n)
    d = 0.5 * size * rng.random((n, 1)) * directions(n)
    mass = (1.0 + rng.random(n)) / n
    inertia = np.empty((n, 3, 3))
    for j in range(n):
        # a random mass distribution along three principal axes (A = m (y2 + z2), ...)
        x2, y2, z2 = (size * rng.uniform(0.2, 1.0, 3)) ** 2
        Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
        moments = mass[j] * np.array([y2 + z2, x2 + z2, x2 + y2])
        inertia[j] = Q @ np.diag(moments) @ Q.T
    inertia = 0.5 * (inertia + np.swapaxes(inertia, 1, 2))
    prismatic = np.array([t == "P" for t in rng.choice(list(joint_types), n)])
    reach = np.where(prismatic, 0.5 * size, np.pi)
    return Arm(axes=directions(n), c=c, d=d, mass=mass, inertia=inertia, prismatic=prismatic,
               distal=prismatic & (rng.random(n) < 0.5), limits=np.stack([-reach, reach], 1),
               gravity=[0.0, 0.0, -9.80665],
               name=f"random-chain-{n}", source=f"random_chain({n}, seed={seed})")
