"""The one-pass records against the step-by-step path (the tips, then the contacts' walk)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from worker.world import WorldConfig
from worker.world.records import CLEAN, OUT_OF_RANGE, pack_constants, records
from worker.world.world import World, only_finite_reached

configs = st.builds(
    lambda joints, basis, steps, half, radius, press: WorldConfig(
        n_joints=joints,
        reset_angles=(0.3,) * joints,
        n_basis=basis,
        steps=steps,
        joystick_half_side=half,
        grab_radius=radius,
        break_press=press,
    ),
    st.integers(1, 4),
    st.integers(2, 5),
    st.integers(1, 60),
    st.sampled_from([0.05, 0.2, 0.5]),
    st.sampled_from([0.05, 0.15, 0.6]),
    st.sampled_from([0.0, 0.2, 1.0]),
)


def step_by_step(world: World, policy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The records of ``Kinematics.tips`` and ``Contacts.simulate`` (a trajectory's path)."""
    execution = world.execute(policy, trajectory=True)
    return execution.outcomes, execution.reached


@settings(max_examples=120, deadline=None)
@given(configs, st.data())
def test_the_records_are_the_step_by_step_path_s_bit_for_bit(config, data):
    """Any arm (joints, basis functions, steps) and any objects' sizes: the same records, heights
    at and around the floor included (pressing, breaking, drawing)."""
    size = config.primitive_size
    n = data.draw(st.integers(1, 6))
    policy = data.draw(arrays(float, (n, size), elements=st.floats(-1, 1)))
    heights = data.draw(st.lists(st.sampled_from([-1.0, -0.5, -0.2, 0.0, 0.3, 1.0]), min_size=n))
    policy[:, -1] = heights[:n]
    world = World(config)
    table, steps, n_basis, n_joints = world._records_args
    outcomes, reached, status = records(policy, table, steps, n_basis, n_joints)
    if status != CLEAN:
        outcomes, reached = only_finite_reached(outcomes, reached)
    want_outcomes, want_reached = step_by_step(world, policy)
    assert outcomes.tobytes() == want_outcomes.tobytes()
    assert reached.dtype == want_reached.dtype and np.array_equal(reached, want_reached)


@settings(max_examples=40, deadline=None)
@given(arrays(float, st.tuples(st.integers(1, 4), st.just(13)), elements=st.floats(-1, 1)))
def test_a_value_outside_the_unit_interval_executes_nothing(policy):
    world = World()
    table, steps, n_basis, n_joints = world._records_args
    bad = policy.copy()
    bad[-1, 0] = np.nan
    assert records(bad, table, steps, n_basis, n_joints)[2] == OUT_OF_RANGE
    bad[-1, 0] = 1.0 + 2.0**-52
    assert records(bad, table, steps, n_basis, n_joints)[2] == OUT_OF_RANGE
    assert records(policy, table, steps, n_basis, n_joints)[2] == CLEAN


def test_the_constants_are_the_kernels_arguments_in_their_order():
    world = World(WorldConfig(steps=7, n_basis=4))
    kin, con = world._kinematics.kernel_args, world._contacts.kernel_args
    table = pack_constants(kin, con)
    drive_t, from_start, reset, _, L, floor = kin
    reset_tip, pen_rest, centres, half, r2, contact_floor, break_press = con
    want = [drive_t.ravel(), from_start, reset, reset_tip, pen_rest, centres.ravel()]
    want.append([L, floor, half, r2, contact_floor, break_press])
    assert table.tobytes() == np.concatenate(want).tobytes()
    assert table.shape == (5 * 7 + 7 + 3 + 18,)
