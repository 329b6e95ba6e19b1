"""A finished run's final evaluation, kept on the run row so the run list can sort and show it
without reading results (the heartbeats' last report may predate the final evaluation)."""

from __future__ import annotations

import math
from typing import Any


def _finite(v: Any) -> float | None:
    return float(v) if isinstance(v, int | float) and math.isfinite(v) else None


def final_values(curves: dict[str, Any]) -> dict[str, Any]:
    """``errors`` (per space) and ``global_error`` at the curves' last point; {} if none."""
    glob = curves.get("global") or []
    if not glob:
        return {}
    spaces = {
        name: v
        for name, series in (curves.get("spaces") or {}).items()
        if series and (v := _finite(series[-1])) is not None
    }
    return {"errors": spaces or None, "global_error": _finite(glob[-1])}
