"""What a run should store and what it did: an uninterrupted run's curves and log digest, computed
in the test process, against the server's stored curves, exported log and record iterations."""

from __future__ import annotations

import json

import httpx

from worker import runner
from worker.protocol import EpisodeBatch
from worker.settings import RunSettings


def expected(settings: RunSettings, fn=runner.run) -> tuple[dict, str]:
    """The curves and episode-log digest of an uninterrupted run, in this process."""
    batches: list[EpisodeBatch] = []
    out = fn(settings, on_batch=batches.append)
    assert out.complete
    return out.curves, EpisodeBatch.concatenate(batches).digest()


def stored(api: httpx.Client, run_id: int) -> tuple[dict, str, list[int]]:
    """The run's stored curves, its exported log's digest, and the iteration of every record."""
    curves = api.get(f"/api/runs/{run_id}/curves").json()
    npz = api.get(f"/api/runs/{run_id}/episodes", params={"format": "npz"})
    npz.raise_for_status()
    lines = api.get(f"/api/runs/{run_id}/episodes", params={"format": "ndjson"}).text
    iterations = [json.loads(line)["iteration"] for line in lines.splitlines()]
    return curves, EpisodeBatch.from_bytes(npz.content).digest(), iterations
