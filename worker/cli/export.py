"""``impb export EXPERIMENT --server URL --out DIR``: an experiment of the server as files.

What a researcher keeps beside a paper, in the result-directory format of ``impb run``
(worker/experiment/results.py), one directory per finished run, plus the tables by cell:

- ``runs/<algorithm>[-<cell>]-seed<seed>/``: ``settings.json``, ``status.json``, ``curves.json``,
  ``curves.csv``, ``analysis.json`` and ``shares.json`` (the run's share of iterations by
  executed strategy and of goals per space, read from its episode log, which is not kept:
  it is the server's to serve, and large);
- ``cells.csv``: the experiment's table by cell (``GET /api/experiments/{id}/cells.csv``);
- ``cells/<algorithm>[-<cell>].csv``: one file per (algorithm, cell), its curves' mean and std
  over seeds (``iteration, global_mean, global_std, Omega0_mean, ...``);
- ``experiment.json``: the experiment's record (algorithms, seeds, settings, grid, and the
  plugins it started with at their versions); each run's ``status.json`` names its world and
  learner with their versions (``plugins``).

The episode log comes through the NPZ export (``GET /api/runs/{id}/episodes?format=npz``), one
run at a time, so the memory used is one run's log.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from worker.cli.arguments import positive_int
from worker.errors import CliError
from worker.experiment.results import write_curves_csv
from worker.protocol import STRATEGIES
from worker.settings import RunSettings, algorithms, run_shape


def cell_slug(cell: dict[str, Any]) -> str:
    """A file-name-safe, readable name of a cell: ``progress=memory,local_noise=0.01``."""
    parts = [f"{k.split('.')[-1]}={_value(v)}" for k, v in sorted(cell.items())]
    return re.sub(r"[^A-Za-z0-9=.,_+-]", "_", ",".join(parts))


def _value(v: Any) -> str:
    if isinstance(v, list | tuple):
        return "+".join(_value(x) for x in v)
    return f"{v:g}" if isinstance(v, float) else str(v)


def run_name(algorithm: str, cell: dict[str, Any], seed: int | None = None) -> str:
    name = algorithm if not cell else f"{algorithm}-{cell_slug(cell)}"
    return name if seed is None else f"{name}-seed{seed}"


def space_names(settings: Any) -> list[str]:
    """The names of the spaces of a run's world, from its stored settings."""
    return [s.name for s in run_shape(RunSettings.model_validate(settings)).spaces]


def shares(log: dict[str, np.ndarray], names: list[str] | None = None) -> dict[str, Any]:
    """Shares of a run's iterations by executed strategy, and of its goals by space (``names``:
    its world's spaces; None: the default world's)."""
    if names is None:
        names = space_names({"algorithm": next(iter(algorithms()))})
    n = len(log["iteration"])
    strategy = log["strategy"].astype(np.int64)
    by_strategy = {
        name: float(np.count_nonzero(strategy == k)) / n if n else 0.0
        for k, name in enumerate(STRATEGIES)
    }
    goal_space = log["goal_space"].astype(np.int64)
    goals = int(np.count_nonzero(goal_space >= 0))
    by_space = {
        name: float(np.count_nonzero(goal_space == k)) / goals if goals else 0.0
        for k, name in enumerate(names)
    }
    return {"iterations": n, "strategy": by_strategy, "goals": goals, "goal_space": by_space}


def export(lab: Any, experiment_id: int, out: Path) -> dict[str, int]:
    exp = lab.experiment(experiment_id)
    info = exp.info()
    out.mkdir(parents=True, exist_ok=True)
    (out / "experiment.json").write_text(json.dumps(info, indent=1, default=str))
    (out / "cells.csv").write_text(
        lab._request("GET", f"/api/experiments/{experiment_id}/cells.csv").text
    )
    _write_cell_curves(lab._get(f"/api/experiments/{experiment_id}/cell-curves"), out / "cells")
    runs = lab._pages("/api/runs", {"experiment_id": experiment_id})
    written = skipped = 0
    for r in runs:
        if r["status"] != "succeeded":
            skipped += 1
            continue
        _export_run(lab, r, out / "runs")
        written += 1
    return {"runs": written, "skipped": skipped}


def _export_run(lab: Any, row: dict[str, Any], runs_dir: Path) -> None:
    detail = lab.run(row["id"])
    directory = runs_dir / run_name(row["algorithm"], row.get("cell") or {}, row["seed"])
    directory.mkdir(parents=True, exist_ok=True)
    curves = lab._get(f"/api/runs/{row['id']}/curves")
    analysis = lab._get(f"/api/runs/{row['id']}/analysis")
    npz = lab._request("GET", f"/api/runs/{row['id']}/episodes", params={"format": "npz"})
    with np.load(io.BytesIO(npz.content), allow_pickle=False) as z:
        log = {k: z[k] for k in ("iteration", "strategy", "goal_space")}
    files = {
        "settings.json": detail["settings"],
        "curves.json": curves,
        "analysis.json": analysis,
        "shares.json": shares(log, space_names(detail["settings"])),
        "status.json": {
            "complete": True,
            "iterations_done": detail["iterations"],
            "seconds": detail.get("seconds"),
            "version": detail.get("package_version"),
            "server_run_id": detail["id"],
            "plugins": detail.get("plugins"),
        },
    }
    for name, data in files.items():
        (directory / name).write_text(json.dumps(data, indent=1))
    write_curves_csv(directory / "curves.csv", curves)


def _write_cell_curves(payload: dict[str, Any], directory: Path) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    for group in payload["groups"].values():
        name = run_name(group["algorithm"], group.get("cell") or {})
        series = {"global": group["global"], **group["spaces"]}
        with (directory / f"{name}.csv").open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["iteration", *(f"{s}_{m}" for s in series for m in ("mean", "std"))])
            for k, it in enumerate(group["iterations"]):
                w.writerow([it, *(series[s][m][k] for s in series for m in ("mean", "std"))])


def _main(args: argparse.Namespace) -> int:
    from worker.cli.lab_connection import open_lab
    from worker.remote.lab import LabError

    try:
        with open_lab(args) as lab:
            counts = export(lab, args.experiment, Path(args.out))
    except LabError as exc:
        raise CliError(str(exc)) from exc
    print(f"exported {counts['runs']} finished runs to {args.out}; {counts['skipped']} unfinished")
    return 0


def register(sub: Any) -> None:
    p = sub.add_parser("export", help="an experiment of a server as result directories and tables")
    p.add_argument("experiment", type=positive_int, help="the experiment's id")
    p.add_argument("--server", default=None, help="server URL (default $IMPB_SERVER)")
    p.add_argument("--token", default=None, help="API token (default $IMPB_TOKEN)")
    p.add_argument("--out", required=True, help="directory to write")
    p.set_defaults(func=_main)
