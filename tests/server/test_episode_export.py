"""The NDJSON export, built a batch at a time, is byte for byte the per-record encoding."""

from __future__ import annotations

import dataclasses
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


def test_every_magnitude_is_spelled_as_python_spells_it():
    """Where orjson's spelling and Python's part (below 1e-4, from 1e16 on, the infinities) and
    on both sides of the margins the export keeps: random bit patterns of every exponent, the
    powers of ten and their neighbours, subnormals, signed zeros."""
    rng = np.random.default_rng(5)
    bits = rng.integers(0, 2**63 - 1, 40_000, dtype=np.int64)
    values = bits.view(np.float64)
    values = values[np.isfinite(values)] * rng.choice([-1.0, 1.0], values[np.isfinite(values)].size)
    tens = 10.0 ** np.arange(-30, 31)
    near = np.concatenate([np.nextafter(tens, 0), tens, np.nextafter(tens, np.inf)])
    spread = rng.uniform(1, 10, 20_000) * 10.0 ** rng.integers(-8, 20, 20_000)
    special = np.array([0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, np.inf, -np.inf])
    special = np.concatenate([special, [1e15, 1e16, 9999999999999998.0, 1e-4, 1e-3, 0.1, 123.0]])
    pool = np.concatenate([values, near, -near, spread, -spread, special])
    learner = make_learner(RunSettings(algorithm="IM-PB", seed=2))
    template = EpisodeBatch.from_records(learner.run(40))
    total = len(template.policies)
    width = template.policies.shape[1] + template.outcomes.shape[1]
    for start in range(0, len(pool), total * width):
        cells = np.resize(pool[start : start + total * width], (total, width))
        cut = template.policies.shape[1]
        batch = dataclasses.replace(
            template, policies=cells[:, :cut].copy(), outcomes=cells[:, cut:].copy()
        )
        assert b"".join(episodes.ndjson_lines(iter([batch]))) == _reference(batch)
