"""The settings each algorithm declares it reads (``LEARNER_READS``) are all it reads: changing
any other learner setting leaves its whole run (episode log, curves, analysis) bit for bit the
same. This is what lets a grid merge cells an algorithm cannot tell apart into one run."""

from __future__ import annotations

import pytest

from worker.learners.config import LearnerConfig
from worker.learners.declarations import ALGORITHMS, LEARNER_READS
from worker.protocol import EpisodeBatch
from worker.runner import run
from worker.settings import RunSettings

OTHER = {
    "gamma": 1.5,
    "max_random_size": 4,
    "max_policy_size": 8,
    "neighbours": 5,
    "ridge": 1e-2,
    "local_noise": 0.2,
    "distance_floor": 1e-6,
    "explore_base": 0.5,
    "explore_slope": 2.0,
    "progress": "memory",
    "cost_policy": 3.0,
    "cost_procedure": 0.5,
    "interest_window": 5,
    "split_threshold": 10,
    "min_split_width": 0.1,
    "mode3_noise": 0.3,
    "p_random_procedure": 0.9,
    "procedure_depth": 2,
    "procedure_arity": 3,
    "credit": "every",
}
MODES = {"p_mode1": 0.5, "p_mode2": 0.3, "p_mode3": 0.2}
BASE = {"iterations": 120, "evaluation": {"early": [0, 50], "every": 60, "analysis_goals": 200}}


def _fingerprint(algorithm: str, learner: dict) -> tuple:
    settings = RunSettings.model_validate(
        {**BASE, "algorithm": algorithm, "seed": 3, "learner": learner}
    )
    batches: list[EpisodeBatch] = []
    out = run(settings, on_batch=batches.append)
    return EpisodeBatch.concatenate(batches).digest(), out.curves, out.analysis


def test_every_setting_is_declared_known() -> None:
    assert set(LEARNER_READS) == set(ALGORITHMS)
    for fields in LEARNER_READS.values():
        assert fields <= set(LearnerConfig.model_fields)
    assert set(OTHER) | set(MODES) == set(LearnerConfig.model_fields)


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_unread_settings_change_nothing(algorithm: str) -> None:
    reads = LEARNER_READS[algorithm]
    unread = {k: v for k, v in OTHER.items() if k not in reads}
    if not reads & set(MODES):
        unread.update(MODES)
    assert unread or algorithm == "IM-PB"
    base = _fingerprint(algorithm, {})
    assert _fingerprint(algorithm, unread) == base


@pytest.mark.parametrize("algorithm", ["SAGG-RIAC", "IM-PB", "Random-PB"])
def test_a_read_setting_does_change_the_run(algorithm: str) -> None:
    """The check above can fail: a setting the algorithm reads changes its log."""
    field = {
        "SAGG-RIAC": "local_noise",
        "IM-PB": "cost_procedure",
        "Random-PB": "p_random_procedure",
    }
    key = field[algorithm]
    assert key in LEARNER_READS[algorithm]
    assert _fingerprint(algorithm, {key: OTHER[key]})[0] != _fingerprint(algorithm, {})[0]
