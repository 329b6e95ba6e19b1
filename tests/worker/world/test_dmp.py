"""The DMP's precomputed linear map against the model's integration loop."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from worker.world.config import WorldConfig
from worker.world.dmp import rollout_matrix, rollout_reference
from worker.world.kinematics import Kinematics

CFG = WorldConfig()
unit = st.floats(-1, 1, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    q0=arrays(float, 3, elements=st.floats(-4, 4)),
    g=arrays(float, 3, elements=unit),
    w=arrays(float, (3, 3), elements=unit),
)
def test_linear_map_equals_the_spec_loop(q0, g, w):
    M = rollout_matrix(CFG)
    inputs = np.vstack((q0, np.pi * g, np.pi * w.T))  # (5, 3): q0, g, w0, w1, w2 per joint
    ref = rollout_reference(CFG, q0, np.pi * g, np.pi * w)
    np.testing.assert_allclose(M @ inputs, ref, atol=1e-12)


def test_zero_weights_end_each_joint_near_its_goal():
    policy = np.zeros((1, 13))
    policy[0, [3, 7, 11]] = [0.5, -0.3, 0.8]  # goals g_i of the three joints
    angles = Kinematics(CFG).joint_angles(policy)  # (1, 3, T)
    goals = np.pi * np.array([0.5, -0.3, 0.8])
    end = angles[0, :, -1]
    # From rest, a critically damped DMP covers ~95% of the way in one second.
    assert np.all(np.abs(end - goals) < 0.06 * np.abs(goals))
    assert np.all(np.sign(end) == np.sign(goals))


@settings(max_examples=40, deadline=None)
@given(arrays(float, (3, 13), elements=unit))
def test_chained_primitives_start_where_the_previous_ended(policy):
    kin = Kinematics(CFG)
    angles = kin.joint_angles(policy)
    q = np.zeros(3)
    for k in range(3):
        ref = rollout_reference(
            CFG, q, np.pi * policy[k, [3, 7, 11]], np.pi * policy[k, :12].reshape(3, 4)[:, :3]
        )
        np.testing.assert_allclose(angles[k].T, ref, atol=1e-10)
        q = ref[-1]
