"""Joint reactions N_k, T_k (eqs 14, 15) against Pinocchio's transmitted joint forces.

After ``rnea``, Pinocchio's ``data.f[i]`` is the spatial force that body i receives from its
parent through joint i, in joint i's local frame, about that frame's origin. In the
``pin_direct`` model, joint i's frame is fixed in link k+1 (k = i) at the joint centre, so
``data.f[i]`` is zrp's (N_k, T_k) about the distal centre; for a prismatic joint whose collar
is on link k (proximal) zrp takes the moment about the centre point fixed in link k, which is
the joint's placement in the parent's frame, and the Pinocchio moment is moved there.

Relative errors per state, against the size of that state's reaction wrenches
S = max(L max |N_pin|, max |T_pin|), L the arm's reach: L max |N - N_pin| / S and
max |T - T_pin| / S (a moment about a joint centre is a difference of terms of size
reach x force, and a force may vanish, e.g. a link spinning about its mass centre).
"""

from __future__ import annotations

import numpy as np
import pin_direct
import pinocchio as pin
from hypothesis import given
from hypothesis import strategies as st
from test_inverse_dynamics import pin_hand_motion, random_wrenches
from zrp.validation.states import random_states
from zrp.validation.strategies import arms

import zrp
from zrp.inverse_dynamics import hand_driven_inverse_dynamics, inverse_dynamics, joint_reactions

# zrp's star-form reactions and Pinocchio's transmitted forces are equivalent recursions in
# double precision; the worst seen is ~1e-14 relative, so 1e-9 (the required bar) is safe.
RTOL_ENGINE = 1e-9
# Flipping a collar must not change the actuator forces: only round-off may.
RTOL_COLLAR_TAU = 1e-12
STATES_PER_ARM = 24
seeds = st.integers(0, 2**32 - 1)


def reach(arm) -> float:
    """Largest distance the chain spans: its body vectors plus the prismatic strokes."""
    stroke = 0.5 / arm.units.length_to_si  # random_states' prismatic range
    return float(np.linalg.norm(arm.b, axis=1).sum() + stroke * arm.prismatic.sum())


def pin_reactions(arm, q, qd, qdd, wrench=None):
    """(N, T) of every joint, base axes, about zrp's joint centres, from Pinocchio."""
    model, data, _ = pin_direct.build(arm)
    count, n = q.shape
    N = np.empty((count, n, 3))
    T = np.empty((count, n, 3))
    for s in range(count):
        if wrench is None:
            pin.rnea(model, data, q[s], qd[s], qdd[s])
        else:
            fext = pin_direct.hand_fext(model, data, q[s], wrench[s])
            pin.rnea(model, data, q[s], qd[s], qdd[s], fext)
        pin.forwardKinematics(model, data, q[s])  # rnea does not update data.oMi
        for j in range(n):
            oMi = data.oMi[j + 1]
            force = oMi.rotation @ data.f[j + 1].linear
            moment = oMi.rotation @ data.f[j + 1].angular  # about oMi.translation
            if arm.prismatic[j] and not arm.distal[j]:
                # the centre fixed in link k: joint k's placement in its parent's frame
                centre = data.oMi[j].act(model.jointPlacements[j + 1].translation)
                moment = moment + np.cross(oMi.translation - centre, force)
            N[s, j] = force
            T[s, j] = moment
    return N, T


def reaction_errors(arm, ours, ref) -> tuple[float, float]:
    (N, T), (Np, Tp) = ours, ref
    L = reach(arm)
    scale = np.maximum(L * np.abs(Np).max(axis=(1, 2)), np.abs(Tp).max(axis=(1, 2)))
    err_n = L * np.abs(N - Np).max(axis=(1, 2)) / scale
    err_t = np.abs(T - Tp).max(axis=(1, 2)) / scale
    return float(err_n.max()), float(err_t.max())


@given(arms(), seeds, st.booleans())
def test_reactions_match_pinocchio_transmitted_forces(arm, seed, loaded):
    """Mixed arms, random collars, gravity on or off, with or without a hand wrench."""
    q, qd, qdd = random_states(arm, STATES_PER_ARM, seed)
    wrench = random_wrenches(arm, STATES_PER_ARM, seed) if loaded else None
    ours = joint_reactions(arm, q, qd, qdd, hand_wrench=wrench)
    err_n, err_t = reaction_errors(arm, ours, pin_reactions(arm, q, qd, qdd, wrench))
    assert err_n < RTOL_ENGINE
    assert err_t < RTOL_ENGINE


def _axes(arm, q) -> np.ndarray:
    """u_k in base axes, (N, n, 3), from Pinocchio's joint frames."""
    model, data, _ = pin_direct.build(arm)
    out = np.empty(q.shape + (3,))
    for s in range(len(q)):
        pin.forwardKinematics(model, data, q[s])
        out[s] = [data.oMi[j + 1].rotation @ arm.axes[j] for j in range(arm.n)]
    return out


@given(arms(min_joints=2, max_joints=5).filter(lambda a: a.prismatic.any()), seeds)
def test_collar_changes_reactions_not_actuator_forces(arm, seed):
    """Eqs 7, 8: moving every prismatic collar to the other link leaves tau (both recursions)
    and N unchanged and moves T_k by (q_k u_k) x N_k; both placements agree with Pinocchio."""
    flipped = arm.replace(distal=arm.prismatic & ~arm.distal)
    q, qd, qdd = random_states(arm, STATES_PER_ARM, seed)
    tau = inverse_dynamics(arm, q, qd, qdd)
    scale = np.abs(tau).max()
    np.testing.assert_allclose(inverse_dynamics(flipped, q, qd, qdd), tau, rtol=0,
                               atol=RTOL_COLLAR_TAU * scale)
    motion = pin_hand_motion(arm, q, qd, qdd)
    np.testing.assert_allclose(hand_driven_inverse_dynamics(flipped, q, qd, qdd, *motion),
                               tau, rtol=0, atol=RTOL_ENGINE * scale)

    N, T = joint_reactions(arm, q, qd, qdd)
    N2, T2 = joint_reactions(flipped, q, qd, qdd)
    wrench_scale = reach(arm) * np.abs(N).max() + np.abs(T).max()
    np.testing.assert_allclose(N2, N, rtol=0, atol=RTOL_COLLAR_TAU * np.abs(N).max())
    # T_proximal - T_distal = (q_k u_k) x N_k at prismatic joints, nothing elsewhere
    sign = np.where(arm.distal, 1.0, -1.0)[None, :, None]  # flipped is proximal where arm is distal
    shift = sign * q[:, :, None] * np.cross(_axes(arm, q), N)
    shift[:, ~arm.prismatic] = 0.0
    np.testing.assert_allclose(T2 - T, shift, rtol=0, atol=RTOL_COLLAR_TAU * wrench_scale)
    for a, ours in ((arm, (N, T)), (flipped, (N2, T2))):
        err_n, err_t = reaction_errors(a, ours, pin_reactions(a, q, qd, qdd))
        assert err_n < RTOL_ENGINE and err_t < RTOL_ENGINE


def test_collar_moves_the_reaction_moment_of_a_sliding_joint():
    """An arm R-P-R whose slider carries a sideways load: at q_2 = 0.3 m the two collars give
    moments about points 0.3 m apart, so T_2 differs by 0.3 u_2 x N_2 (not zero here)."""
    base = dict(axes=[[0, 0, 1.0], [1.0, 0, 0], [0, 1.0, 0]],
                c=[[0.1, 0, 0], [0.2, 0.1, 0], [0, 0.1, 0.1]],
                d=[[0.1, 0, 0], [0.2, 0, 0], [0, 0.1, 0]], mass=[1.0, 2.0, 1.5],
                inertia=[np.eye(3) * 0.01] * 3, prismatic=[False, True, False],
                gravity=[0, 0, -9.81])
    proximal = zrp.Arm(**base, distal=[False, False, False])
    distal = zrp.Arm(**base, distal=[False, True, False])
    q, qd, qdd = np.array([0.4, 0.3, -0.2]), np.array([0.5, 0.2, 0.1]), np.zeros(3)
    Np, Tp = joint_reactions(proximal, q, qd, qdd)
    Nd, Td = joint_reactions(distal, q, qd, qdd)
    u2 = _axes(proximal, q[None])[0, 1]
    assert np.linalg.norm(np.cross(u2, Nd[1])) > 1.0  # a real sideways load, newtons
    np.testing.assert_allclose(Tp[1] - Td[1], 0.3 * np.cross(u2, Nd[1]), rtol=1e-12, atol=0)
    np.testing.assert_allclose(inverse_dynamics(proximal, q, qd, qdd),
                               inverse_dynamics(distal, q, qd, qdd), rtol=1e-12, atol=0)
    for a, ours in ((proximal, (Np, Tp)), (distal, (Nd, Td))):
        err_n, err_t = reaction_errors(a, [x[None] for x in ours],
                                       pin_reactions(a, q[None], qd[None], qdd[None]))
        assert err_n < RTOL_ENGINE and err_t < RTOL_ENGINE


@given(arms(max_joints=5), seeds)
def test_reaction_along_the_axis_is_the_actuator_force(arm, seed):
    """Eq 16: f_k = T_k . u_k (revolute), N_k . u_k (prismatic), u_k from Pinocchio's frames."""
    q, qd, qdd = random_states(arm, 8, seed)
    N, T = joint_reactions(arm, q, qd, qdd)
    tau = inverse_dynamics(arm, q, qd, qdd)
    model, data, _ = pin_direct.build(arm)
    for s in range(len(q)):
        pin.forwardKinematics(model, data, q[s])
        for j in range(arm.n):
            u = data.oMi[j + 1].rotation @ arm.axes[j]
            along = (N if arm.prismatic[j] else T)[s, j] @ u
            scale = np.abs(T[s]).max() + reach(arm) * np.abs(N[s]).max()
            assert abs(along - tau[s, j]) < RTOL_ENGINE * scale


def test_paper_arm_at_rest_carries_the_weights(puma):
    """At rest at q = 0, joint k carries the weight of links k+1..7 straight up (Table 2:
    10, 16, 12, 1, 1, 6 lbf), and the moment of those weights about its centre."""
    zero = np.zeros(6)
    N, T = joint_reactions(puma, zero, zero, zero)
    weights = np.array([10.0, 16.0, 12.0, 1.0, 1.0, 6.0])
    beyond = weights[::-1].cumsum()[::-1]  # 46, 36, 20, 8, 7, 6
    np.testing.assert_allclose(N, np.c_[np.zeros((6, 2)), beyond], atol=1e-12 * 46)
    # T_3 balances the moment of the weights of links 4..7 about joint 3's centre
    G = puma.mass_centres
    centre = puma.joint_centres[2]
    expected = sum(np.cross(G[k] - centre, [0.0, 0.0, -weights[k]]) for k in range(2, 6))
    np.testing.assert_allclose(T[2], -expected, atol=1e-12 * 468)
