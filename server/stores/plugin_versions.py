"""The plugin versions a run or an experiment records, and which runs a worker's plugins can run.

A run means what it ran: it keeps the name of its world and the versions of its world and
learner, taken from the server's registry when its experiment started (``worker.plugins.
registry``), and the runs an experiment gains later (an extension, a run added to it) take the
versions the experiment recorded, so every run of an experiment runs the same code. Only a
worker whose claim lists the run's world and learner at exactly those versions is handed it
(``queue.claim``, with ``runnable`` as SQL conditions).

``Installed`` is the shape of ``registry.installed()``: ``{"worlds": {name: version},
"learners": {name: version}}``; an experiment's ``plugins`` and a worker's claim have it.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from sqlalchemy import ColumnElement, and_, false, or_

from server.db.models import Run
from worker.plugins import registry

Installed = dict[str, dict[str, str]]


def started_with(world: str, algorithms: Iterable[str]) -> Installed:
    """What an experiment in ``world`` running ``algorithms`` starts with: their versions in the
    server's registry (names the registry lacks are left out: settings validation refuses them
    first)."""
    worlds = registry.installed()["worlds"]
    learners = registry.installed()["learners"]
    return {
        "worlds": {world: worlds[world]} if world in worlds else {},
        "learners": {a: learners[a] for a in algorithms if a in learners},
    }


def extended(plugins: dict[str, Any] | None, world: str, algorithms: Iterable[str]) -> Installed:
    """An experiment's recorded ``plugins`` with the world and learners it gains added at the
    registry's versions; those it recorded keep their versions."""
    have: Installed = {
        "worlds": dict((plugins or {}).get("worlds") or {}),
        "learners": dict((plugins or {}).get("learners") or {}),
    }
    new = started_with(world, algorithms)
    for kind in ("worlds", "learners"):
        for name, version in new[kind].items():
            have[kind].setdefault(name, version)
    return have


def run_versions(plugins: Installed, world: str, algorithm: str) -> tuple[str, str]:
    """The (world version, learner version) a run of ``plugins`` records."""
    return plugins["worlds"][world], plugins["learners"][algorithm]


def runnable(plugins: Installed) -> tuple[ColumnElement[bool], ...]:
    """SQL conditions on ``runs`` selecting the runs a worker with ``plugins`` can run: its
    world and its learner, each at the version the run recorded."""

    def one_of(name_col: Any, version_col: Any, have: dict[str, str]) -> ColumnElement[bool]:
        if not have:
            return false()
        return or_(*(and_(name_col == n, version_col == v) for n, v in sorted(have.items())))

    return (
        one_of(Run.world, Run.world_version, plugins.get("worlds") or {}),
        one_of(Run.algorithm, Run.learner_version, plugins.get("learners") or {}),
    )
