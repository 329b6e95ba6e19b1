"""Experiments: a sweep's input, and its aggregated views."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationInfo,
    WithJsonSchema,
    field_validator,
)

from server.schemas.common import UTCDateTime
from server.schemas.labels import Name, Notes, Tags, Text
from worker.grid import DEFAULT_DESIGN, MAX_RUNS, Design
from worker.settings import (
    DEFAULT_WORLD,
    Algorithm,
    EvaluationConfig,
    LearnerSection,
    SharedLearner,
    WorldName,
    WorldSection,
    algorithms,
    evaluation_in_world,
    shared_learner_section,
    world_section,
)
from worker.settings_types import Integer

MAX_SWEEP = MAX_RUNS

GridIn = dict[str, list[Any]]
"""Setting path (``learner.gamma``) -> its values; checked as a whole by ``worker.grid``."""


class SweepSettings(BaseModel):
    """What the runs of a sweep share: ``RunSettings`` without algorithm and seed.

    ``learner`` and ``world`` are checked per run by its plugins' settings models
    (``worker.grid.plan``): each algorithm takes the learner settings its own model has, and a
    setting that none of the sweep's algorithms has is refused naming it."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    iterations: Integer = Field(25_000, ge=1, le=1_000_000)
    world_name: WorldName = DEFAULT_WORLD
    learner: LearnerSection = Field(default_factory=dict, description="the learners' settings")
    world: WorldSection = Field(
        default_factory=dict, validate_default=True, description="the world's settings"
    )
    evaluation: EvaluationConfig = Field(EvaluationConfig(), validate_default=True)

    @field_validator("learner", mode="before")
    @classmethod
    def _learner(cls, v: Any) -> Any:
        # Checked again against the sweep's own algorithms by ``ExperimentCreate``.
        return shared_learner_section(v, list(algorithms()))

    @field_validator("world", mode="before")
    @classmethod
    def _world(cls, v: Any, info: ValidationInfo) -> Any:
        name = info.data.get("world_name")
        return v if name is None else world_section(name, v)

    @field_validator("evaluation", mode="after")
    @classmethod
    def _evaluation(cls, v: EvaluationConfig, info: ValidationInfo) -> EvaluationConfig:
        name, world = info.data.get("world_name"), info.data.get("world")
        return v if name is None or world is None else evaluation_in_world(v, name, world)


MAX_SEEDS = 10_000


def _seed_count(v: Any) -> Any:
    """A count ``n`` of seeds is the seeds 0..n-1, as in a sweep file and ``Lab.launch``."""
    if isinstance(v, int) and not isinstance(v, bool):
        if not 1 <= v <= MAX_SEEDS:
            raise ValueError(f"a count of seeds must lie in [1, {MAX_SEEDS}]")
        return list(range(v))
    return v


Seeds = Annotated[
    list[Integer],
    BeforeValidator(_seed_count),
    WithJsonSchema(
        {
            "anyOf": [
                {
                    "type": "array",
                    "items": {"type": "integer"},
                    "minItems": 1,
                    "maxItems": MAX_SEEDS,
                },
                {"type": "integer", "minimum": 1, "maximum": MAX_SEEDS},
            ],
            "description": "the seeds, or their count n (the seeds 0..n-1)",
        }
    ),
]


def _check_seeds(v: list[int]) -> list[int]:
    if len(set(v)) != len(v):
        raise ValueError("seeds must not repeat")
    if any(s < 0 or s > 2**32 - 1 for s in v):
        raise ValueError("seeds must lie in [0, 2**32 - 1]")
    return v


class ExperimentCreate(BaseModel):
    """A sweep: one run per (algorithm, grid cell, seed), all with the shared ``settings`` and
    the cell's values (``grid``: setting path -> values; cells an algorithm cannot tell apart
    are one run for it). ``design`` says which cells the grid has: every combination
    (``grid``) or each value varied alone from the first values (``one-at-a-time``)."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(min_length=1, max_length=200)
    description: str = Field("", max_length=10_000)
    algorithms: list[Algorithm] = Field(min_length=1)
    seeds: Seeds = Field(min_length=1, max_length=MAX_SEEDS)
    settings: SweepSettings = SweepSettings()
    grid: GridIn = Field(default_factory=dict, max_length=50)
    design: Design = Field(
        DEFAULT_DESIGN,
        description="the grid's cells: 'grid', every combination of the values; "
        "'one-at-a-time', the first values, and each other value varied alone from them",
    )
    tags: Tags = []
    notes: Notes = ""
    max_attempts: Integer | None = Field(None, ge=1, le=100)

    @field_validator("algorithms")
    @classmethod
    def _unique_algorithms(cls, v: list[str]) -> list[str]:
        if len(set(v)) != len(v):
            raise ValueError("algorithms must not repeat")
        return v

    @field_validator("seeds")
    @classmethod
    def _valid_seeds(cls, v: list[int]) -> list[int]:
        return _check_seeds(v)

    @field_validator("settings")
    @classmethod
    def _learner_settings(cls, v: SweepSettings, info: ValidationInfo) -> SweepSettings:
        algorithms = info.data.get("algorithms")
        if not algorithms:  # refused already: that is the error to read
            return v
        shared = SharedLearner.model_validate(
            {"learner": v.learner}, context={"algorithms": algorithms}
        )
        return v.model_copy(update={"learner": shared.learner})

    def size(self) -> int:
        return len(self.algorithms) * len(self.seeds)


class ExperimentExtend(BaseModel):
    """More of an experiment: seeds, values of its grid's paths, algorithms. Only the runs the
    experiment lacks are queued; the whole extended grid is validated first."""

    model_config = ConfigDict(extra="forbid")

    seeds: list[Integer] = Field(default_factory=list, max_length=10_000)
    grid: GridIn = Field(default_factory=dict, max_length=50)
    algorithms: list[Algorithm] = Field(default_factory=list)

    @field_validator("seeds")
    @classmethod
    def _valid_seeds(cls, v: list[int]) -> list[int]:
        return _check_seeds(v)


class ExperimentUpdate(BaseModel):
    """Rename, describe, tag, annotate; absent fields are left as they are."""

    model_config = ConfigDict(extra="forbid")

    name: Name | None = None
    description: Annotated[Text, Field(max_length=10_000)] | None = None
    tags: Tags | None = None
    notes: Notes | None = None


class ExperimentProgress(BaseModel):
    """How far an experiment is: runs by status, iterations done, and an estimate of the rest
    (the remaining iterations over the running runs' summed rate; null with none running)."""

    experiment_id: int
    runs: int
    done: int
    status_counts: dict[str, int]
    iterations_done: int
    iterations_total: int
    rate: float | None
    eta_seconds: float | None


class ExperimentPublic(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    name: str
    description: str
    algorithms: list[str]
    seeds: list[int]
    settings: dict[str, Any]
    grid: dict[str, list[Any]] = {}
    design: Design = DEFAULT_DESIGN
    tags: list[str] = []
    notes: str = ""
    created_at: UTCDateTime
    status_counts: dict[str, int] = {}
    plugins: dict[str, dict[str, str]] | None = Field(
        None,
        description="the worlds and learners it started with, at their versions ({'worlds': "
        "{name: version}, 'learners': {...}}): every run of it, later ones too, runs these",
    )


class MeanStd(BaseModel):
    mean: list[float | None]
    std: list[float | None]
    # The other spreads the dashboard offers (standard error = std / sqrt(count), min-max).
    min: list[float | None] | None = None
    max: list[float | None] | None = None
    count: list[int] | None = None


class AlgorithmCurves(BaseModel):
    runs: int
    run_ids: list[int]
    spaces: dict[str, MeanStd]
    global_: MeanStd = Field(alias="global")

    model_config = ConfigDict(populate_by_name=True)


class SkippedResult(BaseModel):
    """A finished run whose stored result a view left out: it fails the completion's checks
    (stored before them, or written by hand), and reading it would break the whole view."""

    run_id: int
    reason: str


class ExperimentCurves(BaseModel):
    """Mean and std over an algorithm's finished runs, on the schedule common to all runs."""

    experiment_id: int
    iterations: list[int]
    algorithms: dict[str, AlgorithmCurves]
    skipped: list[SkippedResult] = []


class SizeHistogram(BaseModel):
    sizes: list[int]
    counts: list[int]  # summed over runs
    mean: list[float]  # per run
    fraction: list[float]


class AlgorithmHistograms(BaseModel):
    runs: int
    spaces: dict[str, SizeHistogram]


class ExperimentHistograms(BaseModel):
    experiment_id: int
    algorithms: dict[str, AlgorithmHistograms]
    skipped: list[SkippedResult] = []
