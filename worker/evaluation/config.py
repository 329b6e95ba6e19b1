"""Evaluation settings (shared/spec/evaluation.md) with the spec's defaults."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class EvaluationConfig(BaseModel):
    """When to evaluate, what an unreached space scores, and the policy-size analysis."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    early: tuple[int, ...] = Field((0, 10, 25, 50, 100, 250, 500), description="first points")
    every: int = Field(500, ge=1, description="then every this many iterations")
    unreached_error: float = Field(5.0, ge=0, description="score of a space never reached")
    analysis_goals: int = Field(1_000_000, ge=0, le=10_000_000, description="goals per space")
    analysis_spaces: tuple[int, ...] = Field((0, 1, 2), description="spaces analysed")

    def schedule(self, iterations: int) -> list[int]:
        """Iterations at which to evaluate: the early points, every ``every``, and the last."""
        points = {t for t in self.early if t <= iterations}
        points.update(range(self.every, iterations + 1, self.every))
        points.add(iterations)
        return sorted(points)
