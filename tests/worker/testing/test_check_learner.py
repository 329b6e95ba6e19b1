"""``check_learner`` passes on every installed learner (the paper's four, and the example
plugin ``examples/impb-random-goal`` when installed) and fails, naming the check, on learners that
break the contract: each broken learner below is a small class of this module, named by its
declaration's ``implementation`` as a plugin's class is."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from worker.learners.algorithms import Plan, RandomPolicy
from worker.learners.config import LearnerConfig
from worker.plugins import LearnerDeclaration, registry
from worker.protocol import EpisodeRecord
from worker.testing import ConformanceError, check_learner

HERE = __name__


@pytest.mark.parametrize("name", list(registry.learners()))
def test_every_installed_learner_conforms(name: str) -> None:
    check_learner(registry.learner(name))


@pytest.mark.parametrize("name", ["SAGG-RIAC", "IM-PB"])
def test_the_goal_directed_learners_conform_exploring_locally(name: str) -> None:
    """Mostly local exploration from the start: determinism and replay on the regression's path."""
    check_learner(registry.learner(name), settings=LearnerConfig(explore_base=0.2, explore_slope=0))


def test_the_example_plugin_is_installed_here() -> None:
    """./dev installs examples/impb-random-goal: its learner is among those checked above."""
    assert "Random-Goal" in registry.learners()


class Uniform(RandomPolicy):
    """A conforming learner outside the registry: the baseline's random policies."""


class GlobalRandom(RandomPolicy):
    """Draws its policies from numpy's global generator."""

    def _plan(self) -> Plan:
        size = int(np.random.randint(1, self.config_.max_random_size + 1))
        return Plan(np.random.uniform(-1, 1, (size, self.primitive_size_)), "random")


class Unseeded(RandomPolicy):
    """A generator of its own, seeded from the operating system's entropy."""

    def reset(self) -> Unseeded:
        super().reset()
        self.rng_ = np.random.default_rng()
        return self


class FixedSeed(RandomPolicy):
    """Always seed 42, whatever the run's seed."""

    def reset(self) -> FixedSeed:
        super().reset()
        self.rng_ = np.random.default_rng(42)
        return self


class ForgetfulReplay(RandomPolicy):
    """Replays by counting the record without drawing its plan again: the generator lags."""

    def replay(self, record: EpisodeRecord) -> EpisodeRecord:
        self._ensure()
        self.iteration_ += 1
        return record


class ForgetfulRestore(RandomPolicy):
    """Its ``restore`` forgets the state's generator."""

    def restore(self, state: dict[str, Any]) -> ForgetfulRestore:
        self.reset()
        return self


class LiveState(RandomPolicy):
    """A state holding a live object, which no checkpoint can store."""

    def state(self) -> dict[str, Any]:
        return {**super().state(), "rng": self.rng_}


class WrongStrategy(RandomPolicy):
    """Records a strategy its declaration does not list."""

    def _plan(self) -> Plan:
        return replace(super()._plan(), strategy="procedure")


class Oversized(RandomPolicy):
    """A policy parameter outside the arm's [-1, 1]."""

    def _plan(self) -> Plan:
        plan = super()._plan()
        return replace(plan, policy=plan.policy * 3)


BASE = LearnerDeclaration(
    name="Uniform",
    version="1.0",
    label="Uniform random policies",
    settings=LearnerConfig,
    implementation=f"{HERE}:Uniform",
    reads=frozenset({"gamma", "max_random_size", "max_policy_size"}),
    strategies=("random",),
)


def test_a_conforming_learner_outside_the_registry_passes() -> None:
    check_learner(BASE)


@pytest.mark.parametrize(
    ("cls", "message"),
    [
        (
            "GlobalRandom",
            r"learner 'Uniform': global random state: the learner drew from numpy's",
        ),
        (
            "Unseeded",
            r"learner 'Uniform': determinism: two learners of the same settings and seed 0 "
            r"differ at record 0 \(iteration 1\)",
        ),
        ("FixedSeed", r"learner 'Uniform': seed: seeds 0 and 1 gave the same 80 records"),
        (
            "ForgetfulReplay",
            r"learner 'Uniform': replay: after replaying 50 records the learner runs on "
            r"differently",
        ),
        (
            "ForgetfulRestore",
            r"learner 'Uniform': state: a learner restored from state\(\) at iteration 50 runs "
            r"on differently",
        ),
        (
            "LiveState",
            r"learner 'Uniform': state: state\(\) holds what a checkpoint cannot store",
        ),
        (
            "WrongStrategy",
            r"learner 'Uniform': records: record 0: strategy 'procedure' is not among the "
            r"declared \('random',\)",
        ),
        (
            "Oversized",
            r"learner 'Uniform': produce: after \d+ iterations: policy parameters outside the "
            r"policy space's bounds",
        ),
        ("Nowhere", r"learner 'Uniform': implementation: '.*:Nowhere' does not load"),
    ],
)
def test_a_broken_learner_fails_naming_the_check(cls: str, message: str) -> None:
    with pytest.raises(ConformanceError, match=message):
        check_learner(replace(BASE, implementation=f"{HERE}:{cls}"))


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        (
            {"reads": frozenset({"gamma", "temperature"})},
            r"learner 'Uniform': reads: 'temperature' is not a setting of LearnerConfig",
        ),
        ({"label": ""}, r"learner 'Uniform': label: must be a non-empty string"),
        ({"colour": "blue"}, r"learner 'Uniform': colour: 'blue' is not None or '#rrggbb'"),
        (
            {"strategies": ("random", "dreaming")},
            r"learner 'Uniform': strategies: \('random', 'dreaming'\) must be some of",
        ),
        (
            {"needs": frozenset({"telepathy"})},
            r"learner 'Uniform': needs: world 'arm' does not offer telepathy",
        ),
    ],
)
def test_a_broken_declaration_fails_naming_the_field(changes: dict[str, Any], message: str) -> None:
    with pytest.raises(ConformanceError, match=message):
        check_learner(replace(BASE, **changes))
