"""Batches of any world's shape and any learner's record fields: built from records, written,
read back and checked against the run's layout (``worker.protocol.BatchLayout``), and the
server's checks accept them for a run of that world and learner and refuse another shape's."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from server.errors import InvalidInput
from server.stores import protocol_checks
from tests.helpers.plugins import TINY_LEARNER, NoSettings, installed, random_records
from worker.plugins.declarations import (
    LearnerDeclaration,
    PolicySpace,
    RecordField,
    WorldDeclaration,
    WorldShape,
)
from worker.plugins.spaces import packed
from worker.protocol import (
    FIELD_DTYPES,
    BatchLayout,
    EpisodeBatch,
    EpisodeRecord,
    declared_arrays,
    layout_of,
)
from worker.settings import RunSettings, run_shape


@st.composite
def shapes(draw: st.DrawFn) -> WorldShape:
    dims = draw(st.lists(st.integers(1, 6), min_size=1, max_size=8))
    size = draw(st.integers(1, 30))
    table = tuple(
        (f"S{i}", f"space {i}", tuple(f"c{j}" for j in range(d)), (-1.0,) * d, (1.0,) * d)
        for i, d in enumerate(dims)
    )
    policy = PolicySpace(
        tuple(f"p{k}" for k in range(size)), (-3.0,) * size, (0.5,) * size, draw(st.integers(1, 4))
    )
    return WorldShape(policy, packed(table))


tails = st.one_of(
    st.just(()),
    st.tuples(st.integers(1, 4)),
    st.tuples(st.integers(1, 3), st.integers(1, 3)),
)
record_fields = st.lists(
    st.builds(
        RecordField,
        st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True),
        st.sampled_from(sorted(FIELD_DTYPES)),
        tails,
    ),
    max_size=3,
    unique_by=lambda rf: rf.name,
).map(tuple)


def _same(a: list[EpisodeRecord], b: list[EpisodeRecord]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert (x.iteration, x.strategy, x.mode, x.goal_space, x.goal, x.exploration) == (
            y.iteration,
            y.strategy,
            y.mode,
            y.goal_space,
            y.goal,
            y.exploration,
        )
        assert x.procedure == y.procedure
        np.testing.assert_array_equal(x.policy, y.policy)
        np.testing.assert_array_equal(x.outcomes, y.outcomes)
        assert sorted(x.fields) == sorted(y.fields)
        for k in x.fields:
            np.testing.assert_array_equal(np.asarray(x.fields[k]), np.asarray(y.fields[k]))


def _declarations(
    shape: WorldShape, fields: tuple[RecordField, ...]
) -> tuple[WorldDeclaration, LearnerDeclaration]:
    world = WorldDeclaration(
        name="drawn",
        version="0",
        label="a drawn world",
        settings=NoSettings,
        shape=lambda _settings: shape,
        benchmark=lambda _settings: tuple(np.zeros((1, s.dim)) for s in shape.spaces),
        implementation="tests.helpers.plugins:no_engine",
        cpu_independent=True,
        analysis_spaces=(0,),
        order=901,
    )
    learner = LearnerDeclaration(
        name="Drawn",
        version="0",
        label="a drawn learner",
        settings=TINY_LEARNER.settings,
        implementation="tests.helpers.plugins:NoLearner",
        reads=frozenset(),
        record_fields=fields,
        order=901,
    )
    return world, learner


@given(shape=shapes(), fields=record_fields, n=st.integers(1, 12), seed=st.integers(0, 2**32 - 1))
def test_batches_of_any_shape_round_trip_and_are_checked(
    shape: WorldShape, fields: tuple[RecordField, ...], n: int, seed: int
) -> None:
    recs = random_records(shape, fields, np.random.default_rng(seed), 1, n)
    layout = BatchLayout.of(shape, fields)
    batch = EpisodeBatch.from_records(recs, shape, fields)
    batch.check(layout)
    data = batch.to_bytes()
    declared = declared_arrays(data, layout)
    members = layout.members()
    assert list(declared) == list(members)  # the core fields, then x.<field> in order
    for name, (dtype, tail) in members.items():
        assert declared[name].dtype == dtype and declared[name].shape[1:] == tail
    back = EpisodeBatch.from_bytes(data, layout)
    assert back.digest() == batch.digest() == EpisodeBatch.from_bytes(data).digest()
    _same(back.records(), recs)
    _same(EpisodeBatch.concatenate([back.part(0, 1), back.part(1, n)]).records(), recs)
    _same([EpisodeRecord.from_json(r.to_json()) for r in recs], recs)
    core = EpisodeBatch.from_records(
        [EpisodeRecord(**{**r.__dict__, "fields": {}}) for r in recs], shape
    )
    assert (core.digest() == batch.digest()) == (not fields)  # fields hashed only when present

    wider = BatchLayout.of(
        WorldShape(
            shape.policy,
            packed(
                (
                    (
                        "W",
                        "wide",
                        ("a",) * (shape.goal_width + 1),
                        (0.0,) * (shape.goal_width + 1),
                        (1.0,) * (shape.goal_width + 1),
                    ),
                )
            ),
        ),
        fields,
    )
    with pytest.raises(ValueError, match="goal"):
        EpisodeBatch.from_bytes(data, wider)
    if fields:
        with pytest.raises(ValueError, match="members must be exactly"):
            declared_arrays(data, BatchLayout.of(shape))

    world, learner = _declarations(shape, fields)
    with installed(world, learner):
        settings = RunSettings(algorithm="Drawn", world_name="drawn", iterations=n)
        assert run_shape(settings) == shape and layout_of(settings) == layout
        stored = protocol_checks.read_batch(data, settings)
        protocol_checks.check_batch(stored, settings, 0)
        other = EpisodeBatch.from_records(
            random_records(shape, (), np.random.default_rng(seed), 1, n), shape
        )
        if fields:
            with pytest.raises(InvalidInput, match="members must be exactly"):
                protocol_checks.read_batch(other.to_bytes(), settings)
        bigger = WorldShape(
            PolicySpace(
                (*shape.policy.parameters, "extra"),
                (*shape.policy.lo, -1.0),
                (*shape.policy.hi, 1.0),
                shape.policy.max_size,
            ),
            shape.spaces,
        )
        wrong = EpisodeBatch.from_records(
            random_records(bigger, fields, np.random.default_rng(seed), 1, n), bigger, fields
        )
        with pytest.raises(InvalidInput, match="policies"):
            protocol_checks.read_batch(wrong.to_bytes(), settings)


def test_a_record_must_carry_exactly_the_declared_fields() -> None:
    shape = run_shape(RunSettings(algorithm="RandomPolicy"))
    rec: Any = random_records(shape, TINY_LEARNER.record_fields, np.random.default_rng(1), 1, 1)[0]
    with pytest.raises(ValueError, match="declares"):
        EpisodeBatch.from_records([rec], shape)  # fields the learner does not declare
    with pytest.raises(ValueError, match="shape"):
        bad = EpisodeRecord(**{**rec.__dict__, "fields": {**rec.fields, "visits": [1, 2]}})
        EpisodeBatch.from_records([bad], shape, TINY_LEARNER.record_fields)
