"""The experiment-curves endpoint under load: p50/p95/p99 latency while four workers upload.

Starts ``impb serve --workers 0`` (SQLite, a temporary data directory) on a loopback port, fills
an experiment with 20 finished runs (curves on the 25,000-iteration schedule), then four
uploader processes claim runs and upload 500-record episode batches (built from real world
executions) as fast as they can while this process times ``GET /api/experiments/{id}/curves``.
Prints p50/p95/p99, the records uploaded meanwhile and the load average before and after (the
machine may be shared: 4 uploaders, the server and this client already ask for more than 2
cores). Target: p95 <= 20 ms.

    .venv/bin/python -m bench.bench_api_load [--requests 300] [--uploaders 4]
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing as mp
import os
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np

from bench import loopback
from bench.synthetic import records
from worker.learners.declarations import ALGORITHMS
from worker.protocol import PROTOCOL_VERSION, EpisodeBatch
from worker.settings import EvaluationConfig, RunSettings
from worker.world.spaces import SPACES

FILLER_EVALUATION = {"early": list(range(0, 495, 9)), "every": 500, "analysis_goals": 0}


def _uploader(url: str, token: str, stop: mp.Event, counter: mp.Value, per_second: float) -> None:  # type: ignore[valid-type]
    batch = EpisodeBatch.from_records(
        records(RunSettings(algorithm="RandomPolicy", iterations=500), 0, 500)
    )
    h = {"Authorization": f"Bearer {token}"}
    with httpx.Client(base_url=url, headers=h, timeout=60) as c:
        a = c.post(
            "/api/worker/claim",
            json={"protocol": PROTOCOL_VERSION, "worker": f"up-{mp.current_process().pid}"},
        )
        a = a.json()["assignment"]
        seq = 0
        t0 = time.perf_counter()
        while not stop.is_set():
            if per_second > 0:  # a worker's pace: one batch every 1/per_second seconds
                wait = t0 + seq / per_second - time.perf_counter()
                if wait > 0:
                    time.sleep(wait)
            # Each batch holds the run's next 500 iterations (the server stores each once).
            blob = dataclasses.replace(batch, iteration=batch.iteration + 500 * seq).to_bytes()
            r = c.put(
                f"/api/worker/runs/{a['run_id']}/episodes/{seq}",
                content=blob,
                headers={"X-Lease-Id": a["lease_id"], "Content-Type": "application/octet-stream"},
            )
            r.raise_for_status()
            seq += 1
            with counter.get_lock():
                counter.value += 500
            if seq % 10 == 0:
                c.post(
                    f"/api/worker/runs/{a['run_id']}/heartbeat",
                    json={"lease_id": a["lease_id"], "iteration": seq * 500},
                )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--requests", type=int, default=300)
    p.add_argument("--uploaders", type=int, default=4)
    p.add_argument(
        "--batches-per-second",
        type=float,
        default=0.0,
        help="each uploader's pace (500-record batches); 0: as fast as it can",
    )
    args = p.parse_args()
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        port = loopback.free_port()
        url = f"http://127.0.0.1:{port}"
        data, log = Path(tmp), Path(tmp) / "server.log"
        server = loopback.start_server(port, data, log)
        try:
            token = loopback.wait_serving(url, server, data, log, timeout=30)
            api = httpx.Client(base_url=url, headers={"Authorization": f"Bearer {token}"})
            exp = api.post(
                "/api/experiments",
                json={
                    "name": "load",
                    "algorithms": list(ALGORITHMS),
                    "seeds": list(range(5)),
                    "settings": {"iterations": 500, "evaluation": FILLER_EVALUATION},
                },
            ).json()
            schedule = EvaluationConfig.model_validate(FILLER_EVALUATION).schedule(500)
            assert len(schedule) == len(EvaluationConfig().schedule(25_000))
            rng = np.random.default_rng(0)
            # The 20 finished runs carry curves of as many points as a 25,000-iteration run's
            # schedule (56, which is what the endpoint aggregates) on runs of 500 iterations:
            # a run completes only with its whole log and its schedule's curves, and 20 logs of
            # 25,000 records would only slow the set-up (the endpoint never reads logs).
            filler_log = EpisodeBatch.from_records(
                records(RunSettings(algorithm="RandomPolicy", iterations=500), 0, 500)
            ).to_bytes()
            for _ in range(20):
                a = api.post(
                    "/api/worker/claim", json={"protocol": PROTOCOL_VERSION, "worker": "filler"}
                ).json()["assignment"]
                api.put(
                    f"/api/worker/runs/{a['run_id']}/episodes/0",
                    content=filler_log,
                    headers={
                        "X-Lease-Id": a["lease_id"],
                        "Content-Type": "application/octet-stream",
                    },
                ).raise_for_status()
                values = rng.random((len(SPACES), len(schedule)))
                curves = {
                    "iterations": schedule,
                    "spaces": {s.name: values[i].tolist() for i, s in enumerate(SPACES)},
                    "global": values.mean(axis=0).tolist(),
                }
                api.post(
                    f"/api/worker/runs/{a['run_id']}/complete",
                    json={
                        "lease_id": a["lease_id"],
                        "iterations_done": 500,
                        "seconds": 1.0,
                        "curves": curves,
                        "analysis": {},
                        "regions": {},
                    },
                ).raise_for_status()
            for _ in range(args.uploaders):  # runs for the uploaders to claim
                api.post(
                    "/api/runs", json={"settings": {"algorithm": "IM-PB", "iterations": 1_000_000}}
                )

            stop, counter = mp.Event(), mp.Value("q", 0)
            ups = [
                mp.Process(
                    target=_uploader, args=(url, token, stop, counter, args.batches_per_second)
                )
                for _ in range(args.uploaders)
            ]
            for u in ups:
                u.start()
            time.sleep(2.0)  # let the uploads get going
            times = []
            t_start, c_start = time.perf_counter(), counter.value
            for _ in range(args.requests):
                t0 = time.perf_counter()
                r = api.get(f"/api/experiments/{exp['id']}/curves")
                times.append(time.perf_counter() - t0)
                assert r.status_code == 200 and len(r.json()["algorithms"]) == 4
            elapsed = time.perf_counter() - t_start
            uploaded = counter.value - c_start
            stop.set()
            for u in ups:
                u.join(timeout=30)
            ms = np.array(times) * 1000
            p50, p95, p99 = np.percentile(ms, [50, 95, 99])
            print(
                f"experiment curves, 20 runs, {args.uploaders} uploaders: "
                f"p50 {p50:.1f} ms, p95 {p95:.1f} ms, p99 {p99:.1f} ms, max {ms.max():.1f} ms "
                f"over {len(ms)} requests"
            )
            print(f"meanwhile uploaded {uploaded:,} records ({uploaded / elapsed:,.0f} records/s)")
            print(f"load average: {load:.2f} before, {os.getloadavg()[0]:.2f} after")
            print(f"target p95 <= 20 ms: {'met' if p95 <= 20 else 'NOT met'}")
        finally:
            loopback.stop(server, grace=30)


if __name__ == "__main__":
    main()
