"""The installed worlds and learners, found through entry points (docs/plugins.md).

A plugin is an installed package whose metadata names a declaration under the entry-point group
``impb.worlds`` or ``impb.learners`` (as pytest and MLflow find theirs). The paper's arm and its
four learners are registered by this project's own ``pyproject.toml`` in exactly the same way.
Loading a declaration imports its light half only; ``implementation`` imports the engine and is
called by workers alone.

The registry is read once per process: installing a plugin takes effect at the next start of the
server or the worker (``reload()`` re-reads it, for tests).
"""

from __future__ import annotations

import importlib
import logging
import re
from functools import cache
from importlib.metadata import entry_points
from typing import Any

from worker.plugins.declarations import LearnerDeclaration, WorldDeclaration

__all__ = [
    "LEARNERS_GROUP",
    "WORLDS_GROUP",
    "TargetError",
    "UnknownPluginError",
    "broken",
    "implementation",
    "installed",
    "learner",
    "learners",
    "reload",
    "resolve",
    "world",
    "worlds",
]

WORLDS_GROUP = "impb.worlds"
LEARNERS_GROUP = "impb.learners"
# A plugin's name is a URL path segment, a CSV value and a dashboard label: kept plain.
NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_.+-]{0,63}$")

log = logging.getLogger("impb.plugins")


class UnknownPluginError(ValueError):
    """A name no installed plugin of that kind has."""


@cache
def _load(group: str) -> tuple[dict[str, Any], tuple[str, ...]]:
    kind = WorldDeclaration if group == WORLDS_GROUP else LearnerDeclaration
    found: dict[str, Any] = {}
    failed: list[str] = []
    for ep in entry_points(group=group):
        try:
            decl = ep.load()
        except Exception as exc:  # a broken plugin must not take the lab down with it
            failed.append(f"{group} {ep.name} ({ep.value}): {type(exc).__name__}: {exc}")
            continue
        problem = None
        if not isinstance(decl, kind):
            problem = f"loads a {type(decl).__name__}, not a {kind.__name__}"
        elif decl.name != ep.name:
            problem = f"is registered as {ep.name!r} but declares the name {decl.name!r}"
        elif not NAME.match(decl.name):
            problem = "has a name that is not 1-64 letters, digits or _.+- (a letter first)"
        elif decl.name in found:
            problem = "is registered twice"
        if problem is not None:
            failed.append(f"{group} {ep.name} ({ep.value}) {problem}")
            continue
        found[decl.name] = decl
    for message in failed:
        log.warning("plugin not loaded: %s", message)
    ordered = dict(sorted(found.items(), key=lambda kv: (kv[1].order, kv[0])))
    return ordered, tuple(failed)


def worlds() -> dict[str, WorldDeclaration]:
    """The installed worlds by name, in their declared order."""
    return dict(_load(WORLDS_GROUP)[0])


def learners() -> dict[str, LearnerDeclaration]:
    """The installed learners by name, in their declared order (the tables' and figures')."""
    return dict(_load(LEARNERS_GROUP)[0])


def world(name: str) -> WorldDeclaration:
    found = worlds()
    if name not in found:
        raise UnknownPluginError(f"unknown world {name!r}; installed: {', '.join(found) or 'none'}")
    return found[name]


def learner(name: str) -> LearnerDeclaration:
    found = learners()
    if name not in found:
        raise UnknownPluginError(
            f"unknown algorithm {name!r}; installed: {', '.join(found) or 'none'}"
        )
    return found[name]


def broken() -> list[str]:
    """The entry points that did not load, each with its reason (shown by ``impb plugins``)."""
    return [*_load(WORLDS_GROUP)[1], *_load(LEARNERS_GROUP)[1]]


def installed() -> dict[str, dict[str, str]]:
    """What this process can run: each kind's plugins and their versions (a worker's claim)."""
    return {
        "worlds": {n: d.version for n, d in worlds().items()},
        "learners": {n: d.version for n, d in learners().items()},
    }


class TargetError(ValueError):
    """A ``"module:attr"`` string that is not of that form."""


def resolve(target: str) -> Any:
    """The object ``target`` (``"module:attr"``, the attribute possibly dotted) names, imported
    now; ``TargetError`` for a string not of that form, the import's own error otherwise."""
    module, sep, attr = target.partition(":")
    if not sep or not module or not attr:
        raise TargetError(f"{target!r} is not 'module:attr'")
    obj: Any = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def implementation(decl: WorldDeclaration | LearnerDeclaration) -> Any:
    """The object ``decl.implementation`` names (``"module:attr"``), imported now: workers only."""
    try:
        return resolve(decl.implementation)
    except TargetError:
        raise ValueError(
            f"{decl.name}: implementation must be 'module:attr', not {decl.implementation!r}"
        ) from None


def reload() -> None:
    """Forget what was read, so the next lookup reads the installed entry points again."""
    _load.cache_clear()
