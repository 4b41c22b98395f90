"""zrp as an :class:`zrp.validation.engine.Engine`: the arm converted to SI, zrp's batched
functions; and the paper's own direct dynamics as an engine of its own (``zrp-paper``).

zrp computes in the arm's own units; converting the arm once with :meth:`zrp.Arm.to_si` (all
factors in :mod:`zrp.units`) makes its results SI like every other engine's, with nothing to
convert afterwards. Every call is one batched call over all states. (The functions are
imported from their modules: ``zrp.jacobian`` and ``zrp.inverse_dynamics`` name both a module
and a function, and which one the package attribute is depends on import order.)
"""

from __future__ import annotations

import numpy as np

import zrp
from zrp import trees
from zrp.arm import Arm
from zrp.derivatives import forward_dynamics_derivatives, inverse_dynamics_derivatives
from zrp.direct_dynamics import bias_forces, forward_dynamics, mass_matrix, mass_matrix_and_bias
from zrp.inverse_dynamics import inverse_dynamics
from zrp.jacobian import jacobian
from zrp.kinematics import tool_pose
from zrp.robot import Robot


class ZrpEngine:
    """zrp's own algorithms on ``arm`` (see :mod:`zrp.validation.engine` for the conventions).

    Args:
        arm: the arm, in any units (converted to SI here).
        name: engine name in the run, e.g. ``"zrp[a.toml]"``; default: the registry's name.
        model: the model's name.
        notes: how the arm was obtained (e.g. imported from a URDF by ``zrp.converters.from_urdf``).
    """

    #: the engine's registry name (:mod:`zrp.validation.registry`)
    kind = "zrp"

    def __init__(self, arm: Arm, *, name: str | None = None, model: str | None = None,
                 notes: list[str] | None = None):
        self.arm = arm.to_si()
        self.name = self.kind if name is None else name
        self.version = zrp.__version__
        self.model = arm.name if model is None else model
        self.n = arm.n
        self.notes = list(notes or [])

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        return inverse_dynamics(self.arm, q, qd, qdd)

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return forward_dynamics(self.arm, q, qd, tau)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        return mass_matrix(self.arm, q)

    def bias_forces(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return bias_forces(self.arm, q, qd)

    def hand_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return tool_pose(self.arm, q)

    def hand_jacobian(self, q: np.ndarray) -> np.ndarray:
        return jacobian(self.arm, q)

    def inverse_dynamics_derivatives(self, q, qd, qdd) -> tuple[np.ndarray, np.ndarray]:
        return inverse_dynamics_derivatives(self.arm, q, qd, qdd)

    def forward_dynamics_derivatives(self, q, qd, tau) -> tuple[np.ndarray, ...]:
        return forward_dynamics_derivatives(self.arm, q, qd, tau)

    def read_back(self, base_link: str | None, tip_link: str):
        """The model it computes on: the description's arm itself (so a cause is never looked
        for in zrp's reading of a file, nor guessed from its torques)."""
        from .readback import ReadBack

        return ReadBack(self.arm, [])


class ZrpPaperEngine(ZrpEngine):
    """The paper's direct dynamics on ``arm``: H and C + g from one outward pass (eqs 40-44)
    and one inward pass (eqs 25-29) carrying the qdd coefficients
    (:func:`zrp.mass_matrix_and_bias`), and qdd from eq 39 by the LDL^T decomposition of H
    (``forward_dynamics(..., method="paper")``).

    zrp's own engine computes H by the composite-rigid-body recursion and qdd by the
    articulated-body one (``method="auto"`` takes it at every size), so without this engine no
    run would compare eqs 39-44 against the other libraries. The quantities of eq 39 (forward
    dynamics, the mass matrix, the bias forces) are the paper's method's, and the registry
    lists only these; the others are :class:`ZrpEngine`'s, there to make this a whole engine
    (its H checked against its own inverse dynamics, as every adapter's is), not compared.
    Arguments as for :class:`ZrpEngine`.
    """

    kind = "zrp-paper"

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return forward_dynamics(self.arm, q, qd, tau, method="paper")

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        return mass_matrix_and_bias(self.arm, q, np.zeros_like(np.asarray(q, dtype=float)))[0]

    def bias_forces(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return mass_matrix_and_bias(self.arm, q, qd)[1]


class ZrpRobotEngine:
    """zrp's tree algorithms (:mod:`zrp.trees`) on a whole robot, converted to SI; every call
    one batched call over all states.

    The robot's frames are its links and its named frames (:attr:`available_frames`); a run
    compares those every engine has (:meth:`use_frames`).

    Args:
        robot: the robot, in any units.
        name, model, notes: as for :class:`ZrpEngine`.
    """

    kind = "zrp"

    def __init__(self, robot: Robot, *, name: str | None = None, model: str | None = None,
                 notes: list[str] | None = None):
        self.robot = robot.to_si()
        self.name = self.kind if name is None else name
        self.version = zrp.__version__
        self.model = robot.name if model is None else model
        self.n = self.nv = self.robot.nv
        self.nq = self.robot.nq
        self.notes = list(notes or [])
        self.available_frames = list(dict.fromkeys(
            [*self.robot.links, *(f.name for f in self.robot.frames)]))
        self.frames = list(self.available_frames)

    def use_frames(self, names: list[str]) -> None:
        """Compute :meth:`frame_poses` and :meth:`frame_jacobians` of these frames, in order."""
        self.frames = list(names)

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        return trees.inverse_dynamics(self.robot, q, qd, qdd)

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return trees.forward_dynamics(self.robot, q, qd, tau)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        return trees.mass_matrix(self.robot, q)

    def bias_forces(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return trees.bias_forces(self.robot, q, qd)

    def frame_poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return trees.frame_poses(self.robot, q, self.frames)

    def frame_jacobians(self, q: np.ndarray) -> np.ndarray:
        return trees.frame_jacobian(self.robot, q, self.frames)

    def center_of_mass(self, q: np.ndarray) -> np.ndarray:
        return trees.center_of_mass(self.robot, q)

    def centroidal_momentum_matrix(self, q: np.ndarray) -> np.ndarray:
        return trees.centroidal_momentum_matrix(self.robot, q)


class ZrpPaperRobotEngine(ZrpRobotEngine):
    """The paper's method on a whole robot: qdd from H and C + g (eqs 39-44 on the tree)
    solved by a factorisation keeping the tree's sparsity (``forward_dynamics(...,
    method="paper")``). The registry lists forward dynamics and the mass matrix it is weighted
    by (zrp's composite-rigid-body H, the same as :class:`ZrpRobotEngine`'s)."""

    kind = "zrp-paper"

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return trees.forward_dynamics(self.robot, q, qd, tau, method="paper")
