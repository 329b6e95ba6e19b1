"""Evaluation settings and their defaults (docs/model.md, "The evaluation", "The analysis")."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, Field

from worker.settings_types import FINITE, Integer, Real
from worker.world.spaces import SPACES

Iteration = Annotated[Integer, Field(ge=0)]
SpaceIndex = Annotated[Integer, Field(ge=0, le=len(SPACES) - 1)]


class EvaluationConfig(BaseModel):
    """When to evaluate, what an unreached space scores, and the policy-size analysis."""

    model_config = FINITE

    early: tuple[Iteration, ...] = Field((0, 10, 25, 50, 100, 250, 500), description="first points")
    every: Integer = Field(500, ge=1, description="then every this many iterations")
    unreached_error: Real = Field(5.0, ge=0, description="score of a space never reached")
    analysis_goals: Integer = Field(1_000_000, ge=0, le=10_000_000, description="goals per space")
    analysis_spaces: tuple[SpaceIndex, ...] = Field((0, 1, 2), description="spaces analysed")

    def schedule(self, iterations: int) -> list[int]:
        """Iterations at which to evaluate: the early points, every ``every``, and the last."""
        points = {t for t in self.early if t <= iterations}
        points.update(range(self.every, iterations + 1, self.every))
        points.add(iterations)
        return sorted(points)
