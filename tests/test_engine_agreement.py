"""zrp, Pinocchio and MuJoCo agree on random physically valid arms, quantity by quantity.

The engines are built as ``zrp validate`` builds them: zrp on the arm, Pinocchio on
``zrp.converters.to_urdf(arm)``, MuJoCo on ``zrp.converters.to_mjcf(arm)``; the error measure is the
harness's own (:func:`zrp.validation.compare.compare_values`).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from zrp.validation import mujoco_engine, pinocchio_engine, registry
from zrp.validation.compare import QUANTITIES
from zrp.validation.run import arm_effort_scale, compare_pair, evaluate
from zrp.validation.states import state_set
from zrp.validation.strategies import arms
from zrp.validation.zrp_engine import ZrpEngine

from zrp.arm import Arm

# The required agreement tolerance; double-precision engines on random arms differ by 1e-13 at
# worst (forward dynamics compared through the mass matrix, see zrp.validation.compare).
TOLERANCE = 1e-9
STATES = 50


def _disagreements(arm, count: int, seed: int) -> list[str]:
    engines = [ZrpEngine(arm, name="zrp"),
               pinocchio_engine.from_arm(arm, name="pinocchio"),
               mujoco_engine.from_arm(arm, name="mujoco")]
    s = state_set(arm.to_si(), count, seed)
    values = {e.name: evaluate(e, s)[0] for e in engines}
    out = []
    for q in QUANTITIES:
        for a, b in (("zrp", "pinocchio"), ("zrp", "mujoco"), ("pinocchio", "mujoco")):
            # the registry's tolerance: MuJoCo's derivatives are finite differences
            tol = max(registry.get(a).tolerance(q, TOLERANCE),
                      registry.get(b).tolerance(q, TOLERANCE))
            c = compare_pair(q, a, b, values[a], values[b], model=arm.name,
                             tolerance=tol, states=s, arm_scale=arm_effort_scale(arm))
            if not c.passed:
                out.append(f"{q} {c.pair}: {c.max_rel:.3g} at state {c.worst_index}: "
                           f"{c.worst_state}")
    return out


@settings(max_examples=200)
@given(arm=arms(), seed=st.integers(0, 2**32 - 1))
def test_three_engines_agree_on_random_arms(arm, seed):
    assert _disagreements(arm, STATES, seed) == []


@pytest.mark.slow
@settings(max_examples=2000)
@given(arm=arms(), seed=st.integers(0, 2**32 - 1))
def test_three_engines_agree_sweep(arm, seed):
    assert _disagreements(arm, 500, seed) == []


def test_coincident_joints_with_nearly_parallel_axes():
    # found by the sweep (exact numbers): two revolute joints at one point, axes 6.7e-4 rad
    # apart, no gravity, no lengths: every effort is small by cancellation (omega x I omega of
    # nearly isotropic bodies) and MuJoCo's round-off is 1e-15 N m, so efforts (and
    # accelerations, compared through M) are judged against the effort of a unit acceleration
    # of the whole arm (zrp.validation.run.arm_effort_scale)
    arm = Arm(
        axes=[[1.0, 0.0, 0.0], [0.9999997777685692, 0.0, 0.0006666804423575058]],
        c=np.zeros((2, 3)), d=np.zeros((2, 3)), mass=[1.0, 1.0],
        inertia=[np.eye(3) * 0.005000000000000001,
                 [[0.0020312500000000005, 3.786440922567996e-240, 6.448270461504868e-248],
                  [3.786440922567996e-240, 0.003125000000000012, -9.31322574615469e-11],
                  [6.448270461504868e-248, -9.31322574615469e-11, 0.0039062499999999896]]],
        prismatic=[False, False], gravity=[0.0, 0.0, 0.0],
        hand_axial=[1.0, 0.0, 0.0], hand_transverse=[0.0, 0.0, 1.0],
    )
    assert _disagreements(arm, 500, 0) == []


def test_principal_axes_a_hair_off_the_base_axes():
    # found by the sweep: principal axes turned by 1.2e-7 rad from the base axes. MuJoCo's
    # mj_setConst treats an inertial frame that close to the body frame as the body frame
    # (body_sameframe) and drops the rotation: the mass matrix is off by 2.6e-8 relative
    # unless the exact model keeps the flag cleared
    arm = Arm(
        axes=[[0.0, 0.7071067811865475, 0.7071067811865475]],
        c=np.zeros((1, 3)), d=np.zeros((1, 3)), mass=[1.0],
        inertia=[[[0.0020312500000000005, 3.786440922567996e-240, 6.448270461504868e-248],
                  [3.786440922567996e-240, 0.003125000000000012, -9.31322574615469e-11],
                  [6.448270461504868e-248, -9.31322574615469e-11, 0.0039062499999999896]]],
        prismatic=[False], gravity=[0.0, 0.0, 0.0],
        hand_axial=[1.0, 0.0, 0.0], hand_transverse=[0.0, 0.0, 1.0],
    )
    assert _disagreements(arm, 200, 0) == []
