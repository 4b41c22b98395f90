"""The joint-torque regressor and the inertial parameters (zrp.regressor).

Checked against zrp's own inverse dynamics (the same equations with the parameters put back:
Y pi = tau) and against Pinocchio's ``computeJointTorqueRegressor`` and
``Inertia.toDynamicParameters`` on the model ``pin_direct.build`` makes from the arm's numbers,
whose joint frames are base-aligned at the joint centres: there the two regressors are the same
matrix, entry by entry.
"""

from __future__ import annotations

import numpy as np
import pin_direct
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st
from zrp.validation.states import random_states
from zrp.validation.strategies import arms

import zrp
from zrp.errors import StateError
from zrp.regressor import base_parameters, inertial_parameters, regressor

# Y pi and the recursion of inverse_dynamics are the same sums in another order: round-off only
# (worst seen on the hypothesis arms ~1e-15 of the largest torque).
RTOL_SAME_SUMS = 1e-12
# Pinocchio builds the same matrix by its own recursion (spatial algebra); worst seen ~1e-15
# of the largest entry.
RTOL_PINOCCHIO = 1e-10
STATES = 8
seeds = st.integers(0, 2**32 - 1)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


@given(arms(), seeds)
def test_regressor_times_parameters_is_inverse_dynamics(arm, seed):
    q, qd, qdd = random_states(arm, STATES, seed)
    Y = regressor(arm, q, qd, qdd)
    assert Y.shape == (STATES, arm.n, 10 * arm.n)
    tau = zrp.inverse_dynamics(arm, q, qd, qdd)
    for i in range(STATES):
        assert _rel(Y[i] @ inertial_parameters(arm).ravel(), tau[i]) < RTOL_SAME_SUMS


@given(arms(), seeds)
def test_regressor_equals_pinocchio(arm, seed):
    model, data, _ = pin_direct.build(arm)
    q, qd, qdd = random_states(arm, 3, seed)
    Y = regressor(arm, q, qd, qdd)
    for i in range(3):
        ref = pin.computeJointTorqueRegressor(model, data, q[i], qd[i], qdd[i])
        assert _rel(Y[i], ref) < RTOL_PINOCCHIO
    pins = np.array([model.inertias[j + 1].toDynamicParameters() for j in range(arm.n)])
    assert _rel(inertial_parameters(arm), pins) < RTOL_PINOCCHIO


@given(arms(joint_types="P", max_joints=4), seeds)
def test_prismatic_arms_and_both_collars(arm, seed):
    # the strategy draws proximal and distal collars; the torques do not depend on them
    model, data, _ = pin_direct.build(arm)
    q, qd, qdd = random_states(arm, 2, seed)
    Y = regressor(arm, q, qd, qdd)
    other = arm.replace(distal=~np.asarray(arm.distal))
    assert np.array_equal(regressor(other, q, qd, qdd), Y)
    for i in range(2):
        ref = pin.computeJointTorqueRegressor(model, data, q[i], qd[i], qdd[i])
        assert _rel(Y[i], ref) < RTOL_PINOCCHIO


@given(arms(max_joints=6), seeds)
def test_hand_wrench_is_left_out(arm, seed):
    """tau with a hand wrench w is Y pi - J^T w: the regressor is that of the free arm."""
    q, qd, qdd = random_states(arm, 3, seed)
    w = np.random.default_rng(seed).standard_normal((3, 6)) * 10.0
    tau = zrp.inverse_dynamics(arm, q, qd, qdd, hand_wrench=w)
    J = zrp.jacobian(arm, q)
    Ypi = regressor(arm, q, qd, qdd) @ inertial_parameters(arm).ravel()
    for i in range(3):
        assert _rel(Ypi[i] - J[i].T @ w[i], tau[i]) < RTOL_SAME_SUMS


def test_batch_shapes_gravity_and_bad_input(puma):
    q = np.zeros((2, 3, 6))
    assert regressor(puma, q, 0.0 * q, 0.0 * q).shape == (2, 3, 6, 60)
    Y0 = regressor(puma, np.zeros(6), np.zeros(6), np.zeros(6), gravity=np.zeros(3))
    assert np.array_equal(Y0, np.zeros((6, 60)))  # at rest without gravity: no torque at all
    with pytest.raises(StateError, match="q has shape"):
        regressor(puma, np.zeros(5), np.zeros(6), np.zeros(6))
    with pytest.raises(StateError, match="NaN"):
        regressor(puma, np.full(6, np.nan), np.zeros(6), np.zeros(6))


def test_base_parameters_of_the_paper_arm(puma):
    """The 6R arm of the paper has 36 identifiable combinations of its 60 parameters, the
    count known for PUMA-type arms; a change outside them moves no torque, one inside does."""
    bp = base_parameters(puma)
    assert bp.rank == 36 and len(bp.independent) == 36
    # link 2 turns about joint 1's axis z only: its inertia about x and y is never seen
    invisible = np.zeros((6, 10))
    invisible[0, 4] = 1.0  # I_xx of link 2
    assert not bp.observable(invisible)
    visible = np.zeros((6, 10))
    visible[0, 9] = 1.0  # I_zz of link 2, about joint 1's axis
    assert bp.observable(visible)
    q, qd, qdd = random_states(puma, 50, 3)
    Y = regressor(puma, q, qd, qdd)
    assert np.abs(Y @ invisible.ravel()).max() < 1e-12 * np.abs(Y).max()
    # a unit I_zz at accelerations of ~1 rad/s^2 needs torques of ~1
    assert np.abs(Y @ visible.ravel()).max() > 0.5


@given(arms(max_joints=5), seeds)
def test_null_space_of_base_parameters_moves_no_torque(arm, seed):
    bp = base_parameters(arm)
    null = np.linalg.svd(bp.basis, full_matrices=True)[2][bp.rank:]
    q, qd, qdd = random_states(arm, 20, seed)
    Y = regressor(arm, q, qd, qdd).reshape(-1, 10 * arm.n)
    scale = np.where(bp.scale > 0, bp.scale, 1.0)
    for v in null:
        dpi = v / scale  # back from the scaled parameters
        assert np.abs(Y @ dpi).max() <= 1e-8 * np.abs(Y).max() * np.abs(dpi).max()
