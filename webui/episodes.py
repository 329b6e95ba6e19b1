"""What the dashboard computes from a run's stored episode log (pure functions, no HTTP).

- ``choices``: the share of goals per space and of each strategy per window of iterations.
- ``scatter``: the outcomes reached in one space, two components at a time, thinned on a grid.
- ``best_entry``: the stored entry of least ``dn * gamma ** size`` for a goal (the learner's
  choice of what to execute), every record's first ``k`` primitives being an entry, with its
  policy and the outcome records stored for its primitives.

The log is read through ``server.stores.episodes`` and kept in a small cache keyed by the run and
its record count, so the pages of a finished run do not parse its log once per chart.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from server.db.cache import CacheUse
from server.db.session import Database
from server.stores import episodes as store
from worker.plugins.spaces import OutcomeSpace
from worker.protocol import STRATEGIES, EpisodeBatch

CACHE_RUNS = 4

# Parsed episode logs by run id, each with the record count it was read at (a log only grows:
# another count is another log). The cache is the app's Database's, never module-global.
LOGS: CacheUse[int, tuple[int, EpisodeBatch]] = CacheUse("episode logs", max_size=CACHE_RUNS)


def load_log(db: Database, run_id: int, records: int) -> EpisodeBatch:
    """The run's episode log, cached while its record count stays the same."""
    cache = db.cache_of(LOGS)
    hit = cache.get(run_id)
    if hit is not None and hit[0] == records:
        return hit[1]
    batch = store.load_log(db, run_id)
    cache.put(run_id, (records, batch))
    return batch


def choices(batch: EpisodeBatch, space_names: list[str], window: int) -> dict[str, Any]:
    """Per window of ``window`` iterations: the share of records aiming at each space (``none``:
    no goal, a random policy) and the share of each strategy."""
    if window < 1:
        raise ValueError("window must be at least 1")
    m = len(batch)
    if m == 0:
        return {"window": window, "starts": [], "counts": [], "spaces": {}, "strategies": {}}
    first = int(batch.iteration.min())
    bins = (batch.iteration - first) // window
    n_bins = int(bins.max()) + 1
    counts = np.bincount(bins, minlength=n_bins).astype(float)
    denom = np.where(counts > 0, counts, 1.0)

    def share(mask: np.ndarray) -> list[float]:
        return (np.bincount(bins[mask], minlength=n_bins) / denom).round(4).tolist()

    spaces = {name: share(batch.goal_space == i) for i, name in enumerate(space_names)}
    spaces["none"] = share(batch.goal_space < 0)
    strategies = {name: share(batch.strategy == i) for i, name in enumerate(STRATEGIES)}
    return {
        "window": window,
        "starts": (first + np.arange(n_bins) * window).tolist(),
        "counts": counts.astype(int).tolist(),
        "spaces": spaces,
        "strategies": strategies,
    }


@dataclass(frozen=True)
class SpaceRows:
    """The rows of a log's primitives that reached a space: every one is an entry."""

    rows: np.ndarray  # indices into batch.outcomes / batch.policies
    record: np.ndarray  # the record each row belongs to
    size: np.ndarray  # the entry's size: primitives 0..k of its record
    values: np.ndarray  # (len(rows), space.dim) the outcome of the entry


def space_rows(batch: EpisodeBatch, space: OutcomeSpace) -> SpaceRows:
    values = batch.outcomes[:, space.slice]
    rows = np.flatnonzero(~np.isnan(values).any(axis=1))
    sizes = batch.sizes.astype(np.int64)
    record = np.repeat(np.arange(len(batch)), sizes)[rows]
    offsets = batch.offsets
    return SpaceRows(rows, record, rows - offsets[record] + 1, values[rows])


def scatter(
    batch: EpisodeBatch, space: OutcomeSpace, x: int, y: int, max_points: int, grid: int = 256
) -> dict[str, Any]:
    """Outcomes in ``space`` on components ``x`` and ``y``: one point per cell of a
    ``grid x grid`` raster over the space's bounds (what a chart can show), then at most
    ``max_points`` of those, evenly spaced in time. Each point keeps its iteration."""
    for name, c in (("x", x), ("y", y)):
        if not 0 <= c < space.dim:
            raise ValueError(f"{name}: component {c} not in 0..{space.dim - 1} for {space.name}")
    sr = space_rows(batch, space)
    pts = sr.values[:, [x, y]]
    total = len(pts)
    lo, hi = space.lo_array[[x, y]], space.hi_array[[x, y]]
    keep = np.arange(total)
    if total:
        cell = np.clip(((pts - lo) / (hi - lo) * grid).astype(np.int64), 0, grid - 1)
        _, first = np.unique(cell[:, 0] * grid + cell[:, 1], return_index=True)
        keep = np.sort(first)
        if len(keep) > max_points:
            keep = keep[np.linspace(0, len(keep) - 1, max_points).round().astype(np.int64)]
    its = batch.iteration[sr.record[keep]]
    return {
        "space": space.to_dict(),
        "x": x,
        "y": y,
        "total": total,
        "shown": len(keep),
        "points": {
            "x": pts[keep, 0].round(5).tolist(),
            "y": pts[keep, 1].round(5).tolist(),
            "iteration": its.tolist(),
        },
    }


def best_entry(
    batch: EpisodeBatch, space: OutcomeSpace, goal: list[float | None], gamma: float
) -> dict[str, Any] | None:
    """The entry of least ``dn * gamma ** size`` for ``goal``; ``None`` components of the goal
    are left out of the distance (``d`` counts the given ones). ``None`` if nothing reached it."""
    given = np.array([g is not None for g in goal])
    if len(goal) != space.dim or not given.any():
        raise ValueError(f"goal: {space.dim} components for {space.name}, at least one given")
    sr = space_rows(batch, space)
    if len(sr.rows) == 0:
        return None
    target = np.array([0.0 if g is None else float(g) for g in goal])[given]
    width = (space.hi_array - space.lo_array)[given]
    diff = (sr.values[:, given] - target) / width
    dn = np.linalg.norm(diff, axis=1) / np.sqrt(given.sum())
    perf = dn * float(gamma) ** sr.size
    i = int(np.argmin(perf))
    row, rec = int(sr.rows[i]), int(sr.record[i])
    start = int(batch.offsets[rec])
    return {
        "iteration": int(batch.iteration[rec]),
        "strategy": STRATEGIES[int(batch.strategy[rec])],
        "size": int(sr.size[i]),
        "dn": float(dn[i]),
        "perf": float(perf[i]),
        "outcome": sr.values[i].tolist(),
        "policy": batch.policies[start : row + 1],
        "outcomes": batch.outcomes[start : row + 1],
    }
