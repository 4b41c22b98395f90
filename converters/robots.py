"""Real robots from the example-robot-data package, as ZRP arms.

example-robot-data (``pip install example-robot-data``) installs its URDFs under
``cmeel.prefix/share/example-robot-data/robots`` in site-packages. Each robot here names the
URDF, the base link and the tip link (the hand frame) :func:`load_robot` imports it with:

========  =======================================  ===========================================
name      base link -> tip link                    notes
========  =======================================  ===========================================
ur3       base_link -> tool0                       Universal Robots, tool0 = the tool flange
ur5       base_link -> tool0                       (ee_link, a second flange frame, is lumped)
ur10      base_link -> tool0
panda     panda_link0 -> panda_hand_tcp            Franka Emika Panda with its hand; the two
                                                   fingers (prismatic, one a mimic) are locked
                                                   at 0 and lumped into the hand; the tool
                                                   frame is the TCP between the fingertips
kinova    base -> j2s6s200_end_effector            Kinova Jaco 2 (6 dof, continuous joints);
                                                   the fixed fingers are lumped
z1        link00 -> gripperStator                  Unitree Z1; the gripper joint is locked
so100     base -> gripper                          SO-100; the jaw joint is locked
so101     base_link -> gripper_frame_link          SO-101; the jaw joint is locked
xarm7     link_base -> link_eef                    UFactory xArm 7
========  =======================================  ===========================================
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from zrp.arm import Arm
from zrp.errors import ModelError

_SUBDIR = Path("cmeel.prefix") / "share" / "example-robot-data" / "robots"


@dataclass(frozen=True)
class Robot:
    """A robot of example-robot-data: its URDF (relative to the robots directory) and chain."""

    name: str
    urdf: str
    base_link: str
    tip_link: str
    description: str


ROBOTS = {
    r.name: r
    for r in (
        Robot("ur3", "ur_description/urdf/ur3_robot.urdf", "base_link", "tool0",
              "Universal Robots UR3"),
        Robot("ur5", "ur_description/urdf/ur5_robot.urdf", "base_link", "tool0",
              "Universal Robots UR5"),
        Robot("ur10", "ur_description/urdf/ur10_robot.urdf", "base_link", "tool0",
              "Universal Robots UR10"),
        Robot("panda", "panda_description/urdf/panda.urdf", "panda_link0", "panda_hand_tcp",
              "Franka Emika Panda, fingers locked at 0"),
        Robot("kinova", "kinova_description/robots/kinova.urdf", "base",
              "j2s6s200_end_effector", "Kinova Jaco 2, 6 dof"),
        Robot("z1", "z1_description/urdf/z1.urdf", "link00", "gripperStator",
              "Unitree Z1, gripper locked"),
        Robot("so100", "so_arm_description/urdf/so100.urdf", "base", "gripper",
              "SO-100, jaw locked"),
        Robot("so101", "so_arm_description/urdf/so101.urdf", "base_link", "gripper_frame_link",
              "SO-101, jaw locked"),
        Robot("xarm7", "xarm_description/urdf/xarm7.urdf", "link_base", "link_eef",
              "UFactory xArm 7"),
    )
}


def robots_dir() -> Path:
    """example-robot-data's ``robots`` directory.

    Raises:
        ModelError: example-robot-data is not installed.
    """
    for entry in sys.path:
        candidate = Path(entry or ".") / _SUBDIR
        if candidate.is_dir():
            return candidate
    raise ModelError(
        "example-robot-data is not installed (pip install example-robot-data); it provides "
        "the robots " + ", ".join(ROBOTS)
    )


def robot_names() -> list[str]:
    """Names of the robots :func:`load_robot` knows."""
    return list(ROBOTS)


def robot(name: str) -> Robot:
    """The record of a known robot (URDF, base and tip links).

    Raises:
        ModelError: an unknown name, listing the valid ones.
    """
    try:
        return ROBOTS[name]
    except KeyError:
        raise ModelError(f"unknown robot {name!r}; valid: {', '.join(ROBOTS)}") from None


def robot_path(name: str) -> Path:
    """Path of a known robot's URDF.

    Raises:
        ModelError: unknown name (listing the valid ones), example-robot-data not installed,
            or the file missing from the installed version.
    """
    path = robots_dir() / robot(name).urdf
    if not path.is_file():
        raise ModelError(f"robot {name!r}: {path} is missing from the installed "
                         f"example-robot-data")
    return path


def load_robot(name: str) -> Arm:
    """A known robot as a ZRP arm (SI), imported with :func:`zrp.converters.from_urdf` from its
    base link to its tip link (see the module docstring)."""
    from .urdf import from_urdf

    r = robot(name)
    return from_urdf(robot_path(name), base_link=r.base_link, tip_link=r.tip_link)
