"""How long the dashboard's pages take to load in a real browser, on loopback.

Target: a page with 100 runs, and an experiment of 20 runs x 25,000 iterations, each
load in under a second. The bench starts a real server (uvicorn) with a fresh SQLite data
directory and two real ``impb worker`` processes, which execute 20 runs of 25,000 iterations
with the synthetic stand-in of the runner (real world executions, so the stored episode logs
have the real size and shape; the learner itself is not what is being measured); 80 more runs
are made and cancelled so the runs page lists 100. Then headless Chromium (Debian's, driven by
Playwright) loads each page several times and the time until its data is drawn is printed.

With live updates on (the default; ``--no-live`` to leave them out): a real IM-PB run (the real
runner, in a third worker) is running in the experiment while the pages are timed, so the
experiment page also draws its growing line and the run page of that run is timed too (its
curves arriving with the heartbeats); the load average is printed with the figures.

    .venv/bin/python -m bench.bench_dashboard [--iterations 25000] [--loads 5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

from bench import loopback
from worker.learners.declarations import ALGORITHMS

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def _populate(url: str, token: str, iterations: int, data: Path) -> tuple[int, int]:
    """Returns (experiment id of the 20 finished runs, experiment id of the 100-run list)."""
    api = httpx.Client(base_url=url, headers={"Authorization": f"Bearer {token}"}, timeout=60)
    exp = api.post(
        "/api/experiments",
        json={
            "name": "bench: 4 algorithms x 5 seeds",
            "algorithms": list(ALGORITHMS),
            "seeds": list(range(5)),
            "settings": {"iterations": iterations},
        },
    ).json()
    workers = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "tests.helpers.worker_with",  # the synthetic runner; the product has no flag for it
                "bench.synthetic:run",
                "worker",
                "--server",
                url,
                "--token",
                token,
                "--max-runs",
                "10",
                "--idle-exit",
                "5",
            ],
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
            stderr=(data / f"worker{i}.log").open("wb"),
        )
        for i in range(2)
    ]
    start = time.monotonic()
    while True:
        runs = api.get("/api/runs", params={"experiment_id": exp["id"], "limit": 100}).json()
        states = [r["status"] for r in runs["items"]]
        if all(s == "succeeded" for s in states):
            break
        if any(s in ("failed", "cancelled") for s in states) or time.monotonic() - start > 1800:
            raise SystemExit(f"bench_dashboard: runs did not all succeed: {states}")
        time.sleep(1)
    print(
        f"dashboard: 20 runs x {iterations} iterations stored in {time.monotonic() - start:.0f} s"
    )
    for w in workers:
        w.wait(timeout=60)
    extra = api.post(
        "/api/experiments",
        json={
            "name": "bench: 80 more runs",
            "algorithms": list(ALGORITHMS),
            "seeds": list(range(20)),
            "settings": {"iterations": iterations},
        },
    ).json()
    for run in extra["runs"]:
        api.post(f"/api/runs/{run['id']}/cancel")
    return exp["id"], exp["runs"][-1]["id"]


def _start_live(url: str, token: str, exp_id: int, data: Path) -> tuple[subprocess.Popen, int]:
    """A long real IM-PB run in the experiment, running in a worker of its own, once it has
    sent its first curve points."""
    api = httpx.Client(base_url=url, headers={"Authorization": f"Bearer {token}"}, timeout=60)
    settings = {"algorithm": "IM-PB", "iterations": 1_000_000, "seed": 99}
    run = api.post("/api/runs", json={"settings": settings, "experiment_id": exp_id}).json()
    worker = subprocess.Popen(
        [sys.executable, "-m", "worker.cli", "worker", "--server", url, "--token", token],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=(data / "worker-live.log").open("wb"),
    )
    deadline = time.monotonic() + 300
    while api.get(f"/api/runs/{run['id']}/curves").status_code != 200:
        if time.monotonic() > deadline:
            raise SystemExit("bench_dashboard: the live run sent no curves in 300 s")
        time.sleep(0.5)
    return worker, run["id"]


def _time_pages(
    url: str,
    token: str,
    exp_id: int,
    run_id: int,
    loads: int,
    iterations: int,
    live_run: int | None = None,
) -> None:
    from playwright.sync_api import sync_playwright

    pages = {
        "runs page, 100 runs": (
            "/runs",
            "document.querySelectorAll('#runs tbody tr').length >= 100",
        ),
        f"experiment page, 20 runs x {iterations:,} iterations": (
            f"/experiments/{exp_id}",
            # The global curve and the six spaces' (the synthetic runs carry no histograms).
            "window.impbCharts && ['global', 'Omega0', 'Omega1', 'Omega2', 'Omega3', 'Omega4',"
            " 'Omega5'].every(k => window.impbCharts['curve-' + k])",
        ),
        f"run page, a {iterations:,}-iteration log": (
            f"/runs/{run_id}",
            "window.impbCharts && ['run-curves', 'run-scatter', 'run-goals', 'run-strategies']"
            ".every(k => window.impbCharts[k])",
        ),
    }
    if live_run is not None:
        pages[f"experiment page, 20 runs x {iterations:,} iterations + 1 running"] = (
            f"/experiments/{exp_id}",
            "document.getElementById('experiment').dataset.live === '1' && window.impbCharts"
            " && window.impbCharts['curve-global']",
        )
        pages["run page of the running run, curves live"] = (
            f"/runs/{live_run}",
            "document.getElementById('chart-curves').dataset.running === 'true'",
        )
    with sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path="/usr/bin/chromium", headless=True, args=CHROMIUM_ARGS
        )
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto(loopback.login_link(url, token))
        for label, (path, ready) in pages.items():
            times = []
            for _ in range(loads + 1):  # the first load warms the server's caches
                t0 = time.perf_counter()
                page.goto(url + path)
                page.wait_for_function(f"() => ({ready})", timeout=30_000)  # no eval: CSP
                times.append(time.perf_counter() - t0)
            warm = times[1:]
            load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
            print(
                f"dashboard: {label}: first {times[0] * 1000:.0f} ms, then median "
                f"{statistics.median(warm) * 1000:.0f} ms, max {max(warm) * 1000:.0f} ms "
                f"(target < 1000 ms; load average {load})"
            )
        browser.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=25_000)
    parser.add_argument("--loads", type=int, default=5)
    parser.add_argument(
        "--no-live", dest="live", action="store_false", help="no run running while timing"
    )
    args = parser.parse_args(argv)
    if not Path("/usr/bin/chromium").exists():
        print("dashboard: skipped, /usr/bin/chromium is not installed (apt-get install chromium)")
        return 0
    with tempfile.TemporaryDirectory(prefix="impb-bench-dash-") as tmp:
        data = Path(tmp)
        port = loopback.free_port()
        url = f"http://127.0.0.1:{port}"
        log = data / "server.log"
        server = loopback.start_server(port, data, log)
        try:
            token = loopback.wait_serving(url, server, data, log)
            exp_id, run_id = _populate(url, token, args.iterations, data)
            live, live_run = _start_live(url, token, exp_id, data) if args.live else (None, None)
            try:
                _time_pages(url, token, exp_id, run_id, args.loads, args.iterations, live_run)
            finally:
                if live is not None:
                    loopback.stop(live)
        finally:
            loopback.stop(server, grace=30)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
