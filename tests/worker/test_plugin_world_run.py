"""The paper's learners run in a world that is not the arm: the runner takes the world's engine,
spaces, policy width and benchmark from its declaration (docs/plugins.md), never the arm's."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pytest
from pydantic import BaseModel, ConfigDict, Field

from tests.helpers.plugins import install
from worker.learners.declarations import ALGORITHMS
from worker.plugins.declarations import PolicySpace, WorldDeclaration, WorldShape
from worker.plugins.spaces import packed
from worker.protocol import EpisodeBatch
from worker.runner import run
from worker.settings import RunSettings


class SlideSettings(BaseModel):
    model_config = ConfigDict(extra="forbid")

    gain: float = Field(0.5, gt=0, le=1)


def _shape(settings: SlideSettings) -> WorldShape:
    policy = PolicySpace(("dx", "dy", "lift"), (-1.0,) * 3, (1.0,) * 3, max_size=100)
    spaces = packed(
        (
            ("hand", "the hand", ("x", "y"), (-1.0, -1.0), (1.0, 1.0)),
            ("mark", "a mark left when lifted", ("x",), (-1.0,), (1.0,)),
        )
    )
    return WorldShape(policy, spaces)


def _benchmark(settings: SlideSettings) -> tuple[np.ndarray, ...]:
    axis = np.linspace(-1, 1, 5)
    grid = np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1).reshape(-1, 2)
    return (grid, axis[:, None])


@dataclass(frozen=True)
class Execution:
    outcomes: np.ndarray
    reached: np.ndarray


class Slide:
    """A hand moved by each primitive's (dx, dy); a positive lift leaves a mark at its x."""

    def __init__(self, settings: SlideSettings) -> None:
        self.settings = settings

    def execute(self, policy: object) -> Execution:
        p = np.asarray(policy, dtype=float).reshape(-1, 3)
        hand = np.clip(np.cumsum(p[:, :2] * self.settings.gain, axis=0), -1, 1)
        lifted = np.maximum.accumulate(p[:, 2] > 0)
        mark = np.where(lifted, hand[:, 0], np.nan)
        outcomes = np.column_stack([hand, mark])
        return Execution(outcomes, np.column_stack([np.ones(len(p), bool), lifted]))


SLIDE = WorldDeclaration(
    name="slide",
    version="0.1",
    label="a sliding hand",
    settings=SlideSettings,
    shape=_shape,
    benchmark=_benchmark,
    implementation="tests.worker.test_plugin_world_run:Slide",
    cpu_independent=True,
    features=frozenset({"sequences", "procedures"}),
    analysis_spaces=(0, 1),
    order=900,
)


def _settings(algorithm: str, seed: int) -> RunSettings:
    return RunSettings.model_validate(
        {
            "algorithm": algorithm,
            "world_name": "slide",
            "seed": seed,
            "iterations": 300,
            "evaluation": {"early": [0, 50], "every": 100, "analysis_goals": 200},
        }
    )


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_the_papers_learners_run_in_another_world(
    algorithm: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    install(monkeypatch, SLIDE)
    settings = _settings(algorithm, 3)
    assert settings.world_name == "slide"
    assert settings.evaluation.analysis_spaces == (0, 1)
    batches: list[EpisodeBatch] = []
    out = run(settings, on_batch=batches.append)
    log = EpisodeBatch.concatenate(batches)
    assert log.policies.shape[1] == 3 and log.outcomes.shape[1] == 3
    assert int(log.sizes.max()) <= 100
    curves = out.curves
    assert set(curves["spaces"]) == {"hand", "mark"}
    assert curves["iterations"] == [0, 50, 100, 200, 300]
    assert all(np.isfinite(v) for v in curves["spaces"]["hand"])
    # The hand is reached by every policy: its error falls below its first value.
    assert curves["spaces"]["hand"][-1] < curves["spaces"]["hand"][0]
    assert set(out.analysis["spaces"]) == {"hand", "mark"}
    again: list[EpisodeBatch] = []
    run(_settings(algorithm, 3), on_batch=again.append)
    assert EpisodeBatch.concatenate(again).digest() == log.digest()


def test_a_sweep_of_another_world_analyses_that_worlds_spaces(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A sweep that names no analysed spaces takes its world's (``analysis_spaces``), so a world
    with fewer spaces than the arm's default needs no evaluation section at all."""
    from server.schemas.experiments import ExperimentCreate

    one_space = dataclasses.replace(
        SLIDE,
        name="slide1",
        shape=lambda s: dataclasses.replace(_shape(s), spaces=_shape(s).spaces[:1]),
        benchmark=lambda s: _benchmark(s)[:1],
        analysis_spaces=(0,),
    )
    install(monkeypatch, SLIDE, one_space)
    body = {"name": "x", "algorithms": ["IM-PB", "RandomPolicy"], "seeds": [0]}
    got = ExperimentCreate.model_validate({**body, "settings": {"world_name": "slide1"}})
    assert got.settings.evaluation.analysis_spaces == (0,)
    run = RunSettings.model_validate({**got.settings.model_dump(mode="json"), "algorithm": "IM-PB"})
    assert run.evaluation.analysis_spaces == (0,)
    got = ExperimentCreate.model_validate({**body, "settings": {"world_name": "slide"}})
    assert got.settings.evaluation.analysis_spaces == (0, 1)
