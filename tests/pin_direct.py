"""A Pinocchio model built directly from an arm's numbers (no converter involved).

Every joint frame is base-aligned at the zero position and sits at the joint centre; joint k's
placement in joint k-1's frame is the translation b_0k; link k+1's inertia is attached to
joint k with lever c_0,k+1. A frame "hand" carries the tool frame at the hand point.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from zrp.arm import Arm


def build(arm: Arm) -> tuple[pin.Model, pin.Data, int]:
    """(model, data, hand frame id) in the arm's own units."""
    model = pin.Model()
    model.gravity = pin.Motion(np.asarray(arm.gravity, float), np.zeros(3))
    parent = 0
    offset = np.asarray(arm.origin, float)
    for j in range(arm.n):
        axis = np.asarray(arm.axes[j], float)
        joint = pin.JointModelPrismaticUnaligned(axis) if arm.prismatic[j] \
            else pin.JointModelRevoluteUnaligned(axis)
        placement = pin.SE3(np.eye(3), offset)
        parent = model.addJoint(parent, joint, placement, arm.joint_names[j])
        inertia = pin.Inertia(float(arm.mass[j]), np.asarray(arm.c[j], float),
                              np.asarray(arm.inertia[j], float))
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        offset = np.asarray(arm.b[j], float)
    hand = pin.Frame("hand", parent, model.getFrameId(arm.joint_names[-1]),
                     pin.SE3(np.asarray(arm.hand_rotation, float), offset), pin.FrameType.OP_FRAME)
    fid = model.addFrame(hand)
    return model, model.createData(), fid


def hand_fext(model: pin.Model, data: pin.Data, q: np.ndarray, wrench: np.ndarray) -> list:
    """Pinocchio's ``fext`` for a wrench (force, moment) applied to the hand at h, base axes.

    Pinocchio takes external forces per joint, in that joint's local frame about its origin;
    the hand is carried by the last joint and h is the origin of the frame "hand".
    """
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    jid = model.njoints - 1
    oMi = data.oMi[jid]
    h = data.oMf[model.getFrameId("hand")].translation
    force, moment = wrench[:3], wrench[3:]
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    fext[jid] = pin.Force(oMi.rotation.T @ force,
                          oMi.rotation.T @ (moment + np.cross(h - oMi.translation, force)))
    return fext
