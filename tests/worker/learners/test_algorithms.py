"""The four learners end to end: coverage of the spaces, records, determinism, bad settings."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from worker.learners import make_learner
from worker.learners.config import LearnerConfig
from worker.learners.declarations import ALGORITHMS
from worker.protocol import EpisodeBatch, EpisodeRecord
from worker.settings import RunSettings
from worker.world.spaces import N_SPACES, TOTAL_DIM

ITERATIONS = 2_000


@pytest.fixture(scope="module", params=ALGORITHMS)
def finished(request):
    """Each algorithm after 2,000 iterations (seed 0): the learner and its records."""
    learner = make_learner(RunSettings(algorithm=request.param, seed=0, iterations=ITERATIONS))
    return learner, learner.run(ITERATIONS)


def test_memory_reaches_every_space_but_the_drawing(finished):
    learner, _ = finished
    for space in (0, 1, 3, 4, 5):
        assert learner.memory_.space_count(space) > 0, f"space {space} never reached"


def test_records_are_well_formed_and_match_the_memory(finished):
    learner, records = finished
    cfg = learner.config_
    assert learner.iteration_ == ITERATIONS
    assert [r.iteration for r in records] == list(range(1, ITERATIONS + 1))
    assert len(learner.memory_) == sum(r.size for r in records)
    for r in records:
        assert r.policy.shape[1] == 13 and 1 <= r.size <= cfg.max_policy_size
        assert r.outcomes.shape == (r.size, TOTAL_DIM)
        assert np.all(np.abs(r.policy) <= 1.0)
        if r.strategy == "procedure":
            assert r.procedure is not None and r.exploration in ("random", "local")
        else:
            assert r.procedure is None
    # The memory holds exactly the records' prefixes, in order.
    sizes0 = np.concatenate([np.arange(1, r.size + 1) for r in records])
    np.testing.assert_array_equal(learner.memory_.space_sizes(0), sizes0)
    last = records[-1]
    np.testing.assert_array_equal(learner.memory_.space_policies(0)[-1], last.policy)
    np.testing.assert_array_equal(learner.memory_.space_outcomes(0)[-1], last.outcomes[-1, :3])
    # Records travel: a batch round trip keeps them.
    batch = EpisodeBatch.from_bytes(EpisodeBatch.from_records(records[:50]).to_bytes())
    assert batch.digest() == EpisodeBatch.from_records(records[:50]).digest()


def test_each_algorithm_chooses_as_the_paper_says(finished):
    learner, records = finished
    strategies = {r.strategy for r in records}
    algorithm = learner.algorithm
    if algorithm == "RandomPolicy":
        assert strategies == {"random"}
    elif algorithm == "Random-PB":
        assert strategies == {"random", "procedure"}
        share = np.mean([r.strategy == "procedure" for r in records])
        assert abs(share - 0.5) < 0.05
        assert all(r.goal is None for r in records)
    elif algorithm == "SAGG-RIAC":
        assert strategies == {"policy"}
        assert {r.mode for r in records} == {1, 2, 3}
        assert {r.exploration for r in records} == {"random", "local"}
    else:
        assert strategies == {"policy", "procedure"}
        assert {r.mode for r in records} == {1, 2, 3}
        explorations = {(r.strategy, r.exploration) for r in records}
        assert ("procedure", "local") in explorations and ("policy", "local") in explorations
        assert len(learner.procedures_) == sum(r.strategy == "procedure" for r in records)
    for r in records:
        if r.goal is not None:
            assert r.goal_space is not None and 0 <= r.goal_space < N_SPACES


def test_regions_tile_each_space(finished):
    learner, _ = finished
    regions = learner.regions()
    if learner.algorithm in ("RandomPolicy", "Random-PB"):
        assert regions == {}
        return
    assert len(regions) == N_SPACES
    for space in learner.spaces_:
        leaves = regions[space.name]
        volume = sum(np.prod(np.subtract(r["hi"], r["lo"])) for r in leaves)
        assert volume == pytest.approx(np.prod(space.hi_array - space.lo_array))
    assert sum(len(v) for v in regions.values()) > N_SPACES  # some regions split


def records_equal(a: EpisodeRecord, b: EpisodeRecord) -> bool:
    return (
        (a.iteration, a.strategy, a.mode, a.goal_space, a.goal, a.exploration, a.procedure)
        == (b.iteration, b.strategy, b.mode, b.goal_space, b.goal, b.exploration, b.procedure)
        and np.array_equal(a.policy, b.policy)
        and np.array_equal(a.outcomes, b.outcomes, equal_nan=True)
    )


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_same_seed_same_records_bit_for_bit(algorithm):
    settings = RunSettings(algorithm=algorithm, seed=7)
    first = make_learner(settings).run(300)
    learner = make_learner(settings)
    second = learner.run(300)
    assert all(records_equal(a, b) for a, b in zip(first, second, strict=True))
    # A restart from scratch replays the same run.
    learner.reset()
    assert all(records_equal(a, b) for a, b in zip(first[:50], learner.run(50), strict=True))
    other = make_learner(RunSettings(algorithm=algorithm, seed=8)).run(20)
    assert not all(records_equal(a, b) for a, b in zip(first, other, strict=False))


def test_bad_configuration_is_refused_naming_the_field():
    with pytest.raises(ValidationError, match="gamma"):
        LearnerConfig(gamma=-1.2)
    with pytest.raises(ValidationError, match="p_mode1"):
        LearnerConfig(p_mode1=0.5, p_mode2=0.6, p_mode3=0.15)
    with pytest.raises(ValidationError, match="p_random_procedure"):
        LearnerConfig(p_random_procedure=1.5)
    with pytest.raises(ValidationError, match="algorithm"):
        RunSettings(algorithm="IM-PBB")
    with pytest.raises(ValueError, match="algorithm"):
        make_learner(RunSettings.model_construct(algorithm="IM-PBB", seed=0))


@pytest.mark.parametrize("algorithm", ["Random-PB", "IM-PB"])
def test_tiny_policy_cap_is_respected(algorithm):
    """max_policy_size = 2: a drawing needs 2 primitives, so some procedures cannot fit two
    subtasks; they run pi1 alone (see strategies.refine) and every policy stays within the cap."""
    cfg = LearnerConfig(max_policy_size=2, max_random_size=2)
    records = make_learner(RunSettings(algorithm=algorithm, seed=3, learner=cfg)).run(400)
    assert max(r.size for r in records) <= 2
    assert any(r.strategy == "procedure" for r in records)
