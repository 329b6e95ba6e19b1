"""Loading a declaration's ``"module:attr"`` the way a worker does, as a conformance check."""

from __future__ import annotations

from typing import Any

from worker.plugins.registry import TargetError, resolve
from worker.testing.errors import ConformanceError


def load(plugin: str, target: str, check: str = "implementation") -> Any:
    """The object ``target`` (``"module:attr"``) names; ``ConformanceError`` (of ``check``, the
    declaration's field) when it does not load, naming the target and the import's own error."""
    try:
        return resolve(target)
    except TargetError as exc:
        raise ConformanceError(plugin, check, str(exc)) from None
    except Exception as exc:  # an import error of the plugin's own code, whatever it is
        raise ConformanceError(
            plugin, check, f"{target!r} does not load ({type(exc).__name__}: {exc})"
        ) from exc
