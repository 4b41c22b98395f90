"""zrp: manipulator kinematics and dynamics in the zero reference position description.

A reference implementation of K. Kazerounian and K. C. Gupta, "Manipulator dynamics using the
extended zero reference position description", following the paper equation by equation.

>>> import zrp
>>> arm = zrp.examples.puma_type()
>>> R, p = zrp.forward_kinematics(arm, [0.0] * 6)
>>> p.tolist()
[17.0, 10.0, -22.0]
"""

from __future__ import annotations

import importlib

from . import examples
from .arm import Arm
from .errors import IKError, ModelError, NonPhysicalInertiaWarning, StateError
from .io import dump, dumps, load, loads
from .units import SI, Units

__version__ = "0.1.0"

# Public functions, imported on first use so that `import zrp` stays fast (the dynamics
# kernels are compiled by numba when their module is first imported).
_LAZY = {
    "forward_kinematics": "kinematics",
    "joint_frames": "kinematics",
    "link_poses": "kinematics",
    "jacobian": "jacobian",
    "jacobian_dot": "jacobian",
    "inverse_kinematics": "ik",
    "joint_rates": "ik",
    "joint_accelerations": "ik",
    "follow_path": "ik",
    "hand_trajectory": "trajectory",
    "inverse_dynamics": "inverse_dynamics",
    "hand_driven_inverse_dynamics": "inverse_dynamics",
    "joint_reactions": "inverse_dynamics",
    "mass_matrix": "direct_dynamics",
    "bias_forces": "direct_dynamics",
    "mass_matrix_and_bias": "direct_dynamics",
    "forward_dynamics": "direct_dynamics",
    "simulate": "simulate",
}

__all__ = [
    "Arm", "IKError", "ModelError", "NonPhysicalInertiaWarning", "SI", "StateError", "Units",
    "dump", "dumps", "examples", "load", "loads", *_LAZY,
]


def __getattr__(name: str):
    if name in _LAZY:
        module = importlib.import_module(f".{_LAZY[name]}", __name__)
        value = getattr(module, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'zrp' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
