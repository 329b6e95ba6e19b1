"""The NDJSON export, built a batch at a time, is byte for byte the per-record encoding."""

from __future__ import annotations

import json

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from server import episodes
from worker.learners import make_learner
from worker.protocol import EpisodeBatch
from worker.settings import RunSettings


def _reference(batch: EpisodeBatch) -> bytes:
    """What the export wrote before, one ``json.dumps`` a record; a bare NaN (not JSON) in a
    policy becomes null, as the export now writes it."""
    lines = [json.dumps(r.to_json()).replace("NaN", "null") + "\n" for r in batch.records()]
    return "".join(lines).encode()


def test_learner_logs_export_as_the_per_record_encoding():
    """Every kind of record: goals, both strategies, procedures with their subtasks."""
    for algorithm in ("IM-PB", "Random-PB", "SAGG-RIAC", "RandomPolicy"):
        learner = make_learner(RunSettings(algorithm=algorithm, seed=3))
        batches = [EpisodeBatch.from_records(learner.run(120)) for _ in range(2)]
        got = b"".join(episodes.ndjson_lines(iter(batches)))
        assert got == b"".join(_reference(b) for b in batches)
        lines = got.splitlines()
        assert len(lines) == 240
        assert all(json.loads(line)["iteration"] for line in lines)


floats = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e16, 1e-5, 123456789.0, 0.1, 5e-324]),
)


@settings(max_examples=60, deadline=None)
@given(data=st.data(), sizes=st.lists(st.integers(1, 4), min_size=1, max_size=6))
def test_any_values_export_as_the_per_record_encoding(data, sizes):
    m, total = len(sizes), sum(sizes)
    codes = st.integers(-1, 5)
    learner = make_learner(RunSettings(algorithm="IM-PB", seed=1))
    template = EpisodeBatch.from_records(learner.run(m))
    batch = EpisodeBatch(
        iteration=np.arange(1, m + 1, dtype=np.int64),
        strategy=data.draw(hnp.arrays(np.int8, m, elements=st.integers(0, 1))),
        mode=data.draw(hnp.arrays(np.int8, m, elements=st.integers(-1, 3))),
        goal_space=data.draw(hnp.arrays(np.int8, m, elements=codes)),
        goal=data.draw(hnp.arrays(np.float64, (m, 4), elements=floats)),
        exploration=data.draw(hnp.arrays(np.int8, m, elements=st.integers(-1, 1))),
        proc_spaces=data.draw(hnp.arrays(np.int8, (m, 2), elements=codes)),
        proc_subtasks=data.draw(hnp.arrays(np.float64, (m, 4, 4), elements=floats)),
        sizes=np.asarray(sizes, dtype=np.int16),
        policies=data.draw(
            hnp.arrays(np.float64, (total, template.policies.shape[1]), elements=floats)
        ),
        outcomes=data.draw(
            hnp.arrays(np.float64, (total, template.outcomes.shape[1]), elements=floats)
        ),
    )
    batch.check()
    got = b"".join(episodes.ndjson_lines(iter([batch])))
    assert got == _reference(batch)
    for line in got.splitlines():
        json.loads(line)  # NaN-free: valid JSON (Infinity aside, which json accepts)
