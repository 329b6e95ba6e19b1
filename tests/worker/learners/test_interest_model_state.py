"""An interest model restored from its state (``interest_model_state``) has the leaves' rings
its trees had (they are not in the state: rebuilt from the points), and goes on as the original
does, bit for bit (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners.config import LearnerConfig
from worker.learners.interest_model import InterestModel
from worker.learners.interest_model_state import interest_model_state, restore_interest_model
from worker.learners.interest_tree import GOAL, LEFT, OUTCOME
from worker.world.spaces import SPACES

point = st.tuples(
    st.integers(0, len(SPACES) - 1),
    st.lists(st.one_of(st.sampled_from([0.0, 0.5, 1.0]), st.floats(0, 1)), min_size=4, max_size=4),
    st.one_of(st.sampled_from([0.0, 1.0]), st.floats(-2, 2)),
    st.integers(0, 1),
    st.sampled_from((GOAL, OUTCOME)),
)


@settings(max_examples=40, deadline=None)
@given(
    progress=st.sampled_from(["memory", "sgim-acts"]),
    window=st.integers(1, 6),
    before=st.lists(point, min_size=1, max_size=150),
    after=st.lists(point, max_size=60),
)
def test_a_restored_model_has_the_same_rings_and_goes_on_the_same(progress, window, before, after):
    config = LearnerConfig(progress=progress, interest_window=window, split_threshold=6)
    made = [InterestModel(SPACES, ("policy", "procedure"), (1.0, 2.0), config) for _ in range(2)]
    original, restored = made
    for space, xyz, v, s, kind in before:
        original.add(space, np.array(xyz[: SPACES[space].dim]), v, s, kind)
    restore_interest_model(restored, interest_model_state(original))
    for a, b in zip(original.trees, restored.trees, strict=True):
        n = a._nodes.n
        assert n == b._nodes.n
        ring_a, count_a = (x[:n] for x in a._nodes.arrays[6:])
        ring_b, count_b = (x[:n] for x in b._nodes.arrays[6:])
        assert count_a.tolist() == count_b.tolist()
        for node in range(n):
            if a.nodes[node, LEFT] < 0:
                for r in range(count_a.shape[1]):
                    m = count_a[node, r]
                    assert ring_a[node, r, :m].tobytes() == ring_b[node, r, :m].tobytes()
    for space, xyz, v, s, kind in after:
        x = np.array(xyz[: SPACES[space].dim])
        original.add(space, x, v, s, kind)
        restored.add(space, x, v, s, kind)
    assert original.table().tobytes() == restored.table().tobytes()
