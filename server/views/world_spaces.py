"""The outcome spaces a view labels its numbers with: those of the run's, or the experiment's,
world (its declaration's ``shape`` at the stored settings), never a global of one world.

Read from stored settings, which may predate a check: settings ``RunSettings`` refuses are read
at their world's default settings (a space's names and labels depend on the world alone), and
a world no longer installed gives the default world's spaces, so an old row still renders.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pydantic import ValidationError

from server.db.session import Database
from server.stores.runs import get_experiment, get_run
from worker.plugins import registry
from worker.plugins.spaces import OutcomeSpace
from worker.settings import DEFAULT_WORLD, RunSettings, run_shape, world_section


def world_spaces(name: str = DEFAULT_WORLD, section: Any = None) -> tuple[OutcomeSpace, ...]:
    """The named world's spaces at ``section`` (its settings; None: its defaults)."""
    try:
        decl = registry.world(name)
    except registry.UnknownPluginError:
        decl = registry.world(DEFAULT_WORLD)
        section = None
    try:
        settings = world_section(decl.name, section)
    except (ValidationError, TypeError):
        settings = decl.settings()
    return decl.shape(settings).spaces


def settings_spaces(stored: Mapping[str, Any]) -> tuple[OutcomeSpace, ...]:
    """A stored run's spaces (``run_shape`` of its settings)."""
    try:
        return run_shape(RunSettings.model_validate(stored)).spaces
    except (ValidationError, TypeError):
        return shared_spaces(stored)


def shared_spaces(stored: Mapping[str, Any]) -> tuple[OutcomeSpace, ...]:
    """The spaces of settings that name a world but maybe no algorithm (a sweep's shared
    settings, ``Experiment.settings``)."""
    name = stored.get("world_name", DEFAULT_WORLD) if isinstance(stored, Mapping) else None
    section = stored.get("world") if isinstance(stored, Mapping) else None
    return world_spaces(name if isinstance(name, str) else DEFAULT_WORLD, section)


def run_spaces(db: Database, run_id: int) -> tuple[OutcomeSpace, ...]:
    with db.transaction(write=False) as s:
        stored = get_run(s, run_id).settings
    return settings_spaces(stored)


def experiment_spaces(db: Database, experiment_id: int) -> tuple[OutcomeSpace, ...]:
    """The spaces of the experiment's runs: its shared settings' world (every run of an
    experiment acts in it)."""
    with db.transaction(write=False) as s:
        stored = get_experiment(s, experiment_id).settings
    return shared_spaces(stored or {})


def column_names(spaces: tuple[OutcomeSpace, ...]) -> dict[str, str]:
    """A CSV's column for each space: its label for the reader, its code in brackets for the
    program that maps it back (``arm tip (Omega0)``); the code alone where it has no label."""
    return {sp.name: f"{sp.label} ({sp.name})" if sp.label else sp.name for sp in spaces}
