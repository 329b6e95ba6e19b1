"""Everything that determines a run: its settings (``RunSettings``), with the evaluation's config
and defaults (docs/model.md, "Defaults at a glance").

A run names its learner (``algorithm``) and its world (``world_name``), both installed plugins
(docs/plugins.md); its ``learner`` and ``world`` sections are validated by those plugins' own
settings models, so a bad setting is refused naming its field (``learner.gamma``) and a plugin's
settings need no edit here. The paper's learners' settings are ``worker.learners.config``'s
``LearnerConfig``; the arm's (``WorldConfig``) is re-exported here.

This module imports only pydantic, the number types and the plugins' declarations: the server
imports it (the settings are part of the wire format) without loading any learner or engine code.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import (
    AfterValidator,
    BaseModel,
    Field,
    GetJsonSchemaHandler,
    SerializerFunctionWrapHandler,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_serializer,
    model_validator,
)
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import CoreSchema

from worker.plugins import registry
from worker.plugins.declarations import LearnerDeclaration, WorldDeclaration, WorldShape
from worker.settings_types import FINITE, Integer, Real
from worker.world.config import WorldConfig

__all__ = [
    "Algorithm",
    "EvaluationConfig",
    "LearnerSection",
    "PluginSection",
    "RunSettings",
    "SharedLearner",
    "WorldConfig",
    "WorldName",
    "WorldSection",
    "algorithms",
    "learner_gamma",
    "max_policy_size",
    "run_shape",
    "shared_learner_section",
    "world_section",
]

DEFAULT_WORLD = "arm"
MAX_SPACES = 64  # the most outcome spaces a world may declare (space codes are int8 in a batch)


def algorithms() -> tuple[str, ...]:
    """The installed learners' names, in the order the tables and figures list them."""
    return tuple(registry.learners())


class _Installed:
    """A name of an installed plugin: validated against the registry, listed as an enum in the
    JSON schema (the API's and the launch form's), both read when used, not at import."""

    def __init__(self, kind: str) -> None:
        self.kind = kind

    def names(self) -> list[str]:
        return list(registry.learners() if self.kind == "learner" else registry.worlds())

    def __call__(self, value: str) -> str:
        lookup = registry.learner if self.kind == "learner" else registry.world
        lookup(value)  # UnknownPluginError is a ValueError: pydantic reports it at the field
        return value

    def __get_pydantic_json_schema__(
        self, core_schema: CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        schema = handler(core_schema)
        schema["enum"] = self.names()
        return schema


class PluginSection:
    """The ``learner`` or ``world`` section of a run's settings: validated by the run's plugin's
    own settings model; its JSON schema lists every installed plugin's model (the API's page)."""

    def __init__(self, kind: str) -> None:
        self.kind = kind

    def models(self) -> list[type[BaseModel]]:
        """The installed plugins' settings models, each once (the paper's four share one)."""
        found = registry.learners() if self.kind == "learner" else registry.worlds()
        return list(dict.fromkeys(d.settings for d in found.values()))

    def __get_pydantic_json_schema__(
        self, core_schema: CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        schema = handler(core_schema)
        schema["anyOf"] = [
            {"title": m.__name__, **m.model_json_schema(mode=handler.mode)} for m in self.models()
        ]
        return schema


LearnerSection = Annotated[Any, PluginSection("learner")]
"""A learner's settings: those of the plugin the run's ``algorithm`` names."""
WorldSection = Annotated[Any, PluginSection("world")]
"""A world's settings: those of the plugin the run's ``world_name`` names."""

_LEARNER = _Installed("learner")
_WORLD = _Installed("world")
Algorithm = Annotated[str, AfterValidator(_LEARNER), _LEARNER]
"""An installed learner's name (``impb.learners``)."""
WorldName = Annotated[str, AfterValidator(_WORLD), _WORLD]
"""An installed world's name (``impb.worlds``)."""

Iteration = Annotated[Integer, Field(ge=0)]
SpaceIndex = Annotated[Integer, Field(ge=0, le=MAX_SPACES - 1)]  # and below the world's count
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
    world_name: WorldName = Field(DEFAULT_WORLD, description="the world the learner acts in")
    seed: Integer = Field(0, ge=0, le=2**32 - 1)
    iterations: Integer = Field(25_000, ge=1, le=1_000_000)
    # Each validated by its plugin's settings model (``learner_plugin().settings`` and
    # ``world_plugin().settings``); absent, that model's defaults.
    learner: LearnerSection = Field(
        None, validate_default=True, description="the learner's settings"
    )
    world: WorldSection = Field(None, validate_default=True, description="the world's settings")
    evaluation: EvaluationConfig = Field(EvaluationConfig(), validate_default=True)

    @field_validator("learner", mode="before")
    @classmethod
    def _learner_settings(cls, value: Any, info: ValidationInfo) -> Any:
        name = info.data.get("algorithm")
        if name is None:  # the algorithm was refused: the section is checked by every learner
            return shared_learner_section(value, list(algorithms()))
        return _section(registry.learner(name).settings, value)

    @field_validator("world", mode="before")
    @classmethod
    def _world_settings(cls, value: Any, info: ValidationInfo) -> Any:
        name = info.data.get("world_name")
        if name is None:
            return value
        return _section(registry.world(name).settings, value)

    @field_validator("evaluation", mode="after")
    @classmethod
    def _evaluation_in_the_world(
        cls, ev: EvaluationConfig, info: ValidationInfo
    ) -> EvaluationConfig:
        """The analysed spaces default to the world's choice and must be among its spaces."""
        name, settings = info.data.get("world_name"), info.data.get("world")
        if name is None or settings is None:
            return ev
        return evaluation_in_world(ev, name, settings)

    @model_validator(mode="after")
    def _fits_the_world(self) -> RunSettings:
        learner, world = self.learner_plugin(), self.world_plugin()
        missing = sorted(learner.needs - world.features)
        if missing:
            raise ValueError(
                f"algorithm: {learner.name} needs what world {world.name!r} does not offer: "
                f"{', '.join(missing)}"
            )
        return self

    @model_serializer(mode="wrap")
    def _dump(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """A run of the default world does not name it, as the runs stored before worlds were
        plugins do not: their settings, and the digests of them, read the same."""
        data: dict[str, Any] = handler(self)
        if data.get("world_name") == DEFAULT_WORLD:
            del data["world_name"]
        return data

    def learner_plugin(self) -> LearnerDeclaration:
        return registry.learner(self.algorithm)

    def world_plugin(self) -> WorldDeclaration:
        return registry.world(self.world_name)


def evaluation_in_world(ev: EvaluationConfig, name: str, settings: Any) -> EvaluationConfig:
    """``ev`` with the world's own analysed spaces where it does not name them, checked to be
    among the world's spaces (a sweep's shared settings and a run's alike)."""
    world = registry.world(name)
    own = world.analysis_spaces
    if "analysis_spaces" not in ev.model_fields_set and own and own != ev.analysis_spaces:
        ev = ev.model_copy(update={"analysis_spaces": own})
    n = len(world.shape(settings).spaces)
    bad = [i for i in ev.analysis_spaces if i >= n]
    if bad:
        raise ValueError(
            f"analysis_spaces: space {bad[0]} does not exist: the world has spaces 0..{n - 1}"
        )
    return ev


def world_section(name: str, value: Any) -> BaseModel:
    """A ``world`` section validated by the named world's settings model."""
    return _section(registry.world(name).settings, value)


def _section(model: type[BaseModel], value: Any) -> BaseModel:
    if isinstance(value, model):
        return value
    return model.model_validate({} if value is None else value)


def shared_learner_section(section: Any, algorithms: list[str]) -> Any:
    """The ``learner`` section a sweep's algorithms share, checked by each one's settings model
    on the fields it has; a field none has is refused. Errors are located inside the section
    (``neighbours``; ``SharedLearner`` puts them under ``learner``). One model for all (the
    paper's four): an instance of it."""
    if isinstance(section, BaseModel):
        section = section.model_dump()
    if not isinstance(section, dict):
        section = {}
    models = list(dict.fromkeys(registry.learner(a).settings for a in algorithms))
    known = {n for m in models for n in m.model_fields}
    extra = [n for n in section if n not in known]
    if extra:
        raise ValidationError.from_exception_data(
            "learner",
            [{"type": "extra_forbidden", "loc": (n,), "input": section[n]} for n in extra],
        )
    validated = []
    for model in models:
        own = {k: v for k, v in section.items() if k in model.model_fields}
        validated.append(model.model_validate(own))
    if len(validated) == 1:
        return validated[0]
    merged: dict[str, Any] = {}
    for v in validated:
        merged.update({k: x for k, x in v.model_dump(mode="json").items() if k in section})
    return merged


class SharedLearner(BaseModel):
    """A sweep's ``learner`` section checked for the algorithms in the validation context
    (``{"algorithms": [...]}``; all installed ones without it), its errors under ``learner``."""

    learner: LearnerSection = None

    @field_validator("learner")
    @classmethod
    def _shared(cls, value: Any, info: ValidationInfo) -> Any:
        names = (info.context or {}).get("algorithms") or list(algorithms())
        return shared_learner_section(value, names)


def run_shape(settings: RunSettings) -> WorldShape:
    """The run's policy and outcome spaces: the widths of everything it sends and stores."""
    return settings.world_plugin().shape(settings.world)


def max_policy_size(settings: RunSettings) -> int:
    """The most primitives a record of the run may hold: its learner's ``max_policy_size``, or,
    for a learner without that setting, its world's ``policy.max_size``."""
    own = getattr(settings.learner, "max_policy_size", None)
    return int(own) if own is not None else run_shape(settings).policy.max_size


def learner_gamma(settings: RunSettings) -> float:
    """The run's size penalty ``gamma`` (docs/model.md, "Policy size per task"): its learner's,
    or 1 (the closest outcome, whatever its size) for a learner without that setting."""
    own = getattr(settings.learner, "gamma", None)
    return float(own) if own is not None else 1.0
