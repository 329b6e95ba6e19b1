"""A lab's load on loopback: 8 workers and 4 dashboards polling while a 32-run sweep executes.

Two set-ups, each a real server process and real ``impb worker`` processes:
- SQLite (the embedded default): ``uvicorn --factory server.app:app_from_env``, one process;
- PostgreSQL with two server processes behind one port (``--workers 2``), the shared-server
  set-up docs/service.md recommends for a lab (needs ``$IMPB_BENCH_POSTGRES_URL`` or
  ``$IMPB_TEST_POSTGRES_URL``; a fresh database is made and dropped).

The runs are ``bench.synthetic.run`` (real world executions through the runner's callbacks:
many uploads per second, which is the server's load) unless ``--runner real``. The dashboards
poll what the runs page and the experiment page poll. Printed: the pollers' API latencies
(p50/p95/p99 per endpoint and overall), episode records stored per second over the sweep, and
the verdicts: every run succeeded, no 5xx answered to anyone, no "database is locked" in any
log. Bounded: each set-up stops after ``--timeout`` seconds whatever happens.

    .venv/bin/python -m bench.bench_load [--backend sqlite|postgresql|both] [--runs 32]
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from collections import defaultdict
from pathlib import Path

import httpx
import numpy as np

from bench import loopback
from worker.learners.declarations import ALGORITHMS

ROOT = Path(__file__).resolve().parents[1]
LOCKED = re.compile(r"database is locked", re.I)
WORKER_WITH = "tests.helpers.worker_with"  # ``impb`` whose workers run a given function
SERVER_5XX = re.compile(r"HTTP 5\d\d|unexpected error|Traceback", re.I)


class Poller(threading.Thread):
    """One dashboard: the runs page and the experiment page, polled every ``every`` seconds."""

    def __init__(self, url: str, token: str, experiment_id: int, every: float) -> None:
        super().__init__(daemon=True)
        self.http = httpx.Client(
            base_url=url, headers={"Authorization": f"Bearer {token}"}, timeout=30
        )
        self.paths = [
            ("runs", f"/api/runs?experiment_id={experiment_id}&limit=100"),
            ("experiment", f"/api/experiments/{experiment_id}"),
            ("curves", f"/api/experiments/{experiment_id}/curves"),
            ("workers", "/api/workers"),
        ]
        self.every = every
        self.stop = threading.Event()
        self.times: dict[str, list[float]] = defaultdict(list)
        self.statuses: dict[int, int] = defaultdict(int)

    def run(self) -> None:
        while not self.stop.is_set():
            for name, path in self.paths:
                t0 = time.perf_counter()
                try:
                    r = self.http.get(path)
                    status = r.status_code
                except httpx.HTTPError:
                    status = 0
                self.times[name].append(time.perf_counter() - t0)
                self.statuses[status] += 1
            self.stop.wait(self.every)
        self.http.close()


def scenario(
    name: str, env: dict[str, str], processes: int, args: argparse.Namespace, tmp: Path
) -> bool:
    port = loopback.free_port()
    url = f"http://127.0.0.1:{port}"
    data_dir, log = Path(env["IMPB_DATA_DIR"]), tmp / "server.log"
    server = loopback.start_server(port, data_dir, log, env=env, processes=processes)
    workers: list[subprocess.Popen[bytes]] = []
    pollers: list[Poller] = []
    try:
        # With --workers 2, the pause lets both processes read the token once it is written.
        token = loopback.wait_serving(url, server, data_dir, log, 60, settle=0.5)
        api = httpx.Client(base_url=url, headers={"Authorization": f"Bearer {token}"}, timeout=60)
        seeds = list(range(-(-args.runs // len(ALGORITHMS))))
        exp = api.post(
            "/api/experiments",
            json={
                "name": f"load-{name}",
                "algorithms": list(ALGORITHMS),
                "seeds": seeds,
                "settings": {
                    "iterations": args.iterations,
                    "evaluation": {"early": [0, 10, 50, 100], "every": 100, "analysis_goals": 200},
                },
            },
        )
        exp.raise_for_status()
        exp_id, n_runs = exp.json()["id"], len(exp.json()["runs"])
        # The synthetic runner through the tests' entry point: the product has no flag for it.
        impb = ["worker.cli"] if args.runner == "real" else [WORKER_WITH, "bench.synthetic:run"]
        for i in range(args.workers):
            out = open(tmp / f"worker{i}.log", "wb")  # noqa: SIM115 - the process owns it
            workers.append(
                subprocess.Popen(
                    [sys.executable, "-m", *impb, "worker", "--server", url]
                    + ["--name", f"load-{i}", "--batch-size", str(args.batch_size)],
                    cwd=ROOT,
                    env={**os.environ, "IMPB_TOKEN": token, "OMP_NUM_THREADS": "1"},
                    stdout=out,
                    stderr=subprocess.STDOUT,
                )
            )
            out.close()
        t0 = time.perf_counter()
        pollers = [Poller(url, token, exp_id, args.poll) for _ in range(args.pollers)]
        for p in pollers:
            p.start()
        deadline = time.monotonic() + args.timeout
        counts: dict[str, int] = {}
        while time.monotonic() < deadline:
            counts = api.get(f"/api/experiments/{exp_id}").json()["status_counts"]
            if counts.get("succeeded", 0) + counts.get("failed", 0) >= n_runs:
                break
            time.sleep(0.2)
        elapsed = time.perf_counter() - t0
        for p in pollers:
            p.stop.set()
        for p in pollers:
            p.join(timeout=30)
        runs = api.get("/api/runs", params={"experiment_id": exp_id, "limit": 1000}).json()
        records = sum(r["records"] for r in runs["items"])
        succeeded = sum(r["status"] == "succeeded" for r in runs["items"])
    finally:
        for w in workers:
            loopback.stop(w)
        loopback.stop(server)

    logs = {p.name: p.read_text(errors="replace") for p in sorted(tmp.glob("*.log"))}
    locked = sum(len(LOCKED.findall(t)) for t in logs.values())
    worker_5xx = sum(len(SERVER_5XX.findall(t)) for n, t in logs.items() if n != "server.log")
    server_errors = len(re.findall(r"unexpected error|Traceback", logs.get("server.log", "")))
    statuses: dict[int, int] = defaultdict(int)
    times: dict[str, list[float]] = defaultdict(list)
    for p in pollers:
        for k, v in p.statuses.items():
            statuses[k] += v
        for k, v in p.times.items():
            times[k] += v
    poll_5xx = sum(v for k, v in statuses.items() if k >= 500 or k == 0)

    print(
        f"== {name}: {args.workers} workers ({args.runner} runs), {args.pollers} dashboards, "
        f"{n_runs} runs x {args.iterations} iterations, server processes: {processes}"
    )
    every = np.concatenate([np.array(v) for v in times.values()]) * 1000 if times else np.zeros(1)
    for label, ms in [*((k, np.array(v) * 1000) for k, v in sorted(times.items())), ("all", every)]:
        p50, p95, p99 = np.percentile(ms, [50, 95, 99])
        print(
            f"   GET {label:<10} p50 {p50:7.1f} ms  p95 {p95:7.1f} ms  p99 {p99:7.1f} ms  "
            f"({len(ms)} requests)"
        )
    print(
        f"   sweep: {succeeded}/{n_runs} succeeded in {elapsed:.1f} s; {records:,} records stored "
        f"({records / elapsed:,.0f} records/s)"
    )
    print(
        f"   poller statuses {dict(sorted(statuses.items()))}; 5xx or failed to pollers: "
        f"{poll_5xx}; 5xx seen by workers: {worker_5xx}; server errors logged: {server_errors}; "
        f'"database is locked": {locked}'
    )
    ok = succeeded == n_runs and poll_5xx == 0 and worker_5xx == 0 and locked == 0
    ok = ok and server_errors == 0
    print(f"   verdict: {'PASS' if ok else 'FAIL'}")
    if not ok:
        for n, t in logs.items():
            print(f"--- {n}\n{t[-2000:]}")
    return ok


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--backend", choices=["sqlite", "postgresql", "both"], default="both")
    p.add_argument("--workers", type=int, default=8)
    p.add_argument("--pollers", type=int, default=4)
    p.add_argument("--runs", type=int, default=32)
    p.add_argument("--iterations", type=int, default=1000)
    p.add_argument("--batch-size", type=int, default=100)
    p.add_argument("--poll", type=float, default=0.5, help="seconds between a dashboard's polls")
    p.add_argument("--runner", choices=["synthetic", "real"], default="synthetic")
    p.add_argument("--timeout", type=float, default=300.0, help="per set-up")
    args = p.parse_args()
    ok = True
    if args.backend in ("sqlite", "both"):
        with tempfile.TemporaryDirectory() as tmp:
            env = {"IMPB_DATA_DIR": str(Path(tmp) / "data"), "IMPB_LEASE_SECONDS": "30"}
            ok &= scenario("SQLite", env, 1, args, Path(tmp))
    if args.backend in ("postgresql", "both"):
        base = os.environ.get("IMPB_BENCH_POSTGRES_URL") or os.environ.get("IMPB_TEST_POSTGRES_URL")
        if not base:
            print("== PostgreSQL: skipped (set IMPB_BENCH_POSTGRES_URL or IMPB_TEST_POSTGRES_URL)")
        else:
            ok &= _postgres(base, args)
    sys.exit(0 if ok else 1)


def _postgres(base: str, args: argparse.Namespace) -> bool:
    from sqlalchemy import create_engine, text
    from sqlalchemy.engine import make_url

    name = f"impb_bench_{uuid.uuid4().hex[:10]}"
    admin = create_engine(base, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'CREATE DATABASE "{name}"'))
    try:
        url = make_url(base).set(database=name).render_as_string(hide_password=False)
        with tempfile.TemporaryDirectory() as tmp:
            env = {
                "IMPB_DATA_DIR": str(Path(tmp) / "data"),
                "IMPB_DATABASE_URL": url,
                "IMPB_LEASE_SECONDS": "30",
            }
            return scenario("PostgreSQL", env, 2, args, Path(tmp))
    finally:
        with admin.connect() as conn:
            conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()


if __name__ == "__main__":
    main()
