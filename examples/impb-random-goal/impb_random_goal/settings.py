"""The learner's settings: those of the episodic memory and of the policy optimization it shares
with SAGG-RIAC (``worker.learners.strategies.optimize_policy``), with the lab's defaults."""

from __future__ import annotations

from pydantic import BaseModel, Field, model_validator

from worker.settings_types import FINITE, Integer, Real


class RandomGoalSettings(BaseModel):
    """Random goal exploration's settings; the API refuses a bad one naming ``learner.<field>``."""

    model_config = FINITE

    # The episodic memory ranks entries by dn * gamma ** size, as the core learners do.
    gamma: Real = Field(1.2, gt=0, le=1000, description="perf = dn * gamma ** size")
    max_random_size: Integer = Field(5, ge=1, le=50, description="random policies: size in 1..this")
    max_policy_size: Integer = Field(10, ge=2, le=100, description="the analysis' size cap")
    # Local linear regression around the goal.
    neighbours: Integer = Field(10, ge=1, le=1000, description="k nearest neighbours")
    ridge: Real = Field(1e-3, ge=0)
    local_noise: Real = Field(0.05, ge=0, description="Gaussian noise, normalized units")
    distance_floor: Real = Field(1e-12, gt=0, description="floor of d_k in the weights")
    # Random or local: explore randomly with probability min(1, explore_base + explore_slope*d*).
    explore_base: Real = Field(0.1, ge=0, le=1)
    explore_slope: Real = Field(9.0, ge=0)

    @model_validator(mode="after")
    def _sizes(self) -> RandomGoalSettings:
        if self.max_random_size > self.max_policy_size:
            raise ValueError("max_random_size must not exceed max_policy_size")
        return self
