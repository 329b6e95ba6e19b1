"""``impb sweep FILE.json``: an experiment over a grid, queued on a server or run here.

FILE.json is the body of ``POST /api/experiments``: ``name``, ``algorithms``, ``seeds`` (a list,
or a count), ``settings`` (shared), ``grid`` (setting path -> values), optional ``design``
(``grid``, every combination of the values, the default; ``one-at-a-time``, the first values
and each other value varied alone from them), ``description``, ``tags``, ``notes``. With
``--server URL`` (or ``$IMPB_SERVER``) it is queued there (``--follow`` then prints progress
until it ends; ``--extend ID`` adds the file's seeds, values and algorithms to experiment ID
instead, in that experiment's design, queuing only its missing runs); with ``--out DIR`` it
runs on this machine in parallel processes, like ``impb reproduce``, and writes the table by
cell (``cells.csv``, ``cells.json``). A local sweep run again into the same DIR runs only what
is missing, so a grid file with more seeds or values extends it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path
from typing import TYPE_CHECKING, Any

from worker.cli.arguments import plain_text, positive_int
from worker.errors import CliError
from worker.settings import algorithms

if TYPE_CHECKING:
    from worker.grid import PlannedRun

KEYS = {
    "name",
    "description",
    "algorithms",
    "seeds",
    "settings",
    "grid",
    "design",
    "tags",
    "notes",
}
KEYS_SERVER_ONLY = {"max_attempts"}


def read_sweep(path: str, defaults: bool = True) -> dict[str, Any]:
    try:
        data = json.loads(Path(path).read_text())
    except OSError as exc:
        raise CliError(f"{path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise CliError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(data, dict):
        raise CliError(f"{path}: expected a JSON object (name, algorithms, seeds, settings, grid)")
    unknown = sorted(set(data) - KEYS - KEYS_SERVER_ONLY)
    if unknown:
        raise CliError(f"{path}: unknown key {unknown[0]!r} (keys: {', '.join(sorted(KEYS))})")
    seeds = data.get("seeds", 1)
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        if seeds < 1:
            raise CliError(f"{path}: seeds: a count of seeds must be at least 1")
        data["seeds"] = list(range(seeds))
    if defaults:
        data.setdefault("name", Path(path).stem)
        data.setdefault("algorithms", list(algorithms()))
    return data


# -- on a server ---------------------------------------------------------------------------------


def _on_server(args: argparse.Namespace, body: dict[str, Any]) -> int:
    from worker.cli.lab_connection import open_lab
    from worker.remote.lab import LabError

    lab = open_lab(args)
    try:
        with lab:
            if args.extend is not None:
                eid = args.extend
                _same_design(lab.experiment(eid).info(), body)
                more = {k: body[k] for k in ("seeds", "grid", "algorithms") if k in body}
                got = lab._call("POST", f"/api/experiments/{eid}/extend", json=more)
                print(
                    f"experiment {eid}: {len(got['added'])} runs added; {lab.url}/experiments/{eid}"
                )
            else:
                got = lab._call("POST", "/api/experiments", json=body)
                eid = got["id"]
                print(
                    f"experiment {eid}: {len(got['runs'])} runs queued; {lab.url}/experiments/{eid}"
                )
            if args.follow:
                exp = lab.experiment(eid)
                last = None
                while True:
                    p = exp.progress()
                    line = f"{p['done']}/{p['runs']} runs done"
                    if p["eta_seconds"] is not None and p["done"] < p["runs"]:
                        line += f", about {p['eta_seconds']:.0f} s left"
                    if line != last:
                        print(line, flush=True)
                        last = line
                    if p["done"] >= p["runs"]:
                        break
                    time.sleep(args.poll)
    except LabError as exc:
        raise CliError(str(exc)) from None
    return 0


def _same_design(experiment: dict[str, Any], body: dict[str, Any]) -> None:
    """An extension is planned in the experiment's own design: refuse a file naming another."""
    have = experiment.get("design", "grid")
    if "design" in body and body["design"] != have:
        raise CliError(
            f"design: experiment {experiment['id']} is {have!r}, the file says "
            f"{body['design']!r}; an extension keeps the experiment's design"
        )


# -- on this machine -----------------------------------------------------------------------------


def _slug(cell: dict[str, Any]) -> str:
    if not cell:
        return "base"
    text = ",".join(f"{k}={json.dumps(v, separators=(',', ':'))}" for k, v in cell.items())
    safe = "".join(c if c.isalnum() or c in "=.,-_" else "_" for c in text)
    if len(safe) > 80:
        safe = safe[:60] + "-" + hashlib.sha256(text.encode()).hexdigest()[:12]
    return safe


def _locally(args: argparse.Namespace, body: dict[str, Any]) -> int:
    """Run the sweep's runs here (those not done yet), then its table by cell."""
    planned = _plan(body)
    out = _output_dir(args)
    (out / "sweep.json").write_text(json.dumps(body, indent=1))
    jobs = [(p, _run_dir(out, p)) for p in planned if not _done(_run_dir(out, p))]
    print(
        f"sweep: {len(planned)} runs ({len(planned) - len(jobs)} already done) "
        f"on {args.jobs} processes -> {out}",
        flush=True,
    )
    if jobs:
        _run_jobs(jobs, args.jobs)
    _tabulate(body, planned, out)
    return 0


def _plan(body: dict[str, Any]) -> list[PlannedRun]:
    """The sweep's runs, or a ``CliError`` naming what is wrong in its body."""
    from pydantic import ValidationError

    from worker import grid as grids

    chosen = body["algorithms"]
    installed = algorithms()
    bad = [a for a in chosen if a not in installed]
    if bad:
        raise CliError(f"algorithms: unknown {bad[0]!r} (choose from {', '.join(installed)})")
    seeds = body["seeds"]
    if not isinstance(seeds, list) or not all(isinstance(s, int) and s >= 0 for s in seeds):
        raise CliError("seeds: a count or a list of whole numbers >= 0")
    settings = body.get("settings") or {}
    try:
        design = grids.check_design(body.get("design", grids.DEFAULT_DESIGN))
        return grids.plan(settings, body.get("grid") or {}, chosen, seeds, design)
    except grids.GridError as exc:
        raise CliError(str(exc)) from None
    except ValidationError as exc:
        raise CliError(grids.validation_message(exc)) from None


def _output_dir(args: argparse.Namespace) -> Path:
    """``--out``, made; refused when it is a file, or another directory's content."""
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {args.out}: exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not (out / "sweep.json").exists() and not args.force:
        raise CliError(f"--out {args.out}: directory is not empty (use --force to overwrite)")
    out.mkdir(parents=True, exist_ok=True)
    return out


def _run_dir(out: Path, p: PlannedRun) -> Path:
    return out / "runs" / p.algorithm / f"{_slug(p.cell)}-seed{p.seed}"


def _done(d: Path) -> bool:
    status = d / "status.json"
    return status.exists() and bool(json.loads(status.read_text()).get("complete"))


def _run_jobs(jobs: list[tuple[PlannedRun, Path]], processes: int) -> None:
    """The runs on ``processes`` processes, a line printed as each ends."""
    from worker.experiment.pool_run import run_into

    with ProcessPoolExecutor(max_workers=processes, mp_context=get_context("spawn")) as pool:
        futures = {pool.submit(run_into, p.settings.model_dump_json(), str(d)): p for p, d in jobs}
        for n, fut in enumerate(as_completed(futures), start=1):
            p, r = futures[fut], fut.result()
            cell = ", ".join(f"{k}={v}" for k, v in p.cell.items())
            print(
                f"[{n}/{len(jobs)}] {p.algorithm} {cell or ''} seed {p.seed}: "
                f"{r['seconds']:.1f} s, final global error {r['global']:.4f}",
                flush=True,
            )


def _tabulate(body: dict[str, Any], planned: list[PlannedRun], out: Path) -> None:
    """The runs' final errors summarized by cell: cells.json, cells.csv, and printed."""
    from worker import cells as tables
    from worker import grid as grids
    from worker.experiment.results import read_run
    from worker.settings import run_shape

    finals = []
    for i, p in enumerate(planned):
        c = read_run(_run_dir(out, p))["curves"]
        final = {n: v[-1] for n, v in c["spaces"].items() if v}
        final[tables.GLOBAL] = c["global"][-1] if c["global"] else None
        finals.append(tables.RunFinal(i, p.algorithm, p.cell, p.seed, "succeeded", final))
    grid = grids.normalize(body.get("grid") or {})
    names = [s.name for s in run_shape(planned[0].settings).spaces] if planned else []
    table = tables.summarize(finals, body["algorithms"], list(grid), names)
    (out / "cells.json").write_text(json.dumps(table, indent=1))
    (out / "cells.csv").write_text(tables.to_csv(table))
    for row in table["rows"]:
        g = row["final"][tables.GLOBAL]
        cell = ", ".join(f"{k}={v}" for k, v in row["cell"].items()) or "-"
        mark = " (best)" if row["key"] in table["best"].get(tables.GLOBAL, []) else ""
        print(f"{row['algorithm']:>12}  {cell:<40} global {g['mean']:.4f} ± {g['std']:.4f}{mark}")
    print(f"sweep: table by cell in {out / 'cells.csv'}")


def cmd_sweep(args: argparse.Namespace) -> int:
    body = read_sweep(args.file, defaults=args.extend is None)
    if args.out and args.extend is not None:
        raise CliError(
            "--extend adds to an experiment on a server; a local sweep extends by running again"
        )
    if args.out:
        return _locally(args, body)
    if not (args.server or os.environ.get("IMPB_SERVER")):
        raise CliError(
            "give --server URL (or set IMPB_SERVER) to queue it, or --out DIR to run here"
        )
    return _on_server(args, body)


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "sweep",
        help="an experiment over a grid of settings: queued on a server, or run here (--out)",
        description=plain_text(__doc__),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("file", metavar="FILE.json")
    p.add_argument("--server", default=None, help="server URL (default $IMPB_SERVER)")
    p.add_argument("--token", default=None, help="admin token (default $IMPB_TOKEN)")
    p.add_argument("--follow", action="store_true", help="print progress until every run ends")
    p.add_argument(
        "--extend",
        type=positive_int,
        default=None,
        metavar="ID",
        help="add FILE's seeds, grid values and algorithms to experiment ID (its missing runs)",
    )
    p.add_argument(
        "--poll",
        type=float,
        default=5.0,
        metavar="SECONDS",
        help="seconds between two looks at the experiment's progress (default 5)",
    )
    p.add_argument("--out", default=None, help="run here, results in this directory")
    p.add_argument("--jobs", type=positive_int, default=os.cpu_count() or 1)
    p.add_argument("--force", action="store_true", help="write into a non-empty --out")
    p.set_defaults(func=cmd_sweep)
