"""An experiment's table by cell: one row per (algorithm, grid cell) with its runs' final errors.

Shared by the server (``/api/experiments/{id}/cells``) and ``impb sweep --out`` (no server), so
both summarise a grid the same way: the mean and the sample standard deviation (``ddof=1``, 0
for one run, as everywhere in the project) over the cell's finished runs of the error at each
run's last evaluation, per space and global; for every column the row of least mean is marked
best. Lower is better for every column.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from worker.grid import cell_key
from worker.numerics.sample_std import sample_std

GLOBAL = "global"


@dataclass(frozen=True)
class RunFinal:
    """What the table needs of one run: ``final`` is None unless it finished."""

    run_id: int
    algorithm: str
    cell: Mapping[str, Any]
    seed: int
    status: str
    final: Mapping[str, float | None] | None  # space name (and "global") -> final error


def mean_std(values: Sequence[float]) -> dict[str, float | int | None]:
    """Mean and sample std (``ddof=1``; 0 for one value) and the count; None when empty."""
    if not values:
        return {"mean": None, "std": None, "n": 0}
    a = np.asarray(values, dtype=float)
    std = float(sample_std(a))
    return {"mean": float(a.mean()), "std": std, "n": len(a)}


def row_key(algorithm: str, cell: Mapping[str, Any]) -> str:
    return f"{algorithm} {cell_key(cell)}"


def summarize(
    runs: Iterable[RunFinal],
    algorithms: Sequence[str],
    factors: Sequence[str],
    spaces: Sequence[str],
) -> dict[str, Any]:
    """Rows in the experiment's order (algorithm, then cell in first-seen order)."""
    groups: dict[str, dict[str, Any]] = {}
    order = {a: i for i, a in enumerate(algorithms)}
    for r in runs:
        key = row_key(r.algorithm, r.cell)
        g = groups.get(key)
        if g is None:
            g = groups[key] = {
                "key": key,
                "algorithm": r.algorithm,
                "cell": dict(r.cell),
                "runs": 0,
                "done": 0,
                "status_counts": {},
                "run_ids": [],
                "seeds": [],
                "_finals": {c: [] for c in [*spaces, GLOBAL]},
            }
        g["runs"] += 1
        g["status_counts"][r.status] = g["status_counts"].get(r.status, 0) + 1
        g["run_ids"].append(r.run_id)
        g["seeds"].append(r.seed)
        if r.final is not None:
            g["done"] += 1
            for c in [*spaces, GLOBAL]:
                v = r.final.get(c)
                if v is not None:
                    g["_finals"][c].append(float(v))
    rows = sorted(groups.values(), key=lambda g: order.get(g["algorithm"], len(order)))
    columns = [*spaces, GLOBAL]
    best: dict[str, list[str]] = {}
    for g in rows:
        finals = g.pop("_finals")
        g["final"] = {c: mean_std(finals[c]) for c in columns}
    for c in columns:
        means = [
            (g["final"][c]["mean"], g["key"]) for g in rows if g["final"][c]["mean"] is not None
        ]
        if means:
            low = min(m for m, _ in means)
            best[c] = [k for m, k in means if m == low]
    return {"factors": list(factors), "columns": columns, "rows": rows, "best": best}


STATS = ("mean", "std")


def to_csv(table: Mapping[str, Any], labels: Mapping[str, str] | None = None) -> str:
    """The table as CSV: algorithm, the factors, runs, done, then ``<column>_mean`` and
    ``<column>_std`` per column. ``labels`` (the server's download) names a space for its reader
    and keeps its code for a program (``arm tip (Omega0)_mean``); ``global_mean`` and the files
    ``impb sweep`` writes (``Omega0_mean``) keep the names programs already read."""
    named = labels or {}
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    factors, columns = table["factors"], table["columns"]
    w.writerow(
        [
            "algorithm",
            *factors,
            "runs",
            "done",
            *[f"{named.get(c, c)}_{s}" for c in columns for s in STATS],
        ]
    )
    for g in table["rows"]:
        cell = [json.dumps(g["cell"][f]) if f in g["cell"] else "(not read)" for f in factors]
        stats = []
        for c in columns:
            ms = g["final"][c]
            stats += [
                "" if ms["mean"] is None else ms["mean"],
                "" if ms["std"] is None else ms["std"],
            ]
        w.writerow([g["algorithm"], *cell, g["runs"], g["done"], *stats])
    return buf.getvalue()
