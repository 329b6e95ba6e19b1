"""The compiled writes of an iteration's entries (``memory_append.append_entries``, through
``EpisodicMemory.add``) against the numpy definition they replaced: on random episodes (any
records reaching any spaces, chained policies, origins), every space's outcomes, sizes, starts,
origins and least size are those of the plain numpy writes, bit for bit (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners.entry_starts import encode
from worker.learners.memory import EpisodicMemory
from worker.world.spaces import SPACES, TOTAL_DIM

P = 13

episode = st.tuples(
    st.integers(1, 70),  # primitives (a run longer than a word of 64 entries too)
    st.integers(0, 2**32 - 1),  # the draws of its outcomes and reached spaces
    st.booleans(),  # executed as a chain of stored entries
    st.integers(-1, 40),  # origin
)


def _reference(episodes: list[tuple[np.ndarray, np.ndarray, int, int]]) -> list[dict[str, list]]:
    """Per space, what the former numpy code appended: rows reaching it, in record order."""
    out: list[dict[str, list]] = [
        {"raw": [], "sizes": [], "starts": [], "origins": []} for _ in SPACES
    ]
    start = 0
    for outcomes, reached, n, origin in episodes:
        space_of, all_rows = np.nonzero(reached.T)
        for i, s in enumerate(SPACES):
            rows = all_rows[space_of == i]
            out[i]["raw"] += list(outcomes[rows, s.slice])
            out[i]["sizes"] += (rows + 1).tolist()
            out[i]["starts"] += [start] * rows.shape[0]
            out[i]["origins"] += np.where(rows == n - 1, origin, -1).tolist()
        start += n
    return out


@settings(max_examples=60, deadline=None)
@given(st.lists(episode, min_size=1, max_size=60), st.booleans())
def test_the_entries_are_those_of_the_numpy_writes(episodes, origins) -> None:
    memory = EpisodicMemory(SPACES, 1.2, P, track_origins=origins)
    done = []
    for n, seed, chained, origin in episodes:
        rng = np.random.default_rng(seed)
        reached = rng.random((n, len(SPACES))) < rng.random()
        outcomes = np.where(
            np.repeat(reached, [s.dim for s in SPACES], axis=1),
            rng.normal(size=(n, TOTAL_DIM)),
            np.nan,
        )
        if chained and len(memory.reached_spaces()):
            i = memory.reached_spaces()[0]
            parts = [(i, int(rng.integers(memory.space_count(i))))] * 2
            policy = memory.chain(parts)
            n = policy.shape[0]
            reached, outcomes = reached[:1].repeat(n, 0), outcomes[:1].repeat(n, 0)
        else:
            policy = rng.uniform(-1, 1, (n, P))
        memory.add(policy, outcomes, reached, origin)
        done.append((outcomes, reached, n, origin))
    want = _reference(done)
    for i, s in enumerate(SPACES):
        raw = np.array(want[i]["raw"]).reshape(-1, s.dim)
        np.testing.assert_array_equal(memory.space_outcomes(i), raw)
        np.testing.assert_array_equal(memory.space_sizes(i), want[i]["sizes"])
        assert memory.space_sizes(i).dtype == np.int16
        count = memory.space_count(i)
        starts = memory.entry_starts(i, np.arange(count))
        np.testing.assert_array_equal(starts, want[i]["starts"])
        store = memory._stores[i].starts
        assert [store.start_of(p, count) for p in range(count)] == want[i]["starts"]
        # the runs written one episode at a time are those of the plain array of starts
        runs, bits, ranks = encode(np.array(want[i]["starts"], dtype=np.int32))
        assert store.runs.view.tobytes() == runs.tobytes()
        assert store.bits.view.tobytes() == bits.tobytes()
        assert store.ranks.view.tobytes() == ranks.tobytes()
        if origins:
            np.testing.assert_array_equal(memory._stores[i].origins.view, want[i]["origins"])
        least = min(want[i]["sizes"], default=0)
        assert memory.min_size(i) == least
        assert memory.space_count(i) == len(want[i]["sizes"])
    assert len(memory) == sum(n for _, _, n, _ in done)
