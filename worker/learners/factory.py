"""``make_learner``: the one entry point the runner uses, for any installed learner plugin."""

from __future__ import annotations

from typing import Any

from worker.learners.buffers import return_freed_memory
from worker.plugins import registry
from worker.settings import RunSettings


def make_learner(settings: RunSettings, world: Any = None) -> Any:
    """The learner of ``settings.algorithm`` (its plugin's implementation), reset and ready.

    ``world`` is the run's world engine (``make_world``); None lets the learner build its own.
    Raises ``ValueError`` naming ``algorithm`` for an unknown one.
    """
    return_freed_memory()  # a long run's memory stays what its data need (buffers.py)
    try:
        decl = registry.learner(settings.algorithm)
    except registry.UnknownPluginError as exc:
        raise ValueError(f"algorithm: {exc}") from None
    cls = registry.implementation(decl)
    return cls(settings, world).reset()


def make_world(settings: RunSettings) -> Any:
    """The engine of the run's world (its plugin's implementation) for the run's world settings."""
    factory = registry.implementation(settings.world_plugin())
    return factory(settings.world)
