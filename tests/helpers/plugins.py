"""Test declarations installed into the plugin registry for the duration of a test.

``installed(*declarations)`` (a context manager) and ``install(monkeypatch, *declarations)``
make ``worker.plugins.registry`` answer the installed entry points plus the given worlds and
learners, in the registry's order, as if a package had registered them: everything that reads
the registry (``RunSettings``, ``run_shape``, the server's checks and views) sees them. Only
their declarations: a worker never imports their ``implementation`` in these tests.

``TINY_WORLD`` and ``TINY_LEARNER`` are a small world (two spaces of dimensions 1 and 5, a
4-parameter primitive bounded by +-2) and a learner without ``gamma`` or ``max_policy_size``
that adds two record fields: widths unlike the arm's everywhere.

``patch(add, without, versions)`` changes what this process's registry reads more freely (a
world or learner added, one left out, one at another version) and returns the function that
undoes it; ``registered`` is its pytest form. The server of a test runs in the test's process
(``tests.helpers.live_server``), so it sees the change too; a worker process gets its own
through ``tests.helpers.worker_plugins``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from typing import Any

import numpy as np
import pytest
from pydantic import BaseModel, ConfigDict, Field

from worker.plugins import registry
from worker.plugins.declarations import (
    LearnerDeclaration,
    PolicySpace,
    RecordField,
    WorldDeclaration,
    WorldShape,
)
from worker.plugins.spaces import packed

Declaration = WorldDeclaration | LearnerDeclaration


def _loader(
    real: Callable[[str], tuple[dict[str, Any], tuple[str, ...]]], decls: tuple[Declaration, ...]
) -> Callable[[str], tuple[dict[str, Any], tuple[str, ...]]]:
    def load(group: str) -> tuple[dict[str, Any], tuple[str, ...]]:
        found, failed = real(group)
        kind = WorldDeclaration if group == registry.WORLDS_GROUP else LearnerDeclaration
        merged = {**found, **{d.name: d for d in decls if isinstance(d, kind)}}
        ordered = dict(sorted(merged.items(), key=lambda kv: (kv[1].order, kv[0])))
        return ordered, failed

    return load


@contextmanager
def installed(*decls: Declaration) -> Iterator[None]:
    """The registry with ``decls`` added, until the block ends."""
    real = registry._load
    registry._load = _loader(real, decls)  # type: ignore[assignment]
    try:
        yield
    finally:
        registry._load = real


def install(monkeypatch: pytest.MonkeyPatch, *decls: Declaration) -> None:
    """The registry with ``decls`` added, for the rest of the test (undone by ``monkeypatch``)."""
    monkeypatch.setattr(registry, "_load", _loader(registry._load, decls))


class NoSettings(BaseModel):
    """A plugin without settings: its section is ``{}``."""

    model_config = ConfigDict(extra="forbid")


class TinyWorldSettings(BaseModel):
    model_config = ConfigDict(extra="forbid")

    reach: float = Field(1.0, gt=0, le=10, description="the line's length")


def _tiny_shape(settings: TinyWorldSettings) -> WorldShape:
    policy = PolicySpace(("a", "b", "c", "d"), (-2.0,) * 4, (2.0,) * 4, max_size=7)
    spaces = packed(
        (
            ("Line", "a line", ("u",), (0.0,), (settings.reach,)),
            ("Box", "a 5-d box", ("a", "b", "c", "d", "e"), (-1.0,) * 5, (1.0,) * 5),
        )
    )
    return WorldShape(policy, spaces)


def _tiny_benchmark(settings: TinyWorldSettings) -> tuple[np.ndarray, ...]:
    return (np.linspace(0, settings.reach, 5)[:, None], np.zeros((3, 5)))


TINY_WORLD = WorldDeclaration(
    name="tiny",
    version="0.1",
    label="a tiny test world",
    settings=TinyWorldSettings,
    shape=_tiny_shape,
    benchmark=_tiny_benchmark,
    implementation="tests.helpers.plugins:no_engine",
    cpu_independent=True,
    analysis_spaces=(0, 1),
    order=900,
)


class TinyLearnerSettings(BaseModel):
    model_config = ConfigDict(extra="forbid")

    temperature: float = Field(1.0, gt=0, le=100)


TINY_FIELDS = (
    RecordField("temperature", "float64", (), "the learner's temperature at that iteration"),
    RecordField("visits", "int32", (3,), "visits of three cells"),
)

TINY_LEARNER = LearnerDeclaration(
    name="Tiny",
    version="0.1",
    label="a tiny test learner",
    settings=TinyLearnerSettings,
    implementation="tests.helpers.plugins:NoLearner",
    reads=frozenset({"temperature"}),
    strategies=("random",),
    record_fields=TINY_FIELDS,
    order=900,
)


def random_records(
    shape: WorldShape,
    record_fields: tuple[RecordField, ...],
    rng: np.random.Generator,
    first: int,
    n: int,
    max_size: int | None = None,
) -> list[Any]:
    """``n`` records (iterations ``first``, ``first + 1``, ...) of a world of ``shape``: what a
    learner could send, each space reached whole or not at all, goals and subtasks of their
    spaces' dimensions, policies within the policy space's bounds."""
    from worker.protocol import STRATEGIES, EpisodeRecord, ProcedureRecord

    most = shape.policy.max_size if max_size is None else max_size
    lo, hi = np.asarray(shape.policy.lo), np.asarray(shape.policy.hi)
    out = []
    for it in range(first, first + n):
        size = int(rng.integers(1, most + 1))
        policy = rng.uniform(lo, hi, (size, shape.policy.size))
        outcomes = np.full((size, shape.total_dim), np.nan)
        for sp in shape.spaces:
            reached = rng.random(size) < 0.6
            outcomes[reached, sp.slice] = rng.uniform(sp.lo, sp.hi, (int(reached.sum()), sp.dim))
        strategy = STRATEGIES[int(rng.integers(len(STRATEGIES)))]
        goal_space = goal = procedure = None
        if strategy != "random":
            sp = shape.spaces[int(rng.integers(shape.n_spaces))]
            goal_space, goal = sp.index, tuple(rng.uniform(sp.lo, sp.hi).tolist())
        if strategy == "procedure":
            a, b = (shape.spaces[int(i)] for i in rng.integers(shape.n_spaces, size=2))
            sub = [tuple(rng.uniform(s.lo, s.hi).tolist()) for s in (a, b, a, b)]
            procedure = ProcedureRecord(a.index, b.index, *sub)
        fields = {
            rf.name: (
                rng.integers(0, 100, rf.tail)
                if rf.dtype.startswith(("int", "uint"))
                else rng.normal(size=rf.tail)
            ).astype(rf.dtype)
            for rf in record_fields
        }
        out.append(
            EpisodeRecord(
                iteration=it,
                strategy=strategy,
                mode=None if strategy == "random" else int(rng.integers(0, 3)),
                goal_space=goal_space,
                goal=goal,
                exploration=None if strategy == "random" else "local",
                procedure=procedure,
                policy=policy,
                outcomes=outcomes,
                fields=fields,
            )
        )
    return out


def _patched(
    real: Callable[[str], tuple[dict[str, Any], tuple[str, ...]]],
    add: Iterable[Declaration],
    without: Iterable[str],
    versions: Mapping[str, str] | None,
) -> Callable[[str], tuple[dict[str, Any], tuple[str, ...]]]:
    added, drop, moved = list(add), set(without), dict(versions or {})

    def load(group: str) -> tuple[dict[str, Any], tuple[str, ...]]:
        found, failed = real(group)
        kind = WorldDeclaration if group == registry.WORLDS_GROUP else LearnerDeclaration
        out = {n: d for n, d in found.items() if n not in drop}
        out.update({d.name: d for d in added if isinstance(d, kind)})
        for name, version in moved.items():
            if name in out:
                out[name] = dataclasses.replace(out[name], version=version)
        return out, failed

    return load


def patch(
    add: Iterable[Declaration] = (),
    without: Iterable[str] = (),
    versions: Mapping[str, str] | None = None,
) -> Callable[[], None]:
    """The registry with ``add`` registered (replacing a plugin of the same name), the plugins
    named in ``without`` left out, and those in ``versions`` at the version given."""
    real = registry._load
    registry._load = _patched(real, add, without, versions)  # type: ignore[assignment]
    return lambda: setattr(registry, "_load", real)


def registered(
    monkeypatch: pytest.MonkeyPatch,
    add: Iterable[Declaration] = (),
    without: Iterable[str] = (),
    versions: Mapping[str, str] | None = None,
) -> None:
    """``patch`` for the rest of the test (undone by ``monkeypatch``)."""
    monkeypatch.setattr(registry, "_load", _patched(registry._load, add, without, versions))
