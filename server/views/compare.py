"""Comparison of a few runs or experiments: their curves, and their settings side by side with
the paths whose values differ marked."""

from __future__ import annotations

from typing import Any

from sqlalchemy import select

from server.db.models import Experiment, Run, RunResult
from server.db.session import Database
from server.errors import NotFound
from server.views import aggregate

MAX_RUNS = 20
MAX_EXPERIMENTS = 10


def flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    """``{"learner": {"gamma": 1.2}}`` -> ``{"learner.gamma": 1.2}`` (lists kept as values)."""
    if not isinstance(obj, dict):
        return {prefix: obj}
    out: dict[str, Any] = {}
    for k, v in obj.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict) and v:
            out.update(flatten(v, key))
        else:
            out[key] = v
    return out


def side_by_side(settings: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per path (in first-seen order): each item's value (null where it has none) and
    whether they differ."""
    flat = [flatten(s) for s in settings]
    paths: dict[str, None] = {}
    for f in flat:
        paths.update(dict.fromkeys(f))
    rows = []
    for p in paths:
        values = [f.get(p) for f in flat]
        rows.append({"path": p, "values": values, "differs": any(v != values[0] for v in values)})
    return rows


def runs(db: Database, ids: list[int]) -> dict[str, Any]:
    with db.transaction(write=False) as s:
        found = {r.id: r for r in s.scalars(select(Run).where(Run.id.in_(ids)))}
        missing = [i for i in ids if i not in found]
        if missing:
            raise NotFound(f"run {missing[0]} not found")
        results = {
            r.run_id: r.curves
            for r in s.scalars(select(RunResult).where(RunResult.run_id.in_(ids)))
        }
        # A run outside any experiment (experiment_id None) finds no name.
        names: dict[int | None, str] = dict(
            s.execute(
                select(Experiment.id, Experiment.name).where(
                    Experiment.id.in_({r.experiment_id for r in found.values() if r.experiment_id})
                )
            ).all()
        )
        items: list[dict[str, Any]] = []
        for i in ids:
            r = found[i]
            cell = ", ".join(f"{k}={v}" for k, v in (r.cell or {}).items())
            label = r.name or f"#{r.id} {r.algorithm} seed {r.seed}" + (
                f" ({cell})" if cell else ""
            )
            items.append(
                {
                    "id": r.id,
                    "label": label,
                    "name": r.name,
                    "algorithm": r.algorithm,
                    "seed": r.seed,
                    "status": r.status,
                    "experiment_id": r.experiment_id,
                    "experiment_name": names.get(r.experiment_id),
                    "cell": r.cell or {},
                    "tags": r.tags or [],
                    "settings": r.settings,
                    "curves": results.get(i),
                }
            )
    return {"runs": items, "settings": side_by_side([x["settings"] for x in items])}


def experiments(db: Database, ids: list[int]) -> dict[str, Any]:
    items: list[dict[str, Any]] = []
    with db.transaction(write=False) as s:
        found = {e.id: e for e in s.scalars(select(Experiment).where(Experiment.id.in_(ids)))}
    for i in ids:
        e = found.get(i)
        if e is None:
            raise NotFound(f"experiment {i} not found")
        curves = aggregate.experiment_curves(db, i).model_dump(by_alias=True)
        shared = {
            "algorithms": list(e.algorithms),
            "seeds": len(e.seeds),
            "grid": {k: list(v) for k, v in (e.grid or {}).items()},
            **e.settings,
        }
        items.append(
            {
                "id": e.id,
                "label": f"#{e.id} {e.name}",
                "name": e.name,
                "tags": e.tags or [],
                "settings": shared,
                "curves": curves,
            }
        )
    return {"experiments": items, "settings": side_by_side([x["settings"] for x in items])}
