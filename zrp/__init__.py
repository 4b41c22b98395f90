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

import os as _os
import sys as _sys

if _os.path.basename(_sys.argv[0]) == "zrp" or getattr(_sys, "orig_argv", [])[1:3] == [
        "-m", "zrp.cli"]:  # the command: a Ctrl-C while numpy and numba load is one line too
    import signal as _signal

    def _interrupted(signum, frame):  # until zrp.cli.main installs its own handler
        _sys.stderr.write("interrupted\n")
        _os._exit(130)

    _signal.signal(_signal.SIGINT, _interrupted)

from . import examples
from .arm import Arm
from .errors import IKError, ModelError, NonPhysicalInertiaWarning, StateError
from .formats import load, save
from .io import dump, dumps, loads
from .robot import Frame, Robot
from .units import SI, Units

__version__ = "0.1.0"

# Several modules share their name with their main function (zrp.inverse_dynamics is both);
# importing the functions here makes the package attribute the function, always.
from .derivatives import forward_dynamics_derivatives, inverse_dynamics_derivatives
from .direct_dynamics import bias_forces, forward_dynamics, mass_matrix, mass_matrix_and_bias
from .ik import (
    follow_path,
    inverse_kinematics,
    inverse_kinematics_branches,
    joint_accelerations,
    joint_rates,
)
from .inverse_dynamics import hand_driven_inverse_dynamics, inverse_dynamics, joint_reactions
from .jacobian import jacobian, jacobian_dot
from .kinematics import forward_kinematics, joint_frames, link_poses, tool_pose
from .regressor import base_parameters, inertial_parameters, regressor
from .simulate import SimulationResult, sampled_torque, simulate
from .trajectory import hand_trajectory
from .trees import (
    center_of_mass,
    center_of_mass_jacobian,
    centroidal_momentum_matrix,
    frame_jacobian,
    frame_poses,
)

__all__ = [
    "Arm", "Frame", "IKError", "ModelError", "NonPhysicalInertiaWarning", "Robot", "SI",
    "StateError", "Units",
    "dump", "dumps", "examples", "load", "loads", "save",
    "bias_forces", "forward_dynamics", "mass_matrix", "mass_matrix_and_bias",
    "forward_dynamics_derivatives", "inverse_dynamics_derivatives",
    "follow_path", "inverse_kinematics", "inverse_kinematics_branches", "joint_accelerations",
    "joint_rates",
    "hand_driven_inverse_dynamics", "inverse_dynamics", "joint_reactions",
    "jacobian", "jacobian_dot", "forward_kinematics", "joint_frames", "link_poses", "tool_pose",
    "base_parameters", "inertial_parameters", "regressor",
    "SimulationResult", "sampled_torque", "simulate", "hand_trajectory",
    "center_of_mass", "center_of_mass_jacobian", "centroidal_momentum_matrix", "frame_jacobian",
    "frame_poses",
]

# A source checkout keeps converters/ and validation/ beside zrp/; installed, pyproject.toml maps
# them to the subpackages zrp.converters and zrp.validation. Let a checkout import them by the
# same names (no effect on an installed copy, whose zrp/ holds both).
_checkout = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))
if _os.path.isfile(_os.path.join(_checkout, "pyproject.toml")) and _os.path.isfile(
        _os.path.join(_checkout, "converters", "__init__.py")):
    __path__.append(_checkout)
