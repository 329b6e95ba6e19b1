"""An experiment by cell: the table (one row per (algorithm, grid cell)) and the curves grouped
the same way (mean and spread over seeds).

The table reads only run rows: a finished run keeps its final evaluation on its row
(``server.stores.final_errors``), so 600 runs cost one light query, not 600 curve documents. Both
views are cached, serialized, until a run of the experiment changes status or gains results
(the signature, ``aggregate.signature``, is one aggregate query), because the dashboard polls them
while a grid runs.
"""

from __future__ import annotations

import json
import warnings
from collections import defaultdict
from typing import Any

import numpy as np
from sqlalchemy import select

from server.db.cache import CacheUse
from server.db.models import Run, RunResult
from server.db.session import Database
from server.stores.protocol_checks import stored_problem
from server.stores.run_status import RunStatus
from server.stores.runs import get_experiment
from server.views.aggregate import Signature, common_points, series_on, signature
from server.views.world_spaces import column_names, experiment_spaces
from worker import cells as tables
from worker.grid import cell_key
from worker.numerics.sample_std import sample_std

CACHE_LIMIT = 256


# The by-cell views' and the claims' serialized answers, by (view, experiment id), each with the
# signature it was computed at.
CELL_VIEWS: CacheUse[tuple[str, int], tuple[Signature, bytes]] = CacheUse(
    "by-cell answers", max_size=CACHE_LIMIT
)


def cached(db: Database, kind: str, experiment_id: int, build: Any) -> bytes:
    """``build()`` serialized, kept under ``(kind, experiment_id)`` until a run of the
    experiment changes status or gains results (the by-cell views and the claims use it)."""
    sig = signature(db, experiment_id)
    cache = db.cache_of(CELL_VIEWS)
    hit = cache.get((kind, experiment_id))
    if hit is not None and hit[0] == sig:
        return hit[1]
    data = json.dumps(build(), separators=(",", ":"), allow_nan=False).encode()
    cache.put((kind, experiment_id), (sig, data))
    return data


def finished_results(
    db: Database, experiment_id: int, *columns: Any, check: tuple[str, ...] = ()
) -> tuple[list[Any], list[dict[str, Any]]]:
    """``columns`` (of ``Run`` first, then ``RunResult``) of the experiment's succeeded runs, in
    run order; an unknown experiment raises as ``get_experiment`` does. Finished runs only: a
    running run's curves so far may be stored as results too.

    A run whose stored ``check`` parts (curves, analysis) fail the completion's checks
    (``stored_problem``) is left out, and listed in the second list (``run_id``, ``reason``)
    for the view to say so."""
    with db.transaction(write=False) as s:
        get_experiment(s, experiment_id)
        rows = list(
            s.execute(
                select(*columns, Run.id, Run.settings, RunResult.curves, RunResult.analysis)
                .join(RunResult, RunResult.run_id == Run.id)
                .where(Run.experiment_id == experiment_id, Run.status == "succeeded")
                .order_by(Run.id)
            ).all()
        )
    kept, skipped = [], []
    n = len(columns)
    for row in rows:
        run_id, settings, curves, analysis = row[n:]
        why = stored_problem(settings, curves=curves, analysis=analysis, check=check)
        if why is None:
            kept.append(tuple(row[:n]))
        else:
            skipped.append({"run_id": run_id, "reason": why})
    return kept, skipped


def table(db: Database, experiment_id: int) -> dict[str, Any]:
    with db.transaction(write=False) as s:
        exp = get_experiment(s, experiment_id)
        algorithms, grid = list(exp.algorithms), dict(exp.grid or {})
        rows = s.execute(
            select(
                Run.id,
                Run.algorithm,
                Run.cell,
                Run.seed,
                Run.status,
                Run.errors,
                Run.global_error,
            )
            .where(Run.experiment_id == experiment_id)
            .order_by(Run.id)
        ).all()
    finals = []
    for run_id, algorithm, cell, seed, status, errors, glob in rows:
        final = None
        if status == RunStatus.SUCCEEDED:
            final = {**(errors or {}), tables.GLOBAL: glob}
        finals.append(tables.RunFinal(run_id, algorithm, cell or {}, seed, status, final))
    names = [sp.name for sp in experiment_spaces(db, experiment_id)]
    out = tables.summarize(finals, algorithms, list(grid), names)
    out["experiment_id"] = experiment_id
    out["grid"] = grid
    return out


def table_json(db: Database, experiment_id: int) -> bytes:
    return cached(db, "cell_table", experiment_id, lambda: table(db, experiment_id))


def table_csv(db: Database, experiment_id: int) -> str:
    labels = column_names(experiment_spaces(db, experiment_id))
    return tables.to_csv(json.loads(table_json(db, experiment_id)), labels)


def _stats(matrix: np.ndarray) -> dict[str, list[float | None]]:
    """Mean, sample std (0 for one run), count, min and max over the runs (rows) at each point
    (column): what the dashboard's band choice (± std, ± standard error, min-max) needs."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns: sent as null
        mean = np.nanmean(matrix, axis=0)
        low = np.nanmin(matrix, axis=0)
        high = np.nanmax(matrix, axis=0)
    std = sample_std(matrix)
    count = np.sum(~np.isnan(matrix), axis=0)
    as_list = lambda a: [None if np.isnan(v) else round(float(v), 6) for v in a]  # noqa: E731
    return {
        "mean": as_list(mean),
        "std": as_list(std),
        "count": [int(n) for n in count],
        "min": as_list(low),
        "max": as_list(high),
    }


def curves(db: Database, experiment_id: int) -> dict[str, Any]:
    """Per (algorithm, cell): the iterations every finished run of it has, and mean, std, count,
    min and max of the global and per-space errors over its runs."""
    rows, skipped = finished_results(
        db, experiment_id, Run.id, Run.algorithm, Run.cell, RunResult.curves, check=("curves",)
    )
    names = [sp.name for sp in experiment_spaces(db, experiment_id)]
    groups: dict[str, list[tuple[int, str, dict[str, Any], dict[str, Any]]]] = defaultdict(list)
    for run_id, algorithm, cell, c in rows:
        groups[tables.row_key(algorithm, cell or {})].append((run_id, algorithm, cell or {}, c))
    out = {}
    for key, members in groups.items():
        docs = [m[3] for m in members]
        points = common_points(docs)
        out[key] = {
            "algorithm": members[0][1],
            "cell": members[0][2],
            "cell_key": cell_key(members[0][2]),
            "runs": len(members),
            "run_ids": [m[0] for m in members],
            "iterations": points,
            "global": _stats(np.array([series_on(d, None, points) for d in docs])),
            "spaces": {n: _stats(np.array([series_on(d, n, points) for d in docs])) for n in names},
        }
    return {"experiment_id": experiment_id, "groups": out, "skipped": skipped}


def curves_json(db: Database, experiment_id: int) -> bytes:
    return cached(db, "cell_curves", experiment_id, lambda: curves(db, experiment_id))


def _size_histograms(analyses: list[dict[str, Any]]) -> dict[str, dict[str, list[Any]]]:
    """Policy sizes per space summed over runs' analyses, as fractions of the goals (the same
    reading as ``server.views.aggregate``'s per algorithm, here for one (algorithm, cell))."""
    per_space: dict[str, dict[int, int]] = defaultdict(lambda: defaultdict(int))
    for a in analyses:
        for name, h in (a or {}).get("spaces", {}).items():
            for size, count in zip(h.get("sizes", []), h.get("counts", []), strict=False):
                per_space[name][int(size)] += int(count)
    out: dict[str, dict[str, list[Any]]] = {}
    for name, counts in sorted(per_space.items()):
        sizes = list(range(1, max(counts) + 1)) if counts else []
        summed = [counts.get(k, 0) for k in sizes]
        total = sum(summed) or 1
        out[name] = {"sizes": sizes, "counts": summed, "fraction": [c / total for c in summed]}
    return out


def histograms(db: Database, experiment_id: int) -> dict[str, Any]:
    """Per (algorithm, cell): the policy-size histograms of its finished runs, so a grid's
    settings are never pooled under one algorithm's bars."""
    rows, skipped = finished_results(
        db, experiment_id, Run.algorithm, Run.cell, RunResult.analysis, check=("analysis",)
    )
    groups: dict[str, list[tuple[str, dict[str, Any], dict[str, Any]]]] = defaultdict(list)
    for algorithm, cell, analysis in rows:
        groups[tables.row_key(algorithm, cell or {})].append((algorithm, cell or {}, analysis))
    out = {
        key: {
            "algorithm": members[0][0],
            "cell": members[0][1],
            "runs": len(members),
            "spaces": _size_histograms([m[2] for m in members]),
        }
        for key, members in groups.items()
    }
    return {"experiment_id": experiment_id, "groups": out, "skipped": skipped}


def histograms_json(db: Database, experiment_id: int) -> bytes:
    return cached(db, "cell_histograms", experiment_id, lambda: histograms(db, experiment_id))
