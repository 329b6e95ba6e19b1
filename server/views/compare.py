"""Comparison of runs, experiments and their grid cells side by side: one line per run and per
(experiment, algorithm, cell), never pooling a grid's cells under one algorithm (the experiment
page never does); every space's curve; a table of the lines' final errors with each line's
difference from a reference line and Welch's p; and the items' settings with the differing paths
marked.

The final error of a run is its last evaluation (the run row's ``errors`` and ``global_error``,
as in the table by cell); a line's is the mean and sample std over its finished runs. Welch's
test is the claims' (``worker.evaluation.claims.welch_many``): two-sided, no correction for the
number of comparisons, no test below two runs a side.
"""

from __future__ import annotations

import json
from typing import Any

from sqlalchemy import select

from server.db.models import Experiment, Run, RunResult
from server.db.session import Database
from server.errors import InvalidInput, NotFound
from server.views import cells
from worker import cells as tables
from worker.evaluation.claims import welch_many

MAX_RUNS = 20
MAX_EXPERIMENTS = 10
GLOBAL = tables.GLOBAL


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


def runs(db: Database, ids: list[int]) -> list[dict[str, Any]]:
    """The runs, each with its settings and its own curves (None before it evaluates)."""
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
    return items


def experiments(db: Database, ids: list[int]) -> list[dict[str, Any]]:
    """The experiments, each with its shared settings (algorithms, seeds and grid included)."""
    items: list[dict[str, Any]] = []
    with db.transaction(write=False) as s:
        found = {e.id: e for e in s.scalars(select(Experiment).where(Experiment.id.in_(ids)))}
    for i in ids:
        e = found.get(i)
        if e is None:
            raise NotFound(f"experiment {i} not found")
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
                "grid": shared["grid"],
                "settings": shared,
            }
        )
    return items


def _value_text(v: Any) -> str:
    return v if isinstance(v, str) else json.dumps(v)


def cell_text(cell: dict[str, Any]) -> str:
    """A grid cell in a few words, as the dashboard writes it: ``gamma=1.2, max_random_size=3``."""
    return ", ".join(f"{k.split('.')[-1]}={_value_text(v)}" for k, v in cell.items())


def _run_line(run: dict[str, Any]) -> dict[str, Any] | None:
    c = run["curves"]
    if not c or not c.get("iterations"):
        return None
    return {
        "key": f"run {run['id']}",
        "kind": "run",
        "label": run["label"],
        "experiment_id": run["experiment_id"],
        "algorithm": run["algorithm"],
        "cell": run["cell"],
        "run_ids": [run["id"]],
        "runs": 1,
        "iterations": c["iterations"],
        "global": {"mean": c.get("global", [])},
        "spaces": {name: {"mean": v} for name, v in (c.get("spaces") or {}).items()},
    }


def _cell_lines(db: Database, exp: dict[str, Any]) -> list[dict[str, Any]]:
    """One line per (algorithm, cell) of the experiment with finished runs, in the table by
    cell's order (algorithm, then cell), from its cached curves by cell."""
    grouped = json.loads(cells.curves_json(db, exp["id"]))["groups"]
    order = [r["key"] for r in json.loads(cells.table_json(db, exp["id"]))["rows"]]
    lines = []
    for row_key in [k for k in order if k in grouped]:
        g = grouped[row_key]
        where = f" · {cell_text(g['cell'])}" if g["cell"] else ""
        lines.append(
            {
                "key": f"experiment {exp['id']} {row_key}",
                "kind": "cell",
                "label": f"{exp['label']} · {g['algorithm']}{where}",
                "experiment_id": exp["id"],
                "algorithm": g["algorithm"],
                "cell": g["cell"],
                "run_ids": g["run_ids"],
                "runs": g["runs"],
                "iterations": g["iterations"],
                "global": g["global"],
                "spaces": g["spaces"],
            }
        )
    return lines


def _finals(db: Database, run_ids: list[int]) -> dict[int, dict[str, float]]:
    """Each finished run's final error per space and global (the run row's last evaluation)."""
    with db.transaction(write=False) as s:
        rows = s.execute(
            select(Run.id, Run.errors, Run.global_error).where(
                Run.id.in_(run_ids), Run.status == "succeeded"
            )
        ).all()
    out: dict[int, dict[str, float]] = {}
    for run_id, errors, glob in rows:
        values = {k: float(v) for k, v in (errors or {}).items() if v is not None}
        if glob is not None:
            values[GLOBAL] = float(glob)
        out[run_id] = values
    return out


def _final_table(
    lines: list[dict[str, Any]], columns: list[str], finals: dict[int, dict[str, float]]
) -> None:
    """Each line's ``final``: mean, std and count of its finished runs' final errors per
    column, and the samples themselves (``values``, in run order) for the tests."""
    for line in lines:
        line["final"] = {}
        for c in columns:
            values = [finals[i][c] for i in line["run_ids"] if c in finals.get(i, {})]
            line["final"][c] = {**tables.mean_std(values), "values": values}


def differences(
    lines: list[dict[str, Any]], columns: list[str], reference: str
) -> dict[str, dict[str, dict[str, Any]]]:
    """Each other line against the reference, per column: the difference of final means (the
    line's minus the reference's; negative: the line's error is lower) and Welch's test of
    the line's runs against the reference's (``verdict`` "beats": lower with p < 0.05)."""
    ref = next(ln for ln in lines if ln["key"] == reference)
    pairs, where = [], []
    for ln in lines:
        if ln["key"] == reference:
            continue
        for c in columns:
            pairs.append((ln["final"][c]["values"], ref["final"][c]["values"]))
            where.append((ln["key"], c))
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for (key, c), test in zip(where, welch_many(pairs), strict=True):
        a, b = test["mean_a"], test["mean_b"]
        out.setdefault(key, {})[c] = {
            "difference": None if a is None or b is None else a - b,
            "p": test["p"],
            "verdict": test["verdict"],
            "test": test["test"],
        }
    return out


def compare(
    db: Database, run_ids: list[int], experiment_ids: list[int], reference: str | None
) -> dict[str, Any]:
    """The runs and experiments compared: their lines, final errors, differences from the
    ``reference`` line (default the first) and settings side by side (runs first)."""
    run_items = runs(db, run_ids) if run_ids else []
    exp_items = experiments(db, experiment_ids) if experiment_ids else []
    lines = [ln for r in run_items if (ln := _run_line(r)) is not None]
    for e in exp_items:
        lines.extend(_cell_lines(db, e))
    names: dict[str, None] = {}
    for ln in lines:
        names.update(dict.fromkeys(ln["spaces"]))
    columns = [*names, GLOBAL]
    _final_table(lines, columns, _finals(db, [i for ln in lines for i in ln["run_ids"]]))
    keys = [ln["key"] for ln in lines]
    if reference is not None and reference not in keys:
        raise InvalidInput(f"reference: {reference!r} is none of the compared lines")
    ref = reference if reference is not None else (keys[0] if keys else None)
    items = [*run_items, *exp_items]
    return {
        "runs": run_items,
        "experiments": exp_items,
        "settings": side_by_side([x["settings"] for x in items]),
        "columns": columns,
        "lines": lines,
        "reference": ref,
        "differences": {} if ref is None else differences(lines, columns, ref),
    }
