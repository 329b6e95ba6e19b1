"""The experiment page by cell and its table for a 600-run grid, on loopback.

Target: an experiment of 12 cells x 2 algorithms x 25 seeds (600 runs of 25,000
iterations) shows its page (the chart by cell and the table drawn) in under 1 s in Chromium, and
its table endpoint answers with p95 under 100 ms. The runs are synthetic: the experiment is
created through the API (a 3 x 4 grid over settings both algorithms read), then each run is
marked succeeded with curves on the real 25,000-iteration schedule (56 points, six spaces and
global, from a seeded generator) and policy-size histograms (three spaces, 1,000 goals) written
straight into the server's database; no episode log is stored (no view reads one). The page's
other figures follow the cells shown (one line per (algorithm, cell)): "whole page" waits for
them too.

    .venv/bin/python -m bench.bench_experiment_cells [--seeds 25] [--requests 200] [--loads 5]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np
from sqlalchemy import update

from bench import loopback
from server.app import open_database
from server.db.models import Run, RunResult
from server.db.session import utcnow
from server.settings import Settings
from server.stores.final_errors import final_values
from worker.settings import EvaluationConfig
from worker.world.spaces import SPACES

ITERATIONS = 25_000
GRID = {"learner.gamma": [1.1, 1.2, 1.3], "learner.local_noise": [0.02, 0.05, 0.1, 0.2]}
SWEPT_ALGORITHMS = ["SAGG-RIAC", "IM-PB"]
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking"]


def _curves(rng: np.random.Generator, points: list[int]) -> dict:
    t = np.asarray(points, dtype=float)
    spaces = {}
    for s in SPACES:
        floor, scale = rng.uniform(0.05, 0.6), rng.uniform(500, 5000)
        values = floor + (5.0 - floor) * np.exp(-t / scale) + rng.normal(0, 0.01, len(t))
        spaces[s.name] = [round(float(v), 6) for v in values]
    glob = np.mean(np.array(list(spaces.values())), axis=0)
    return {"iterations": points, "spaces": spaces, "global": [float(v) for v in glob]}


def _analysis(rng: np.random.Generator) -> dict:
    """Policy sizes of 1,000 goals in each of the three analysed spaces (sizes 1 to 8)."""
    spaces = {}
    for name in ("Omega0", "Omega1", "Omega2"):
        counts = rng.multinomial(1000, rng.dirichlet(np.ones(8)))
        spaces[name] = {"sizes": list(range(1, 9)), "counts": [int(c) for c in counts]}
    return {"spaces": spaces}


def populate(url: str, token: str, data: Path, seeds: int) -> int:
    api = httpx.Client(base_url=url, headers={"Authorization": f"Bearer {token}"}, timeout=120)
    body = {
        "name": f"bench: 12 cells x 2 algorithms x {seeds} seeds",
        "algorithms": SWEPT_ALGORITHMS,
        "seeds": list(range(seeds)),
        "settings": {"iterations": ITERATIONS},
        "grid": GRID,
    }
    r = api.post("/api/experiments", json=body)
    r.raise_for_status()
    exp = r.json()
    points = EvaluationConfig().schedule(ITERATIONS)
    db = open_database(Settings(data_dir=data))
    try:
        now = utcnow()
        with db.transaction() as s:
            for run in exp["runs"]:
                rng = np.random.default_rng([run["id"], run["seed"]])
                curves = _curves(rng, points)
                analysis = _analysis(rng)
                s.add(RunResult(run_id=run["id"], curves=curves, analysis=analysis, regions={}))
                s.execute(
                    update(Run)
                    .where(Run.id == run["id"])
                    .values(
                        status="succeeded",
                        iteration=ITERATIONS,
                        started_at=now,
                        finished_at=now,
                        seconds=30.0,
                        **final_values(curves),
                    )
                )
    finally:
        db.dispose()
    print(f"cells: {len(exp['runs'])} synthetic runs of {ITERATIONS:,} iterations stored")
    return exp["id"]


def time_endpoints(url: str, token: str, exp_id: int, requests: int) -> None:
    api = httpx.Client(base_url=url, headers={"Authorization": f"Bearer {token}"}, timeout=60)
    for name, path in (
        ("table", f"/api/experiments/{exp_id}/cells"),
        ("cell curves", f"/api/experiments/{exp_id}/cell-curves"),
        ("cell histograms", f"/api/experiments/{exp_id}/cell-histograms"),
        ("table CSV", f"/api/experiments/{exp_id}/cells.csv"),
    ):
        t0 = time.perf_counter()
        first = api.get(path)
        cold = time.perf_counter() - t0
        first.raise_for_status()
        times = []
        for _ in range(requests):
            t0 = time.perf_counter()
            api.get(path).raise_for_status()
            times.append(time.perf_counter() - t0)
        times.sort()
        p95 = times[int(0.95 * (len(times) - 1))]
        print(
            f"cells: {name} endpoint ({len(first.content) / 1024:.0f} KiB): first {cold * 1000:.0f}"
            f" ms, then p50 {statistics.median(times) * 1000:.1f} ms, p95 {p95 * 1000:.1f} ms"
            f" over {requests} requests" + (" (target p95 < 100 ms)" if name == "table" else "")
        )


def time_table_uncached(data: Path, exp_id: int, repeats: int) -> None:
    """The table computed afresh (no cache), in-process: what a request costs right after a run
    of the experiment changes."""
    from server.views import cells

    db = open_database(Settings(data_dir=data))
    try:
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            cells.table_json(db, exp_id)
            times.append(time.perf_counter() - t0)
            db.cache_of(cells.CELL_VIEWS).clear()
        times.sort()
        print(
            f"cells: table computed afresh: p50 {statistics.median(times) * 1000:.1f} ms, "
            f"p95 {times[int(0.95 * (len(times) - 1))] * 1000:.1f} ms over {repeats}"
        )
    finally:
        db.dispose()


def time_page(url: str, token: str, exp_id: int, loads: int) -> None:
    from playwright.sync_api import sync_playwright

    usable = (
        "document.getElementById('experiment').dataset.cellsLoaded === 'true' && "
        "window.impbCharts && window.impbCharts.cells && "
        "document.querySelectorAll('#cell-table tbody tr').length === 24"
    )
    everything = usable + (
        " && document.getElementById('experiment').dataset.loaded === 'true'"
        " && window.impbCharts['curve-global'] && window.impbCharts['hist-Omega0']"
    )
    with sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path="/usr/bin/chromium", headless=True, args=CHROMIUM_ARGS
        )
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto(loopback.login_link(url, token))
        usable_t, all_t = [], []
        for _ in range(loads + 1):  # the first load warms the server's caches
            t0 = time.perf_counter()
            page.goto(f"{url}/experiments/{exp_id}")
            page.wait_for_function(f"() => ({usable})", timeout=60_000, polling=10)
            usable_t.append(time.perf_counter() - t0)
            page.wait_for_function(f"() => ({everything})", timeout=60_000, polling=10)
            all_t.append(time.perf_counter() - t0)
        browser.close()
    for label, times in (
        ("usable (chart by cell and table drawn)", usable_t),
        ("whole page (also the figures per cell shown)", all_t),
    ):
        warm = times[1:]
        print(
            f"cells: experiment page, 600 runs, {label}: first {times[0] * 1000:.0f} ms, then "
            f"median {statistics.median(warm) * 1000:.0f} ms, max {max(warm) * 1000:.0f} ms"
            + (" (target < 1000 ms)" if label.startswith("usable") else "")
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=25)
    parser.add_argument("--requests", type=int, default=200)
    parser.add_argument("--loads", type=int, default=5)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="impb-bench-cells-") as tmp:
        data = Path(tmp)
        port = loopback.free_port()
        url = f"http://127.0.0.1:{port}"
        log = data / "server.log"
        server = loopback.start_server(port, data, log)
        try:
            token = loopback.wait_serving(url, server, data, log)
            exp_id = populate(url, token, data, args.seeds)
            time_endpoints(url, token, exp_id, args.requests)
            time_table_uncached(data, exp_id, 30)
            if Path("/usr/bin/chromium").exists():
                time_page(url, token, exp_id, args.loads)
            else:
                print("cells: page timing skipped, /usr/bin/chromium is not installed")
        finally:
            loopback.stop(server, grace=30)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
