"""The interest model's compiled per-iteration steps against the numpy they replaced, bit for
bit (hypothesis): an iteration's points added at once (``InterestModel.add_episode``, each raw
outcome normalized by the insert kernel) against ``add`` of each point after
``Metric.normalize``; mode 2's ``pick`` against ``np.searchsorted(np.cumsum(...))`` and its
``total`` against ``ndarray.sum``; the goal drawn in a box and mode 3's clipped aim against their
numpy expressions."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners.config import LearnerConfig
from worker.learners.distance import Metric
from worker.learners.interest_model import InterestModel
from worker.learners.interest_model_state import interest_model_state
from worker.learners.interest_tree import GOAL, OUTCOME, _aim, _in_box, pick, total
from worker.world.spaces import SPACES

# Raw outcomes inside and around each space's bounds (clipped after normalization), -0.0 and
# the bounds themselves; values with repeats and signs.
unit = st.one_of(st.sampled_from([0.0, -0.0, 1.0, 0.5, -0.25, 1.25]), st.floats(-0.5, 1.5))
value = st.one_of(st.sampled_from([0.0, -1.0, 0.5]), st.floats(-2, 2))
episode = st.tuples(
    st.integers(0, len(SPACES) - 1),  # goal space
    st.lists(unit, min_size=4, max_size=4),  # goal (normalized)
    value,
    st.integers(0, 1),  # strategy
    st.lists(  # credited points: space, position in it (mapped to raw units), novelty
        st.tuples(st.integers(0, len(SPACES) - 1), st.lists(unit, min_size=4, max_size=4), value),
        max_size=4,
    ),
)


def _raw(space: int, u: list[float]) -> np.ndarray:
    s = SPACES[space]
    return s.lo_array + np.array(u[: s.dim]) * (s.hi_array - s.lo_array)


@settings(max_examples=60, deadline=None)
@given(
    progress=st.sampled_from(["memory", "sgim-acts"]),
    threshold=st.integers(2, 8),
    episodes=st.lists(episode, min_size=1, max_size=60),
)
def test_an_episode_added_at_once_is_its_points_added_one_by_one(progress, threshold, episodes):
    config = LearnerConfig(progress=progress, interest_window=4, split_threshold=threshold)
    strategies, costs = ("policy", "procedure"), (1.0, 3.0)
    at_once = InterestModel(SPACES, strategies, costs, config)
    one_by_one = InterestModel(SPACES, strategies, costs, config)
    metrics = [Metric(s) for s in SPACES]
    for g, goal, v, s, credited in episodes:
        x = np.array(goal[: SPACES[g].dim])
        points = [(i, _raw(i, u)) for i, u, _ in credited]
        novelties = [d for _, _, d in credited]
        at_once.add_episode(g, x, v, s, points, novelties)
        one_by_one.add(g, x, v, s, GOAL)
        for (i, raw), d in zip(points, novelties, strict=True):
            one_by_one.add(i, metrics[i].normalize(raw), d, s, OUTCOME)
    a, b = interest_model_state(at_once), interest_model_state(one_by_one)
    assert a["table"].tobytes() == b["table"].tobytes()
    assert a["slot_node"].tolist() == b["slot_node"].tolist()
    assert a["slot_space"].tolist() == b["slot_space"].tolist()
    for ta, tb in zip(a["trees"], b["trees"], strict=True):
        assert ta.keys() == tb.keys()
        for name in ta:
            assert ta[name].dtype == tb[name].dtype and ta[name].tobytes() == tb[name].tobytes()


entry = st.one_of(st.sampled_from([0.0, -0.0, 1.0, 0.25, np.nan, np.inf, -1.0]), st.floats(-10, 10))


@settings(max_examples=300, deadline=None)
@given(st.lists(entry, min_size=1, max_size=200), st.floats(0, 1), st.booleans())
def test_pick_is_searchsorted_of_the_cumulative_sum(table, u, scaled):
    t = np.array(table)
    total = float(t.sum())
    target = u * total if scaled else u * 10 - 5
    expected = int(np.searchsorted(np.cumsum(t), target, side="right"))
    assert pick(t, target, np.empty(t.size)) == expected


bound = st.one_of(st.sampled_from([0.0, -0.0, 1.0, 0.5]), st.floats(0, 1))


@settings(max_examples=300, deadline=None)
@given(
    st.integers(1, 4).flatmap(
        lambda d: st.lists(st.tuples(bound, bound, st.floats(0, 1), entry), min_size=d, max_size=d)
    )
)
def test_the_box_draw_and_the_aim_are_numpys(rows):
    lo = np.array([[9.0] * len(rows), [min(r[0], r[1]) for r in rows]])  # node 1
    hi = np.array([[9.0] * len(rows), [max(r[0], r[1]) for r in rows]])
    u = np.array([r[2] for r in rows])
    want = lo[1] + u * (hi[1] - lo[1])
    box = u.copy()
    _in_box(1, lo, hi, box)  # in place
    assert box.tobytes() == want.tobytes()
    coords = np.array([[7.0] * len(rows), u])  # point 1
    noise = np.array([r[3] for r in rows])
    want = np.clip(u + noise, lo[1], hi[1])
    _aim(coords[1], noise, 1, lo, hi)  # in place
    assert noise.tobytes() == want.tobytes()


summand = st.one_of(
    st.sampled_from([0.0, -0.0, 1.0, 1e-300, 1e300, np.nan, np.inf, -np.inf]),
    st.floats(-1e6, 1e6),
    st.floats(0, 1),
)


@settings(max_examples=400, deadline=None)
@given(st.lists(summand, max_size=700))
def test_total_is_numpys_sum(values):
    """Every branch of the pairwise sum: under 8 terms, one block up to 128, halves above,
    remainders of every length; roundings (terms of mixed magnitudes), -0.0, NaN, infinities."""
    t = np.array(values, dtype=np.float64)
    with np.errstate(invalid="ignore"):  # inf - inf
        want = t.sum()
    assert np.array(total(t)).tobytes() == np.array(want).tobytes()


def test_total_of_a_long_table_is_numpys_sum():
    rng = np.random.default_rng(3)
    for n in (0, 1, 7, 8, 9, 127, 128, 129, 255, 256, 257, 1031, 8191, 8192, 8193, 40_001):
        t = rng.random(n) * 10.0 ** rng.integers(-8, 8, n)
        assert np.array(total(t)).tobytes() == np.array(t.sum()).tobytes(), n
