"""A ``GroupedIndex``'s state: its points, groups and the schedule its levels were built on.

Why the schedule and not the trees: which of equal entries a query returns depends on the
levels (their bounds decide which points are in which tree, and in the tail), so a restored
index must have exactly the original's levels. A level's trees are a deterministic function of
its points and bounds (``_Forest.add_level``, built as ``cKDTree`` builds them), so the bounds
``[start, stop)`` of the big and mid levels are enough to build them again, node for node, at a
few milliseconds per level: the arrays themselves would add ~12 bytes a point to every
checkpoint. The rest is the rebuild schedule (``n_indexed``, ``sync_at``) and the rebuild count.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from worker.learners.nn.index import GroupedIndex, _Forest


def index_state(index: GroupedIndex) -> dict[str, Any]:
    """Plain arrays and numbers (``worker.learners.learner_state``'s vocabulary)."""
    forest = index._forest
    out: dict[str, Any] = {
        "levels": np.ascontiguousarray(forest.levels[:, :2], dtype=np.int64),
        "n_indexed": int(index._n_indexed),
        "sync_at": int(index._sync_at),
        "rebuilds": int(index.rebuilds),
    }
    if index._owns_points:
        out["points"] = index._points.state()
    if index.grouped:
        out["groups"] = index._groups.state()
    return out


def restore_index(index: GroupedIndex, state: dict[str, Any]) -> None:
    """Make a fresh ``index`` (same constructor arguments) the one ``state`` was taken of.

    An index sharing another's points is restored after that one (its levels read them)."""
    if index._owns_points:
        index._points.restore(state["points"])
    if index.grouped:
        index._groups.restore(state["groups"])
    n = len(index._points)
    levels = np.asarray(state["levels"], dtype=np.int64).reshape(-1, 2)
    forest = _Forest(index.dim)
    groups = index._groups.view
    previous = 0
    for start, stop in levels.tolist():
        if start != previous or not start < stop <= n:
            raise ValueError(f"index state: level [{start}, {stop}) after {previous} of {n}")
        forest.add_level(
            index.points, index.scale, groups, start, stop, index.grouped, index.brute_group
        )
        previous = stop
    n_indexed = int(state["n_indexed"])
    if n_indexed != previous:
        raise ValueError(f"index state: {n_indexed} indexed, levels end at {previous}")
    index._forest = forest
    index.rebind()
    index._n_indexed = n_indexed
    index._sync_at = int(state["sync_at"])
    index.rebuilds = int(state["rebuilds"])
