"""An httpx client on the live test server, and finishing a run through the worker API with
the synthetic runner's real output (the grid, run-list and label tests use both)."""

from __future__ import annotations

from typing import Any

import httpx

from bench.synthetic import run as synthetic_run
from worker.protocol import PROTOCOL_VERSION
from worker.settings import RunSettings


def client(url: str, token: str) -> httpx.Client:
    return httpx.Client(base_url=url, headers={"Authorization": f"Bearer {token}"}, timeout=60)


def upload_synthetic_log(api: httpx.Client, a: dict[str, Any]) -> Any:
    """Run assignment ``a`` with the synthetic runner and upload its log batch by batch;
    returns the runner's output (curves, analysis, regions) for the completion report."""
    batches: list = []
    out = synthetic_run(RunSettings.model_validate(a["settings"]), on_batch=batches.append)
    for seq, batch in enumerate(batches):
        up = api.put(
            f"/api/worker/runs/{a['run_id']}/episodes/{seq}",
            content=batch.to_bytes(),
            headers={"X-Lease-Id": a["lease_id"], "Content-Type": "application/octet-stream"},
        )
        assert up.status_code == 200, up.text
    return out


def finish_next(api: httpx.Client, worker: str = "w") -> dict[str, Any]:
    """Claim the next queued run and complete it; returns the assignment."""
    a = claim(api, worker)
    out = upload_synthetic_log(api, a)
    r = api.post(
        f"/api/worker/runs/{a['run_id']}/complete",
        json={
            "lease_id": a["lease_id"],
            "iterations_done": out.iterations_done,
            "seconds": out.seconds,
            "curves": out.curves,
            "analysis": out.analysis,
            "regions": out.regions,
        },
    )
    assert r.status_code == 200, r.text
    return a


def claim(api: httpx.Client, worker: str = "w") -> dict[str, Any]:
    a = api.post("/api/worker/claim", json={"worker": worker, "protocol": PROTOCOL_VERSION}).json()[
        "assignment"
    ]
    assert a is not None
    return a
