"""The installed worlds and learners (``GET /api/plugins``): what each declares of itself, as
data a client can read (docs/plugins.md), never the declarations themselves (their callables and
"module:attr" names stay in the server)."""

from __future__ import annotations

from typing import Any, Self

from pydantic import BaseModel, Field

from worker.plugins import registry
from worker.plugins.declarations import LearnerDeclaration, RecordField, WorldDeclaration


class RecordFieldPublic(BaseModel):
    """A field a learner adds to its episode records (one more member of a batch)."""

    name: str
    dtype: str
    tail: list[int] = Field(description="a record's row shape beyond the first axis; [] a scalar")
    description: str = ""

    @classmethod
    def of(cls, f: RecordField) -> Self:
        return cls(name=f.name, dtype=f.dtype, tail=list(f.tail), description=f.description)


class LearnerPublic(BaseModel):
    name: str
    version: str
    label: str
    description: str
    colour: str | None = Field(description="its charts' colour; null: the dashboard's palette")
    order: int
    strategies: list[str]
    reads: list[str] = Field(description="the learner settings it reads (grids merge the rest)")
    needs: list[str] = Field(description="the world features it requires")
    record_fields: list[RecordFieldPublic]
    settings_schema: dict[str, Any] = Field(description="its settings' JSON schema")

    @classmethod
    def of(cls, d: LearnerDeclaration) -> Self:
        return cls(
            name=d.name,
            version=d.version,
            label=d.label,
            description=d.description,
            colour=d.colour,
            order=d.order,
            strategies=list(d.strategies),
            reads=sorted(d.reads),
            needs=sorted(d.needs),
            record_fields=[RecordFieldPublic.of(f) for f in d.record_fields],
            settings_schema=d.settings.model_json_schema(),
        )


class WorldPublic(BaseModel):
    name: str
    version: str
    label: str
    description: str
    order: int
    features: list[str] = Field(description="what it offers a learner (sequences, procedures)")
    cpu_independent: bool = Field(description="whether a run gives the same bits on any CPU")
    has_view: bool = Field(description="whether it brings a dashboard view of its own")
    has_claims: bool = Field(description="whether its experiments have a claims check (the arm)")
    analysis_spaces: list[int]
    shape: dict[str, Any] = Field(description="policy and outcome spaces at default settings")
    settings_schema: dict[str, Any] = Field(description="its settings' JSON schema")

    @classmethod
    def of(cls, d: WorldDeclaration) -> Self:
        return cls(
            name=d.name,
            version=d.version,
            label=d.label,
            description=d.description,
            order=d.order,
            features=sorted(d.features),
            cpu_independent=d.cpu_independent,
            has_view=d.view is not None,
            has_claims=d.claims is not None,
            analysis_spaces=list(d.analysis_spaces),
            shape=d.shape(d.settings()).to_dict(),
            settings_schema=d.settings.model_json_schema(),
        )


class PluginsPublic(BaseModel):
    """What this server runs, in the registry's order, and what failed to load."""

    worlds: list[WorldPublic]
    learners: list[LearnerPublic]
    broken: list[str] = Field(description="entry points that did not load, each with its reason")

    @classmethod
    def installed(cls) -> Self:
        return cls(
            worlds=[WorldPublic.of(d) for d in registry.worlds().values()],
            learners=[LearnerPublic.of(d) for d in registry.learners().values()],
            broken=registry.broken(),
        )
