"""Procedures nested (``procedure_depth``), of k subtasks (``procedure_arity``), and which
records credit the learner (``credit``): docs/model.md, "Procedures of any depth and arity, and
credit". The defaults' runs are the golden digests' (tests/worker/test_golden.py)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers.memories import P, policy_of
from worker.learners import make_learner
from worker.learners.config import LearnerConfig
from worker.learners.credit import credited
from worker.learners.memory import EpisodicMemory
from worker.learners.procedural_memory import ProceduralMemory
from worker.learners.strategies import ProcedureDraft, refine
from worker.protocol import EpisodeBatch, layout_of
from worker.runner import run
from worker.settings import RunSettings
from worker.world.spaces import N_SPACES, SPACES, TOTAL_DIM

T1 = np.array([0.5, 0.5, 0.5])  # Omega3
T2 = np.array([-0.5, 0.0, 0.5])  # Omega4
T3 = np.array([0.2, -0.3])  # Omega5


def _execute(memory: EpisodicMemory, policy: np.ndarray, reaches: dict[int, tuple], origin=-1):
    """Add ``policy`` whose last record reaches each space of ``reaches`` at its point (and
    Omega0 far away in every record); returns the outcomes and reached arrays."""
    n = policy.shape[0]
    outcomes = np.full((n, TOTAL_DIM), np.nan)
    reached = np.zeros((n, N_SPACES), dtype=bool)
    outcomes[:, SPACES[0].slice] = (0.9, 0.9, 0.9)
    reached[:, 0] = True
    for space, point in reaches.items():
        outcomes[-1, SPACES[space].slice] = point
        reached[-1, space] = True
    memory.add(policy, outcomes, reached, origin)
    return outcomes, reached


def test_three_subtasks_are_three_chained_policies():
    memory = EpisodicMemory(SPACES, 1.2, P)
    _execute(memory, policy_of(0.1, 2), {3: T1})
    _execute(memory, policy_of(0.2, 1), {4: T2})
    _execute(memory, policy_of(0.3, 3), {5: T3})
    _execute(memory, policy_of(0.4, 1), {5: T3 + 0.5})  # shorter, but far
    config = LearnerConfig(procedure_arity=3)
    out = refine(memory, config, ProcedureDraft((3, 4, 5), (T1, T2, T3)))
    expected = np.vstack((policy_of(0.1, 2), policy_of(0.2, 1), policy_of(0.3, 3)))
    np.testing.assert_array_equal(out.policy, expected)
    assert out.complete and out.via == (-1, -1, -1) and out.depth == 1
    for got, want in zip(out.refined, (T1, T2, T3), strict=True):
        np.testing.assert_allclose(got, want)
    # With room for two of the three only at their best, the first leaves room for the others.
    tight = LearnerConfig(procedure_arity=3, max_policy_size=5, max_random_size=3)
    out = refine(memory, tight, ProcedureDraft((3, 4, 5), (T1, T2, T3)))
    np.testing.assert_array_equal(
        out.policy, np.vstack((policy_of(0.1, 2), policy_of(0.2, 1), policy_of(0.4, 1)))
    )


def _nested_memories() -> tuple[EpisodicMemory, ProceduralMemory, np.ndarray]:
    """A procedure (Omega3 then Omega4, drafted at T1 and T2) whose execution is the best way
    known to reach T3 in Omega5; after it, a better entry for T1 is learnt."""
    memory = EpisodicMemory(SPACES, 1.2, P, track_origins=True)
    procedures = ProceduralMemory(SPACES, 1.2, keep_targets=True)
    _execute(memory, policy_of(0.1, 2), {3: T1 + 0.2})
    _execute(memory, policy_of(0.2, 1), {4: T2})
    executed = np.vstack((policy_of(0.1, 2), policy_of(0.2, 1)))
    pid = len(procedures)
    _execute(memory, executed, {5: T3}, origin=pid)
    procedures.add((3, 4), (T1 + 0.2, T2), [(5, T3)], 3, targets=(T1, T2))
    _execute(memory, policy_of(0.7, 1), {3: T1})  # now the best entry for T1
    _execute(memory, policy_of(0.5, 1), {0: (0.0, 0.0, 0.0)})
    return memory, procedures, executed


def test_a_depth_2_refinement_reaches_a_subtask_by_a_stored_procedure():
    memory, procedures, executed = _nested_memories()
    draft = ProcedureDraft((0, 5), (np.zeros(3), T3))
    first = policy_of(0.5, 1)
    # Depth 1 (the paper): the subtask in Omega5 is the procedure's recorded policy.
    flat = refine(memory, LearnerConfig(), draft, procedures)
    np.testing.assert_array_equal(flat.policy, np.vstack((first, executed)))
    assert flat.via == (-1, -1) and flat.depth == 1
    # Depth 2: the procedure's drafted subtasks are refined again, with what is known now.
    nested = refine(memory, LearnerConfig(procedure_depth=2), draft, procedures)
    np.testing.assert_array_equal(
        nested.policy, np.vstack((first, policy_of(0.7, 1), policy_of(0.2, 1)))
    )
    assert nested.via == (-1, 0) and nested.depth == 2
    np.testing.assert_allclose(nested.refined[1], T3)  # what the subtask is expected to reach


def test_a_nested_refinement_stays_within_the_cap_it_is_given():
    """The sub-procedure replaces its subtask's entry within that entry's budget: with a long
    new entry for T1 that cannot fit, the re-refinement takes the one that does."""
    memory, procedures, _ = _nested_memories()
    _execute(memory, policy_of(0.8, 3), {3: T1 - 0.001})
    draft = ProcedureDraft((0, 5), (np.zeros(3), T3))
    cfg = LearnerConfig(procedure_depth=2, max_policy_size=4, max_random_size=3)
    out = refine(memory, cfg, draft, procedures)
    np.testing.assert_array_equal(
        out.policy, np.vstack((policy_of(0.5, 1), policy_of(0.7, 1), policy_of(0.2, 1)))
    )
    assert out.via == (-1, 0)


def test_every_credits_an_outcome_an_earlier_record_reached_and_final_does_not():
    n = 3
    outcomes = np.full((n, TOTAL_DIM), np.nan)
    reached = np.zeros((n, N_SPACES), dtype=bool)
    outcomes[:, SPACES[0].slice] = [(0.1, 0.0, 0.0), (0.2, 0.0, 0.0), (0.2, 0.0, 0.0)]
    reached[:, 0] = True
    pen = np.array([0.1, 0.6, 0.0])  # Omega1: held by the first primitive, lost after
    outcomes[0, SPACES[1].slice] = pen
    reached[0, 1] = True
    final = credited(outcomes, reached, SPACES, "final")
    assert [i for i, _ in final] == [0]
    np.testing.assert_array_equal(final[0][1], (0.2, 0.0, 0.0))
    every = credited(outcomes, reached, SPACES, "every")
    assert [i for i, _ in every] == [0, 0, 1]  # the tip's repeated last outcome once
    np.testing.assert_array_equal(every[2][1], pen)


@pytest.mark.parametrize(
    ("algorithm", "learner"),
    [
        ("IM-PB", {"procedure_depth": 2}),
        ("IM-PB", {"procedure_arity": 3}),
        ("IM-PB", {"credit": "every"}),
        ("Random-PB", {"procedure_depth": 2, "procedure_arity": 3}),
        ("SAGG-RIAC", {"credit": "every"}),
    ],
)
def test_each_setting_changes_the_run_and_is_deterministic(algorithm, learner):
    base = {"iterations": 400, "evaluation": {"early": [0], "every": 400, "analysis_goals": 50}}

    def digest(section: dict) -> str:
        settings = RunSettings.model_validate(
            {**base, "algorithm": algorithm, "seed": 5, "learner": section}
        )
        batches: list[EpisodeBatch] = []
        run(settings, on_batch=batches.append)
        return EpisodeBatch.concatenate(batches, layout_of(settings)).digest()

    changed = digest(learner)
    assert changed == digest(learner)
    assert changed != digest({})


def test_a_nested_run_of_three_subtasks_records_and_replays_its_procedures():
    settings = RunSettings.model_validate(
        {
            "algorithm": "IM-PB",
            "seed": 2,
            "iterations": 1500,
            "learner": {"procedure_depth": 2, "procedure_arity": 3},
        }
    )
    learner = make_learner(settings)
    records = learner.run(1500)
    procedures = [r for r in records if r.procedure is not None]
    assert procedures
    via = np.array([r.fields["subtask_via"] for r in procedures])
    assert via.shape[1] == 3 and (via >= 0).any()  # some subtask reached by a procedure
    depths = {int(r.fields["tree_depth"]) for r in procedures}
    assert depths == {1, 2}
    assert all(int(r.fields["tree_depth"]) == 0 for r in records if r.procedure is None)
    third = np.array([r.fields["subtask_spaces"][0] for r in procedures])
    assert ((third >= 0) & (third < N_SPACES)).all()
    # Every record travels in a batch of the run's layout and back.
    batch = EpisodeBatch.from_records(records, layout_of(settings))
    back = EpisodeBatch.from_bytes(batch.to_bytes(), layout_of(settings)).records()
    np.testing.assert_array_equal(back[-1].fields["subtask_via"], records[-1].fields["subtask_via"])
    # A second learner replaying the first 1,000 records continues exactly as the first did.
    again = make_learner(settings)
    for r in records[:1000]:
        again.replay(r)
    for r in records[1000:1100]:
        mine = again.step()
        np.testing.assert_array_equal(mine.policy, r.policy)
        assert mine.procedure == r.procedure
    # A record of another run's fields is refused.
    other = records[1100]
    forged = dict(other.fields)
    forged["tree_depth"] = np.int8(3)
    from dataclasses import replace

    with pytest.raises(ValueError, match="not what this run planned"):
        again.replay(replace(other, fields=forged))


def test_arity_must_fit_the_policy_cap():
    with pytest.raises(ValueError, match="procedure_arity must not exceed max_policy_size"):
        LearnerConfig(procedure_arity=4, max_policy_size=3, max_random_size=3)
