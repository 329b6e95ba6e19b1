"""The world as the learners see it: spec numbers, bad input, properties, the reachability table."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from worker.world import SPACES, TOTAL_DIM, World, WorldConfig

WORLD = World()
unit = st.floats(-1, 1, allow_nan=False)
policies = st.integers(1, 6).flatmap(lambda n: arrays(float, (n, 13), elements=unit))


def test_reset_tip():
    np.testing.assert_allclose(WORLD.reset_tip, [0.99, 0.0, 0.0], atol=1e-15)


def test_outcome_spaces_as_data():
    assert [s.name for s in SPACES] == [f"Omega{i}" for i in range(6)]
    assert [s.dim for s in SPACES] == [3, 3, 4, 3, 3, 2]
    assert TOTAL_DIM == 18
    assert SPACES[0].lo == (-1.0, -1.0, -0.2) and SPACES[0].hi == (1.0, 1.0, 1.0)
    assert SPACES[2].components == ("xa", "ya", "xb", "yb")


@pytest.mark.parametrize(
    ("policy", "message"),
    [
        (np.zeros(12), "multiple of 13"),
        (np.zeros((2, 12)), "13"),
        (np.full(13, 1.5), "outside [-1, 1]"),
        (np.r_[np.zeros(12), np.nan], "NaN"),
        (np.r_[np.zeros(12), np.inf], "outside"),
        # (n, 13) float arrays, whose values the compiled records test
        (np.full((2, 13), -1.5), "outside [-1, 1]"),
        (np.r_[np.zeros(25), np.nan].reshape(2, 13), "NaN"),
        (np.r_[np.zeros(12), -np.inf].reshape(1, 13), "outside"),
        (np.zeros(0), "empty"),
        (np.zeros((0, 13)), "empty"),
        (np.zeros((1, 1, 13)), "shape"),
        ("abc", "number"),
    ],
)
def test_bad_policies_are_refused_with_the_problem_named(policy, message):
    with pytest.raises(ValueError, match="policy") as err:
        WORLD.execute(policy)
    assert message in str(err.value)


def test_flat_and_matrix_policies_agree():
    p = np.random.default_rng(1).uniform(-1, 1, (3, 13))
    a, b = WORLD.execute(p), WORLD.execute(p.ravel())
    np.testing.assert_array_equal(a.outcomes, b.outcomes)


def test_bad_config_names_the_field():
    with pytest.raises(ValueError, match="link_length"):
        WorldConfig(link_length=-1)
    with pytest.raises(ValueError, match="reset_angles"):
        WorldConfig(reset_angles=(0.0, 0.0))


@settings(max_examples=150, deadline=None)
@given(policies)
def test_record_k_is_the_last_record_of_the_first_k_primitives(policy):
    full = WORLD.execute(policy)
    for k in range(1, len(policy) + 1):
        part = WORLD.execute(policy[:k])
        np.testing.assert_array_equal(part.outcomes[-1], full.outcomes[k - 1])
        np.testing.assert_array_equal(part.reached[-1], full.reached[k - 1])


@settings(max_examples=150, deadline=None)
@given(policies)
def test_same_policy_same_records_and_outcomes_inside_bounds(policy):
    a, b = WORLD.execute(policy), WORLD.execute(policy.copy())
    np.testing.assert_array_equal(a.outcomes, b.outcomes)
    assert np.array_equal(np.isnan(a.outcomes), np.isnan(b.outcomes))
    for s in SPACES:
        vals = a.outcomes[a.reached[:, s.index], s.slice]
        assert not np.isnan(vals).any()
        assert (vals >= np.array(s.lo) - 1e-12).all() and (vals <= np.array(s.hi) + 1e-12).all()
        assert np.isnan(a.outcomes[~a.reached[:, s.index], s.slice]).all()


@settings(max_examples=100, deadline=None)
@given(policies)
def test_the_floor_holds_and_the_tip_stays_in_its_disk(policy):
    traj = WORLD.execute(policy, trajectory=True).trajectory
    assert traj is not None
    assert (traj.tip[:, 2] >= -0.2).all()
    assert (np.hypot(traj.tip[:, 0], traj.tip[:, 1]) <= 0.99 + 1e-12).all()
    assert (traj.contacts.pen[:, 2] >= -0.2).all()


def test_trajectory_agrees_with_the_records():
    rng = np.random.default_rng(3)
    seen = 0
    for _ in range(400):
        p = rng.uniform(-1, 1, (4, 13))
        ex = WORLD.execute(p, trajectory=True)
        tr = ex.trajectory
        ends = slice(tr.steps_per_primitive - 1, None, tr.steps_per_primitive)
        np.testing.assert_array_equal(tr.tip[ends], ex.outcomes[:, SPACES[0].slice])
        held = ex.reached[:, 1]
        np.testing.assert_array_equal(
            tr.contacts.pen[ends][held], ex.outcomes[held, SPACES[1].slice]
        )
        moved = ex.reached[:, 5]
        np.testing.assert_array_equal(
            tr.character[ends][moved], ex.outcomes[moved, SPACES[5].slice]
        )
        seen += held.any()
    assert seen > 5  # the comparison above was exercised on pen-holding policies


# docs/model.md, "The hierarchy": share of 1,000 uniform random policies of each size reaching
# each space.
# It was measured by drawing sizes 1, 2, 3, 4 in turn from numpy.random.default_rng(0), 1,000
# policies each (sizes 1, 2 and 4 are printed there); with that stream every figure is
# reproduced exactly, so any rule that changes a single outcome in 4,000 breaks this test.
SPEC_TABLE = {
    1: (100, 2.4, 0.0, 3.1, 7.2, 9.4),
    2: (100, 3.7, 0.1, 7.7, 15.3, 20.1),
    4: (100, 5.9, 1.1, 18.8, 28.6, 37.7),
}


def test_the_reachability_table_of_the_spec():
    rng = np.random.default_rng(0)
    measured = {}
    for size in (1, 2, 3, 4):
        counts = np.zeros(6)
        for _ in range(1000):
            counts += WORLD.execute(rng.uniform(-1, 1, (size, 13))).reached[-1]
        measured[size] = counts / 10
    for size, expected in SPEC_TABLE.items():
        np.testing.assert_allclose(measured[size], expected, atol=0.05, err_msg=f"size {size}")


@settings(max_examples=60, deadline=None)
@given(
    arrays(float, st.tuples(st.integers(1, 8), st.just(13)), elements=st.floats(-1, 1)),
    st.lists(st.sampled_from([-1.0, -0.5, 0.0, 0.3, 1.0]), min_size=8, max_size=8),
)
def test_the_compiled_records_are_the_step_by_step_path_s(policy, heights):
    """``execute`` without a trajectory (one compiled call: tips, contacts' records, the
    finiteness test) gives the records of the step-by-step path a trajectory takes, bit for
    bit, heights at and around the floor included (pressing, breaking, drawing)."""
    policy = policy.copy()
    policy[:, -1] = heights[: policy.shape[0]]
    world = World()
    fast, full = world.execute(policy), world.execute(policy, trajectory=True)
    assert fast.outcomes.tobytes() == full.outcomes.tobytes()
    assert fast.reached.dtype == full.reached.dtype and np.array_equal(fast.reached, full.reached)
    assert fast.trajectory is None


@settings(max_examples=40, deadline=None)
@given(arrays(float, st.tuples(st.integers(1, 6), st.just(26)), elements=st.floats(-1, 1)))
def test_a_strided_or_read_only_policy_executes_as_its_contiguous_copy(wide):
    """The execution reads a policy that is not C-contiguous (a column slice, a transpose's
    transpose) or not writeable as the contiguous copy of it, bit for bit; an ``Execution`` is
    still a frozen dataclass."""
    import dataclasses

    world = World()
    strided = wide[:, ::2]
    fortran = np.asfortranarray(wide[:, :13])
    frozen = wide[:, 13:].copy()
    frozen.flags.writeable = False
    for policy in (strided, fortran, frozen):
        got, want = world.execute(policy), world.execute(np.array(policy, order="C"))
        assert got.outcomes.tobytes() == want.outcomes.tobytes()
        assert np.array_equal(got.reached, want.reached) and got.trajectory is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        got.outcomes = want.outcomes  # type: ignore[misc]
    assert [f.name for f in dataclasses.fields(got)] == ["outcomes", "reached", "trajectory"]


def test_a_float64_policy_of_another_byte_order_or_with_metadata_executes_as_a_native_one():
    """Only numpy's own float64 dtype object takes the direct path; an equal dtype of another
    object (swapped bytes, metadata) executes as the native array of the same values."""
    policy = np.random.default_rng(4).uniform(-1, 1, (3, 13))
    want = WORLD.execute(policy)
    swapped = policy.astype(policy.dtype.newbyteorder())
    tagged = policy.astype(np.dtype(np.float64, metadata={"unit": "rad"}))
    for other in (swapped, tagged):
        got = WORLD.execute(other)
        assert got.outcomes.tobytes() == want.outcomes.tobytes()
        assert np.array_equal(got.reached, want.reached)
