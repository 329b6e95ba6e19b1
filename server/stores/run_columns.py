"""The run list's chosen columns: the settings a page shows beside each run (``?columns=``).

A list of a hundred runs with every setting would be mostly settings nobody looks at; the page
asks for the few it shows, by dotted path, and each run answers with its values of those. The
values are the run's stored settings (the whole ``RunSettings`` dump), read without a query of
their own.
"""

from __future__ import annotations

from typing import Any

from server.errors import InvalidInput
from worker import grid as grids

MAX_COLUMNS = 40
"""Settings one list may show (more than a table can hold on any screen)."""


def column_paths(text: str | None) -> list[str]:
    """The comma-separated setting paths of ``?columns=``, each checked to name a setting (an
    unknown one answers 422 naming it), in order, without repeats."""
    paths: list[str] = []
    for part in (text or "").split(","):
        path = part.strip()
        if not path or path in paths:
            continue
        try:
            grids.check_path(path)
        except grids.GridError:
            raise InvalidInput(
                f"columns: {path!r} is not a setting (paths look like learner.gamma, "
                "world.grab_radius or iterations)"
            ) from None
        paths.append(path)
    if len(paths) > MAX_COLUMNS:
        raise InvalidInput(f"columns: at most {MAX_COLUMNS} settings, not {len(paths)}")
    return paths


def setting_value(settings: dict[str, Any] | None, path: str) -> Any:
    """The value at a dotted path of a run's stored settings; None where it has none (a
    learner setting of a learner the run is not)."""
    node: Any = settings or {}
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node
