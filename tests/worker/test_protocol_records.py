"""A record's construction (``EpisodeRecord``, ``ProcedureRecord``, and the learners' ``Plan``)
writes the instance's dict itself: the same object as the frozen dataclass's generated
``__init__`` makes, field for field, still frozen, equal, printed and replaced alike."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from worker.learners.algorithms import Plan
from worker.protocol import EpisodeRecord, ProcedureRecord


def _generated(cls: type) -> type:
    """``cls``'s fields as a frozen dataclass of its own: the generated ``__init__``."""
    fields = [(f.name, f.type, f) for f in dataclasses.fields(cls)]
    return dataclasses.make_dataclass(cls.__name__, fields, frozen=True)


def _same(ours: object, theirs: object) -> None:
    assert type(ours).__name__ == type(theirs).__name__
    names = [f.name for f in dataclasses.fields(ours)]  # type: ignore[arg-type]
    assert names == [f.name for f in dataclasses.fields(theirs)]  # type: ignore[arg-type]
    for name in names:
        mine, generated = getattr(ours, name), getattr(theirs, name)
        if isinstance(generated, dict):  # a default {} is a new dict each time
            assert type(mine) is dict and mine == generated
        else:
            assert mine is generated
    assert repr(ours) == repr(theirs)


floats = st.lists(st.floats(allow_nan=True), max_size=4).map(tuple)


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 5), st.integers(0, 5), floats, floats, floats, floats)
def test_a_procedure_record_is_the_generated_one(a, b, ta, tb, ra, rb) -> None:
    args = (a, b, ta, tb, ra, rb)
    ours, theirs = ProcedureRecord(*args), _generated(ProcedureRecord)(*args)
    _same(ours, theirs)
    names = [f.name for f in dataclasses.fields(ours)]
    assert ours == ProcedureRecord(**dict(zip(names, args, strict=True)))
    with pytest.raises(dataclasses.FrozenInstanceError):
        ours.space_a = 1  # type: ignore[misc]
    assert dataclasses.replace(ours, space_b=9).space_b == 9


@settings(max_examples=100, deadline=None)
@given(
    st.integers(1, 10**6),
    st.sampled_from(["random", "policy", "procedure"]),
    st.none() | st.integers(1, 3),
    st.none() | st.integers(0, 5),
    st.none() | floats,
    st.sampled_from([None, "random", "local"]),
    st.booleans(),
    st.sampled_from([None, {}, {"tree_depth": np.int8(1)}]),
)
def test_an_episode_record_is_the_generated_one(
    it, strategy, mode, goal_space, goal, exploration, with_procedure, fields
) -> None:
    procedure = ProcedureRecord(0, 1, (0.5,), (), (0.25,), ()) if with_procedure else None
    policy, outcomes = np.zeros((2, 13)), np.ones((2, 18))
    args = (it, strategy, mode, goal_space, goal, exploration, procedure, policy, outcomes)
    extra = {} if fields is None else {"fields": fields}
    ours = EpisodeRecord(*args, **extra)
    theirs = _generated(EpisodeRecord)(*args, **extra)
    _same(ours, theirs)
    assert ours.fields == theirs.fields == ({} if fields is None else fields)
    assert ours.size == 2
    with pytest.raises(dataclasses.FrozenInstanceError):
        ours.iteration = 0  # type: ignore[misc]
    again = dataclasses.replace(ours, iteration=it + 1)
    assert (again.iteration, again.policy) == (it + 1, policy)


def test_a_plan_is_the_generated_one() -> None:
    policy, goal, normalized = np.zeros((1, 13)), np.array([0.5, 0.25]), np.array([0.7, 0.6])
    ours = Plan(policy, "policy", 2, 5, goal, normalized, "local")
    theirs = _generated(Plan)(policy, "policy", 2, 5, goal, normalized, "local")
    _same(ours, theirs)
    bare = Plan(policy, "random")
    assert (bare.mode, bare.goal, bare.draft, bare.refined) == (None, None, None, None)
    with pytest.raises(dataclasses.FrozenInstanceError):
        bare.strategy = "policy"  # type: ignore[misc]
    assert dataclasses.replace(bare, strategy="procedure").strategy == "procedure"


def test_a_plans_record_holds_its_procedure() -> None:
    from worker.learners.strategies import ProcedureDraft, Refined

    policy, t1, t2 = np.zeros((2, 13)), np.array([0.5, 0.5, 0.5]), np.array([0.1, 0.2])
    draft = ProcedureDraft((3, 5), (t1, t2))
    outcomes = np.zeros((2, 18))
    for refined, want in (((t1 + 1, t2 + 1), tuple((t2 + 1).tolist())), ((t1 + 1,), ())):
        plan = Plan(
            policy, "procedure", draft=draft, refined=Refined(policy, refined, (-1,), 1, True)
        )
        record = plan.record(7, outcomes)
        assert record.procedure == ProcedureRecord(
            3, 5, tuple(t1.tolist()), tuple(t2.tolist()), tuple((t1 + 1).tolist()), want
        )
        assert (record.iteration, record.strategy, record.goal, record.fields) == (
            7,
            "procedure",
            None,
            {},
        )
