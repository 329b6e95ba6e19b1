"""A world and a learner of the tests' own, registered as plugins for a test: in this process
through the registry's entry points (``in_this_process``), in a server process started by a test
through a distribution's metadata on its ``PYTHONPATH`` (``write_distribution``), which is how an
installed plugin is found. Only their light halves exist: nothing here runs."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from importlib.metadata import EntryPoint, EntryPoints
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from worker.plugins import registry
from worker.plugins.declarations import (
    LearnerDeclaration,
    PolicySpace,
    RecordField,
    WorldDeclaration,
    WorldShape,
)
from worker.plugins.spaces import OutcomeSpace

MODULE = __name__
WORLD_NAME = "plane"
LEARNER_NAME = "Plain-Goal"


class PlaneSettings(BaseModel):
    model_config = ConfigDict(extra="forbid")

    width: float = Field(2.0, gt=0, le=10, description="the plane's side")


class PlainGoalSettings(BaseModel):
    model_config = ConfigDict(extra="forbid")

    gamma: float = Field(1.2, gt=0, le=1000, description="cost of a longer policy")
    temperature: float = Field(0.5, gt=0, le=5, description="how widely goals are drawn")


def _shape(settings: PlaneSettings) -> WorldShape:
    half = settings.width / 2
    space = OutcomeSpace(0, "Point", "point", ("x", "y"), (-half, -half), (half, half), 0)
    return WorldShape(PolicySpace(("dx", "dy"), (-1.0, -1.0), (1.0, 1.0), 4), (space,))


def _benchmark(settings: PlaneSettings) -> tuple[np.ndarray, ...]:
    half = settings.width / 2
    return (np.array([[-half, 0.0], [0.0, 0.0], [half, 0.0]]),)


PLANE = WorldDeclaration(
    name=WORLD_NAME,
    version="0.3",
    label="A plane (test world)",
    settings=PlaneSettings,
    shape=_shape,
    benchmark=_benchmark,
    implementation=f"{MODULE}:no_engine",
    cpu_independent=True,
    analysis_spaces=(0,),
    order=50,
)

PLAIN_GOAL = LearnerDeclaration(
    name=LEARNER_NAME,
    version="0.7",
    label="Plain goal babbling (test learner)",
    settings=PlainGoalSettings,
    implementation=f"{MODULE}:NoLearner",
    reads=frozenset({"gamma", "temperature"}),
    strategies=("random", "policy"),
    record_fields=(RecordField("temperature", "float64", (), "the draw's temperature"),),
    order=50,
)


def entry_points(broken: bool = False) -> list[EntryPoint]:
    """The test plugins' entry points (and, with ``broken``, one whose module does not exist)."""
    eps = [
        EntryPoint(WORLD_NAME, f"{MODULE}:PLANE", registry.WORLDS_GROUP),
        EntryPoint(LEARNER_NAME, f"{MODULE}:PLAIN_GOAL", registry.LEARNERS_GROUP),
    ]
    if broken:
        eps.append(EntryPoint("Missing", "no_such_module_x:DECL", registry.LEARNERS_GROUP))
    return eps


@contextmanager
def in_this_process(monkeypatch: Any, broken: bool = False) -> Iterator[None]:
    """The installed plugins and the test ones, for the registry of this process."""
    real = registry.entry_points
    extra = entry_points(broken)

    def with_tests(*, group: str) -> EntryPoints:
        return EntryPoints([*real(group=group), *(e for e in extra if e.group == group)])

    monkeypatch.setattr(registry, "entry_points", with_tests)
    registry.reload()
    try:
        yield
    finally:
        monkeypatch.setattr(registry, "entry_points", real)
        registry.reload()


def write_distribution(directory: Path, broken: bool = False) -> Path:
    """A distribution's metadata declaring the test plugins, under ``directory``: a process with
    ``directory`` on its ``PYTHONPATH`` (and the repository as its working directory) finds
    them as it finds any installed plugin."""
    info = directory / "impb_test_plugins-0.1.dist-info"
    info.mkdir(parents=True, exist_ok=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: impb-test-plugins\nVersion: 0.1\n")
    groups: dict[str, list[str]] = {}
    for ep in entry_points(broken):
        groups.setdefault(ep.group, []).append(f"{ep.name} = {ep.value}")
    text = "".join(f"[{g}]\n" + "\n".join(lines) + "\n\n" for g, lines in groups.items())
    (info / "entry_points.txt").write_text(text)
    return directory


def worlds_with_the_tests() -> list[str]:
    """The worlds a server with the tests' plugins lists, in the registry's order: every
    installed one (the arm first, then any plugin ./dev installed) and the tests' plane last."""
    return [*(n for n in registry.worlds() if n != WORLD_NAME), WORLD_NAME]
