"""The NDJSON export, built a batch at a time, is byte for byte the per-record encoding."""

from __future__ import annotations

import csv
import dataclasses
import io
import json

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from server.stores import episodes
from server.stores.protocol_checks import check_batch
from worker.learners import make_learner
from worker.protocol import EpisodeBatch, EpisodeRecord
from worker.settings import RunSettings
from worker.world.spaces import SPACES, TOTAL_DIM, outcome_spaces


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


def _world_batch(data: st.DataObject, settings: RunSettings) -> EpisodeBatch:
    """A batch a run of ``settings`` could store: its policy width, sizes up to its
    max_policy_size, policies in [-1, 1], each space reached (finite) or not (NaN)."""
    width = settings.world.primitive_size
    spaces = outcome_spaces(settings.world)
    sizes = data.draw(
        st.lists(st.integers(1, settings.learner.max_policy_size), min_size=1, max_size=4)
    )
    m, total = len(sizes), sum(sizes)
    unit = st.floats(-1, 1, allow_nan=False)
    policies = data.draw(hnp.arrays(np.float64, (total, width), elements=unit))
    outcomes = data.draw(hnp.arrays(np.float64, (total, TOTAL_DIM), elements=unit))
    reached = data.draw(hnp.arrays(np.bool_, (total, len(spaces))))
    for k, sp in enumerate(spaces):
        outcomes[~reached[:, k], sp.slice] = np.nan
    return EpisodeBatch(
        iteration=np.arange(1, m + 1, dtype=np.int64),
        strategy=np.zeros(m, dtype=np.int8),
        mode=np.full(m, -1, dtype=np.int8),
        goal_space=np.full(m, -1, dtype=np.int8),
        goal=np.full((m, 4), np.nan),
        exploration=np.zeros(m, dtype=np.int8),
        proc_spaces=np.full((m, 2), -1, dtype=np.int8),
        proc_subtasks=np.full((m, 4, 4), np.nan),
        sizes=np.asarray(sizes, dtype=np.int16),
        policies=policies,
        outcomes=outcomes,
    )


@settings(max_examples=40, deadline=None)
@given(
    data=st.data(),
    n_joints=st.integers(1, 12),
    n_basis=st.integers(2, 50),
    max_policy_size=st.integers(2, 100),
)
def test_exports_are_as_wide_as_their_header_for_every_world(
    data: st.DataObject, n_joints: int, n_basis: int, max_policy_size: int
) -> None:
    """For every policy width WorldConfig allows (``n_joints``, ``n_basis``) and every
    ``max_policy_size``: each CSV row has exactly the header's columns, and the CSV and the
    NDJSON give back the stored batch's policies and outcomes."""
    settings_ = RunSettings.model_validate(
        {
            "algorithm": "RandomPolicy",
            "world": {"n_joints": n_joints, "n_basis": n_basis, "reset_angles": [0.0] * n_joints},
            "learner": {
                "max_policy_size": max_policy_size,
                "max_random_size": min(5, max_policy_size),
            },
        }
    )
    batch = _world_batch(data, settings_)
    stored = EpisodeBatch.from_bytes(batch.to_bytes())
    check_batch(stored, settings_, 0)  # what a run of these settings may store
    width = settings_.world.primitive_size
    text = b"".join(episodes.csv_lines(iter([stored]), width)).decode()
    rows = list(csv.reader(io.StringIO(text)))
    header = rows[0]
    assert header == episodes.csv_header(width)
    assert all(len(r) == len(header) for r in rows[1:])
    assert len(rows) - 1 == stored.policies.shape[0]
    p0 = header.index("p0")
    o0 = header.index(f"{SPACES[0].name}.{SPACES[0].components[0]}")
    cells = np.array([[np.nan if v == "" else float(v) for v in r[o0:]] for r in rows[1:]])
    policies = np.array([[float(v) for v in r[p0 : p0 + width]] for r in rows[1:]])
    np.testing.assert_array_equal(policies, stored.policies)
    np.testing.assert_array_equal(cells, stored.outcomes)
    lines = b"".join(episodes.ndjson_lines(iter([stored]))).splitlines()
    back = EpisodeBatch.from_records([EpisodeRecord.from_json(json.loads(x)) for x in lines])
    np.testing.assert_array_equal(back.policies, stored.policies)
    np.testing.assert_array_equal(back.outcomes, stored.outcomes)
    np.testing.assert_array_equal(back.sizes, stored.sizes)
