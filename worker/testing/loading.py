"""Loading a declaration's ``"module:attr"`` the way a worker does, as a conformance check."""

from __future__ import annotations

import importlib
from typing import Any

from worker.testing.errors import ConformanceError


def load(plugin: str, target: str, check: str = "implementation") -> Any:
    """The object ``target`` (``"module:attr"``) names; ``ConformanceError`` (of ``check``, the
    declaration's field) when it does not load, naming the target and the import's own error."""
    module, sep, attr = target.partition(":")
    if not sep or not module or not attr:
        raise ConformanceError(plugin, check, f"{target!r} is not 'module:attr'")
    try:
        obj = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except Exception as exc:  # an import error of the plugin's own code, whatever it is
        raise ConformanceError(
            plugin, check, f"{target!r} does not load ({type(exc).__name__}: {exc})"
        ) from exc
    return obj
