"""What a resuming worker downloads: the kept log of a 25,000-iteration run, through a real
loopback server (``GET /api/worker/runs/{id}/checkpoint/log``), parsed back into records.

The log is genuine (seeded random policies executed by the world, ``bench.synthetic``), uploaded
in batches of 500 as a worker does; the checkpoint is a well-formed one for the run's settings.
Prints the bytes, the time and the rate, to set beside the replay rate (``bench_checkpoint``).

    .venv/bin/python -m bench.bench_resume_download [--iterations 25000]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import httpx

from bench import loopback
from bench.synthetic import records
from worker.checkpoint import Checkpoint, settings_digest
from worker.journal import parse_entries
from worker.protocol import EpisodeBatch
from worker.remote.client import WorkerClient
from worker.settings import RunSettings


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--iterations", type=int, default=25_000)
    args = p.parse_args()
    n = args.iterations
    settings = RunSettings(algorithm="RandomPolicy", seed=0, iterations=n + 1)
    recs = records(settings, 0, n)
    blobs = [EpisodeBatch.from_records(recs[i : i + 500]) for i in range(0, n, 500)]
    cp = Checkpoint(settings_digest(settings), n, {"bit_generator": "PCG64"}, "0" * 64, {})
    with tempfile.TemporaryDirectory() as tmp:
        port = loopback.free_port()
        url = f"http://127.0.0.1:{port}"
        proc = loopback.start_server(port, Path(tmp), Path(tmp) / "server.log")
        try:
            token = loopback.wait_serving(url, proc, Path(tmp), Path(tmp) / "server.log")
            api = httpx.Client(base_url=url, headers={"Authorization": f"Bearer {token}"})
            body = {"settings": settings.model_dump(mode="json")}
            api.post("/api/runs", json=body).raise_for_status()
            with WorkerClient(url, token, "bench") as client:
                a = client.claim()
                assert a is not None
                for seq, batch in enumerate(blobs):
                    client.upload(a, seq, batch)
                client.upload_checkpoint(a, cp.to_bytes())
                client.release(a)
                b = client.claim()
                assert b is not None and b.resume_from == n
                t0 = time.perf_counter()
                data, _ = client.download_kept_log(b)
                got = [r for batch in parse_entries(data) for r in batch.records()]
                seconds = time.perf_counter() - t0
            assert len(got) == n
        finally:
            loopback.stop(proc)
    print(
        f"kept log of {n} records: {len(data) / 1e6:.1f} MB downloaded and parsed in "
        f"{seconds:.2f} s = {n / seconds:,.0f} records/s ({len(data) / 1e6 / seconds:.0f} MB/s)"
    )


if __name__ == "__main__":
    main()
