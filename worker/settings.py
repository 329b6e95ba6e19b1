"""Everything that determines a run, in one module: the run's settings (``RunSettings``) and the
learner and evaluation configs it holds, with their defaults (where each comes from, the paper or
our choice: docs/model.md, "Defaults at a glance"). The world's own config (``WorldConfig``) stays
with the world, whose outcome spaces are derived from it, and is re-exported here.

This module imports only pydantic, the number types and the world's config and spaces: the server
imports it (the settings are part of the wire format) without loading any learner code.
"""

from __future__ import annotations

from typing import Annotated, Literal, get_args

from pydantic import BaseModel, Field, model_validator

from worker.settings_types import FINITE, Integer, Real
from worker.world.config import WorldConfig
from worker.world.spaces import SPACES

__all__ = [
    "ALGORITHMS",
    "LEARNER_READS",
    "Algorithm",
    "EvaluationConfig",
    "LearnerConfig",
    "RunSettings",
    "WorldConfig",
]

# The algorithms a run may run, in the order the tables and figures list them; the literal is
# their one spelling, for the type checker and the settings' validation alike.
Algorithm = Literal["RandomPolicy", "SAGG-RIAC", "Random-PB", "IM-PB"]
ALGORITHMS: tuple[Algorithm, ...] = get_args(Algorithm)

# The progress measures of the interest model (docs/progress.md). Settings recorded before the
# setting existed ran ``memory`` (``PROGRESS_BEFORE_THE_SETTING``): the readers of stored
# settings (worker.protocol.stored_settings, migration 0008) say so, while a new request that
# leaves it out gets the default.
Progress = Literal["memory", "sgim-acts"]
PROGRESS_MEASURES: tuple[Progress, ...] = get_args(Progress)
PROGRESS_BEFORE_THE_SETTING = "memory"


class LearnerConfig(BaseModel):
    """Every setting of the four learners; each algorithm reads the fields it uses."""

    model_config = FINITE

    # At most 1000: gamma ** max_policy_size (<= 100) must stay finite, or every perf is inf.
    gamma: Real = Field(1.2, gt=0, le=1000, description="perf = dn * gamma ** size (paper)")
    max_random_size: Integer = Field(5, ge=1, le=50, description="random policies: size in 1..this")
    max_policy_size: Integer = Field(10, ge=2, le=100, description="refined procedures: size cap")
    # Local linear regression.
    neighbours: Integer = Field(10, ge=1, le=1000, description="k nearest neighbours")
    ridge: Real = Field(1e-3, ge=0)
    local_noise: Real = Field(0.05, ge=0, description="Gaussian noise, normalized units")
    distance_floor: Real = Field(1e-12, gt=0, description="floor of d_k in the weights")
    # Random or local: explore randomly with probability min(1, explore_base + explore_slope*d*).
    explore_base: Real = Field(0.1, ge=0, le=1)
    explore_slope: Real = Field(9.0, ge=0)
    # Interest model.
    progress: Progress = Field(
        "sgim-acts",
        description="value of a goal point: sgim-acts (competence, its progress per region) "
        "or memory (D_before - D_after: how much closer the memory came to the goal)",
    )
    cost_policy: Real = Field(1.0, gt=0, description="K(policy strategy)")
    cost_procedure: Real = Field(1.0, gt=0, description="K(procedure strategy)")
    interest_window: Integer = Field(20, ge=1, description="last points of a strategy averaged")
    split_threshold: Integer = Field(50, ge=2, description="a leaf with more points is split")
    min_split_width: Real = Field(1e-3, ge=0, description="normalized width of a side")
    p_mode1: Real = Field(0.25, ge=0, le=1, description="random goal (paper's source)")
    p_mode2: Real = Field(0.60, ge=0, le=1, description="leaf by interest")
    p_mode3: Real = Field(0.15, ge=0, le=1, description="best leaf, best point")
    mode3_noise: Real = Field(0.05, ge=0, description="normalized")
    # Random-PB.
    p_random_procedure: Real = Field(0.5, ge=0, le=1)

    @model_validator(mode="after")
    def _check(self) -> LearnerConfig:
        total = self.p_mode1 + self.p_mode2 + self.p_mode3
        if abs(total - 1.0) > 1e-9:
            raise ValueError(f"p_mode1 + p_mode2 + p_mode3 must sum to 1, not {total:g}")
        if self.max_random_size > self.max_policy_size:
            raise ValueError("max_random_size must not exceed max_policy_size")
        return self


# The learner settings each algorithm reads, as data the server may import (it never imports
# the learners). Every algorithm keeps an episodic memory ranked by ``dn * gamma ** size``, draws
# random policies of up to ``max_random_size`` primitives and has its memory analysed up to
# ``max_policy_size``; the rest is what its strategies and interest model read
# (``worker/learners/algorithms.py``, ``strategies.py``, ``interest_model.py``). A grid's cells
# that differ only in settings an algorithm does not read are one run for that algorithm.
_COMMON = frozenset({"gamma", "max_random_size", "max_policy_size"})
_POLICY_OPTIMIZATION = frozenset(
    {"neighbours", "ridge", "local_noise", "distance_floor", "explore_base", "explore_slope"}
)
_INTEREST_MODEL = frozenset(
    {
        "progress",
        "interest_window",
        "split_threshold",
        "min_split_width",
        "p_mode1",
        "p_mode2",
        "p_mode3",
        "mode3_noise",
    }
)
LEARNER_READS: dict[str, frozenset[str]] = {
    "RandomPolicy": _COMMON,
    "Random-PB": _COMMON | {"p_random_procedure"},
    "SAGG-RIAC": _COMMON | _POLICY_OPTIMIZATION | _INTEREST_MODEL | {"cost_policy"},
    "IM-PB": _COMMON | _POLICY_OPTIMIZATION | _INTEREST_MODEL | {"cost_policy", "cost_procedure"},
}


Iteration = Annotated[Integer, Field(ge=0)]
SpaceIndex = Annotated[Integer, Field(ge=0, le=len(SPACES) - 1)]
AnalysisGamma = Annotated[Real, Field(gt=0, le=1000)]  # the bounds of learner.gamma


class EvaluationConfig(BaseModel):
    """When to evaluate, what an unreached space scores, and the policy-size analysis."""

    model_config = FINITE

    early: tuple[Iteration, ...] = Field((0, 10, 25, 50, 100, 250, 500), description="first points")
    every: Integer = Field(500, ge=1, description="then every this many iterations")
    unreached_error: Real = Field(5.0, ge=0, description="score of a space never reached")
    analysis_goals: Integer = Field(1_000_000, ge=0, le=10_000_000, description="goals per space")
    analysis_spaces: tuple[SpaceIndex, ...] = Field((0, 1, 2), description="spaces analysed")
    # docs/model.md, "Policy size per task": the analysis is read at learner.gamma and again at
    # each of these on the same goals; 1 is the paper's words ("the closest outcome").
    analysis_gammas: tuple[AnalysisGamma, ...] = Field(
        (1.0,), max_length=8, description="further readings of the analysis, besides learner.gamma"
    )

    def schedule(self, iterations: int) -> list[int]:
        """Iterations at which to evaluate: the early points, every ``every``, and the last."""
        points = {t for t in self.early if t <= iterations}
        points.update(range(self.every, iterations + 1, self.every))
        points.add(iterations)
        return sorted(points)


class RunSettings(BaseModel):
    """Everything that determines a run: same settings, same episode log, bit for bit."""

    model_config = FINITE

    algorithm: Algorithm
    seed: Integer = Field(0, ge=0, le=2**32 - 1)
    iterations: Integer = Field(25_000, ge=1, le=1_000_000)
    learner: LearnerConfig = LearnerConfig()
    world: WorldConfig = WorldConfig()
    evaluation: EvaluationConfig = EvaluationConfig()
