"""Test declarations in the plugin registry (``worker.plugins.registry``), without installing
a package: a world or learner added, one left out, one at another version.

``patch`` changes what this process's registry reads (its entry points, then these changes) and
returns the function that undoes it; ``registered`` is the pytest form. The server of a test
runs in the test's process (``tests.helpers.live_server``), so it sees the change too; a worker
process gets its own through ``tests.helpers.worker_plugins``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import pytest

from worker.plugins import registry
from worker.plugins.declarations import LearnerDeclaration, WorldDeclaration

Declaration = WorldDeclaration | LearnerDeclaration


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
