"""The settings of the paper's four learners (docs/model.md, "Defaults at a glance"): one model,
of which each algorithm reads its part (``worker.learners.declarations``).

Light by design (pydantic and the number types): the learners' declarations, and through them the
server, import it without loading any learner code.
"""

from __future__ import annotations

from typing import Any, Literal, get_args

from pydantic import (
    BaseModel,
    Field,
    SerializerFunctionWrapHandler,
    model_serializer,
    model_validator,
)

from worker.settings_types import FINITE, Integer, Real

__all__ = [
    "CREDITS",
    "PROGRESS_BEFORE_THE_SETTING",
    "PROGRESS_MEASURES",
    "Credit",
    "LearnerConfig",
    "Progress",
    "stored_section",
]

# The progress measures of the interest model (docs/progress.md). Settings recorded before the
# setting existed ran ``memory`` (``PROGRESS_BEFORE_THE_SETTING``): the readers of stored
# settings (worker.protocol.stored_settings, migration 0008) say so, while a new request that
# leaves it out gets the default.
Progress = Literal["memory", "sgim-acts"]
PROGRESS_MEASURES: tuple[Progress, ...] = get_args(Progress)
PROGRESS_BEFORE_THE_SETTING = "memory"

# Which records of an episode credit the interest model's outcome points and the procedural
# memory (docs/model.md, "Procedures of any depth and arity, and credit").
Credit = Literal["final", "every"]
CREDITS: tuple[Credit, ...] = get_args(Credit)

# Settings a dump leaves out at their default, the paper's behaviour: the settings every run
# had before these existed, so a default run's stored settings (and anything keyed on them)
# read the same as they always did.
OMITTED_AT_DEFAULT = ("procedure_depth", "procedure_arity", "credit")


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
    # Procedures (docs/model.md, "Procedures of any depth and arity, and credit"); the
    # defaults are the paper's procedures: two subtasks, each reached by a policy.
    procedure_depth: Integer = Field(
        1,
        ge=1,
        le=4,
        description="levels of procedures a refinement may nest: 1, every subtask is reached by "
        "a policy (paper); 2, a subtask best reached by a stored procedure is reached by that "
        "procedure, refined in turn",
    )
    procedure_arity: Integer = Field(
        2, ge=2, le=4, description="subtasks a procedure chains (paper: 2)"
    )
    credit: Credit = Field(
        "final",
        description="records of an episode that credit the interest model's outcome points and "
        "the procedural memory: final (the last record, paper's reading) or every (each "
        "distinct outcome a record reached)",
    )

    # No return annotation: pydantic then keeps the model's own schema for dumps (an annotated
    # ``dict`` would make the serialization schema a bare object).
    @model_serializer(mode="wrap")
    def _dump(self, handler: SerializerFunctionWrapHandler):  # type: ignore[no-untyped-def]
        data: dict[str, Any] = handler(self)
        for name in OMITTED_AT_DEFAULT:
            if name in data and getattr(self, name) == type(self).model_fields[name].default:
                del data[name]
        return data

    @model_validator(mode="after")
    def _check(self) -> LearnerConfig:
        total = self.p_mode1 + self.p_mode2 + self.p_mode3
        if abs(total - 1.0) > 1e-9:
            raise ValueError(f"p_mode1 + p_mode2 + p_mode3 must sum to 1, not {total:g}")
        if self.max_random_size > self.max_policy_size:
            raise ValueError("max_random_size must not exceed max_policy_size")
        if self.procedure_arity > self.max_policy_size:
            raise ValueError("procedure_arity must not exceed max_policy_size")
        return self


def stored_section(section: dict[str, Any]) -> dict[str, Any]:
    """A ``learner`` section as a stored run meant it: without ``progress``, it was written
    before the setting existed, by a run of the ``memory`` measure (docs/progress.md)."""
    if "progress" in section:
        return section
    return {**section, "progress": PROGRESS_BEFORE_THE_SETTING}
