"""Refinement (Algo. 1), random procedures and local optimization, on hand-built memories."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tests.helpers.memories import add_entry, new_memory, policy_of
from worker.learners.config import LearnerConfig
from worker.learners.strategies import (
    ProcedureDraft,
    explores_randomly,
    optimize_policy,
    optimize_procedure,
    random_procedure,
    refine,
)

T1 = np.array([0.5, 0.5, 0.5])  # in Omega3
T2 = np.array([-0.5, 0.0, 0.5])  # in Omega4


def test_refinement_chains_the_two_best_entries():
    memory = new_memory()
    add_entry(memory, policy_of(0.1, 2), 3, T1 + 0.01)  # best for t1
    add_entry(memory, policy_of(0.2, 2), 3, T1 + 0.5)
    add_entry(memory, policy_of(0.3, 1), 4, T2 + 0.02)  # best for t2
    add_entry(memory, policy_of(0.4, 1), 4, T2 - 0.6)
    out = refine(memory, LearnerConfig(), ProcedureDraft((3, 4), (T1, T2)))
    np.testing.assert_array_equal(out.policy, np.vstack((policy_of(0.1, 2), policy_of(0.3, 1))))
    np.testing.assert_allclose(out.refined_a, T1 + 0.01)
    np.testing.assert_allclose(out.refined_b, T2 + 0.02)


def test_refinement_respects_max_policy_size():
    memory = new_memory()
    add_entry(memory, policy_of(0.1, 3), 3, T1)  # best for t1, size 3
    add_entry(memory, policy_of(0.2, 3), 4, T2)  # exact for t2 but 3 + 3 > 5
    add_entry(memory, policy_of(0.3, 2), 4, T2 + 0.3)  # fits: 3 + 2 = 5
    out = refine(
        memory,
        LearnerConfig(max_policy_size=5, max_random_size=3),
        ProcedureDraft((3, 4), (T1, T2)),
    )
    assert out.policy.shape[0] == 5
    np.testing.assert_array_equal(out.policy, np.vstack((policy_of(0.1, 3), policy_of(0.3, 2))))
    # With room for both, the exact one is taken.
    out = refine(memory, LearnerConfig(max_policy_size=6), ProcedureDraft((3, 4), (T1, T2)))
    np.testing.assert_array_equal(out.policy[3:], policy_of(0.2, 3))


def test_first_subtask_leaves_room_for_the_second():
    memory = new_memory()
    add_entry(memory, policy_of(0.1, 4), 3, T1)  # exact for t1 but leaves 0 room in 4
    add_entry(memory, policy_of(0.2, 2), 3, T1 + 0.4)
    add_entry(memory, policy_of(0.3, 2), 4, T2)  # smallest size reaching Omega4: 2
    out = refine(
        memory,
        LearnerConfig(max_policy_size=4, max_random_size=2),
        ProcedureDraft((3, 4), (T1, T2)),
    )
    np.testing.assert_array_equal(out.policy, np.vstack((policy_of(0.2, 2), policy_of(0.3, 2))))


def test_random_procedure_draws_among_reached_spaces_only():
    memory = new_memory()
    rng = np.random.default_rng(0)
    add_entry(memory, policy_of(0.1, 1), 0, (0.1, 0.1, 0.1))
    drafts = [random_procedure(rng, memory) for _ in range(50)]
    assert {(d.space_a, d.space_b) for d in drafts} == {(0, 0)}
    add_entry(memory, policy_of(0.1, 1), 5, (0.1, 0.1))
    drafts = [random_procedure(rng, memory) for _ in range(400)]
    assert {(d.space_a, d.space_b) for d in drafts} == {(0, 0), (0, 5), (5, 0), (5, 5)}
    for d in drafts:
        space = memory.spaces[d.space_a]
        assert np.all(d.target_a >= space.lo_array) and np.all(d.target_a <= space.hi_array)


def _random_procedure_reference(rng, memory, arity):
    """The plain definition: the spaces, then each subtask its own draw, denormalized by its
    space's metric."""
    reached = memory.reached_spaces()
    spaces = tuple(reached[k] for k in rng.integers(len(reached), size=arity).tolist())
    targets = tuple(memory.metric(s).denormalize(rng.random(memory.metric(s).dim)) for s in spaces)
    return spaces, targets


@settings(max_examples=40, deadline=None)
@given(st.sets(st.integers(1, 5), max_size=5), st.integers(1, 4), st.integers(0, 2**32 - 1))
def test_random_procedure_is_its_per_subtask_definition(others, arity, seed):
    memory = new_memory()
    add_entry(memory, policy_of(0.1, 1), 0, (0.1, 0.1, 0.1))
    for space in sorted(others):
        add_entry(memory, policy_of(0.2, 2), space, memory.spaces[space].lo_array)
    mine, theirs = np.random.default_rng(seed), np.random.default_rng(seed)
    for _ in range(5):
        draft = random_procedure(mine, memory, arity)
        spaces, targets = _random_procedure_reference(theirs, memory, arity)
        assert draft.spaces == spaces
        assert [t.tobytes() for t in draft.targets] == [t.tobytes() for t in targets]
    assert mine.random() == theirs.random()  # the same draws consumed


def test_random_or_local_probability():
    rng = np.random.default_rng(1)
    cfg = LearnerConfig()
    assert all(explores_randomly(rng, cfg, 0.1) for _ in range(200))  # 0.1 + 0.9 = 1
    share = np.mean([explores_randomly(rng, cfg, 0.0) for _ in range(4000)])
    assert abs(share - 0.1) < 0.02


def test_local_policy_optimization_interpolates_a_linear_world():
    """Entries whose outcome is a linear function of their (size-1) policy: the regression's
    policy, without noise, reaches the goal's neighbourhood of that linear map."""
    memory = new_memory()
    rng = np.random.default_rng(2)
    for _ in range(40):
        pol = rng.uniform(-0.5, 0.5, (1, 13))
        add_entry(memory, pol, 5, pol[0, :2] * 1.5)
    cfg = LearnerConfig(explore_base=0.0, explore_slope=0.0, local_noise=0.0, ridge=1e-9)
    goal = np.array([0.1, -0.2])
    policy, exploration = optimize_policy(rng, cfg, memory, 5, goal)
    assert exploration == "local"
    assert policy.shape == (1, 13)
    np.testing.assert_allclose(policy[0, :2] * 1.5, goal, atol=1e-6)


def test_procedure_random_or_local_reads_the_best_entry_not_the_best_procedure():
    """docs/model.md, "Building blocks": d* is the dn of the best entry of the episodic memory for
    the goal. Here an
    entry sits on the goal (d* = 0: local 90% of the time) while the only procedure reaching the
    goal's space is far from it (its dn alone would make every choice random)."""
    from worker.learners.procedural_memory import ProceduralMemory
    from worker.learners.strategies import optimize_procedure
    from worker.world.spaces import SPACES

    memory = new_memory()
    add_entry(memory, policy_of(0.1, 1), 3, T1)
    procedures = ProceduralMemory(SPACES, 1.2)
    procedures.add((0, 3), (np.zeros(3), T1), [(3, -T1)], 2)
    config = LearnerConfig()
    rng = np.random.default_rng(0)
    kinds = [optimize_procedure(rng, config, memory, procedures, 3, T1)[1] for _ in range(400)]
    local = kinds.count("local") / len(kinds)
    assert 0.85 < local < 0.95  # min(1, 0.1 + 9 * 0) = 0.1 random


def _indexes(learner) -> list[tuple[int, int, int]]:
    """Every index's rebuild state: how many rebuilds, when the next is due, what it covers."""
    out = []
    for store in learner.memory_._stores:
        out.append(store.index)
    for store in learner.procedures_._stores:
        out += [store.by_size, store.by_tuple]
    return [(ix.rebuilds, ix._sync_at, ix._n_indexed) for ix in out]


def _run(algorithm: str, seed: int, n: int, learner: dict, reference: bool):
    """``n`` iterations' digest, generator state and indexes' rebuild states, with the
    optimizations of the strategies module or of the reference (the first implementation)."""
    from unittest import mock

    from tests.helpers import strategies_reference as ref
    from worker.learners import algorithms, make_learner
    from worker.protocol import EpisodeBatch
    from worker.settings import RunSettings

    settings = RunSettings.model_validate(
        {"algorithm": algorithm, "seed": seed, "iterations": n, "learner": learner}
    )
    with (
        mock.patch.object(
            algorithms, "optimize_policy", ref.optimize_policy if reference else optimize_policy
        ),
        mock.patch.object(
            algorithms,
            "optimize_procedure",
            ref.optimize_procedure if reference else optimize_procedure,
        ),
    ):
        run = make_learner(settings)
        records = run.run(n)
    digest = EpisodeBatch.from_records(records, record_fields=run.fields_).digest()
    return digest, run.rng_.bit_generator.state, _indexes(run)


@settings(max_examples=12, deadline=None)
@given(
    st.sampled_from(["IM-PB", "SAGG-RIAC"]),
    st.integers(0, 2**16),
    st.integers(150, 700),
    st.sampled_from([0.0, 0.1, 0.4, 1.0]),
    st.sampled_from([0.0, 2.0, 9.0]),
    st.sampled_from([1, 2]),
)
# Every draw random: no best procedure searched, and enough procedures for its index's rebuilds.
@example("IM-PB", 0, 900, 1.0, 9.0, 1)
def test_the_searches_left_out_change_nothing(algorithm, seed, n, base, slope, depth) -> None:
    """A search whose answer the random-or-local draw leaves unread is not made, the index
    rebuilt where it would have been: the same run as the reference's, record for record, with
    the same draws and the same rebuilds of every index."""
    learner = {"explore_base": base, "explore_slope": slope}
    if algorithm == "IM-PB":
        learner["procedure_depth"] = depth
    assert _run(algorithm, seed, n, learner, False) == _run(algorithm, seed, n, learner, True)


def test_a_draw_random_whatever_dstar_makes_no_search() -> None:
    from unittest import mock

    memory = new_memory()
    add_entry(memory, policy_of(0.1, 1), 3, T1)
    config = LearnerConfig(explore_base=1.0)
    with mock.patch.object(memory, "best", side_effect=AssertionError("searched")):
        _, exploration = optimize_policy(np.random.default_rng(0), config, memory, 3, T1)
    assert exploration == "random"


@settings(max_examples=25, deadline=None)
@given(
    st.integers(0, 2**16),
    st.integers(20, 400),
    st.sampled_from([(1, 2), (2, 2), (1, 3), (3, 4)]),
    st.sampled_from([2, 3, 6, 10]),
)
def test_the_refinement_is_the_reference_one(seed, n, shape, cap) -> None:
    """``refine`` against the first implementation, on memories a run filled (nested and wider
    procedures included), for drafts of random subtasks under caps tight and loose: the same
    policy, refined subtasks, sub-procedures and depth, bit for bit, or the same error."""
    from tests.helpers import strategies_reference as ref
    from worker.errors import LearnerStateError
    from worker.learners import make_learner
    from worker.settings import RunSettings

    depth, arity = shape
    learner = {"procedure_depth": depth, "procedure_arity": arity}
    settings_ = RunSettings.model_validate(
        {"algorithm": "IM-PB", "seed": seed, "iterations": n, "learner": learner}
    )
    run = make_learner(settings_)
    run.run(n)
    config = run.config_.model_copy(update={"max_policy_size": max(cap, arity)})
    rng = np.random.default_rng(seed)
    for _ in range(20):
        draft = random_procedure(rng, run.memory_, arity)
        try:
            want = ref.refine(run.memory_, config, draft, run.procedures_)
        except LearnerStateError as e:
            with pytest.raises(LearnerStateError, match=str(e)):
                refine(run.memory_, config, draft, run.procedures_)
            continue
        got = refine(run.memory_, config, draft, run.procedures_)
        assert got.policy.tobytes() == want.policy.tobytes()
        assert got.policy.shape == want.policy.shape
        assert [r.tobytes() for r in got.refined] == [r.tobytes() for r in want.refined]
        assert (got.via, got.depth, got.complete) == (want.via, want.depth, want.complete)
