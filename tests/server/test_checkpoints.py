"""The checkpoint routes: only the lease holder stores and reads; a checkpoint is verified (its
digest, version, run and the stored log it covers) before it is kept and makes the run
resumable; the next attempt gets it and the kept log; a discarded one means starting over."""

from __future__ import annotations

import hashlib
import json

import httpx
import pytest

from tests.helpers.checkpointed_run import checkpointed_run
from tests.helpers.live_server import LiveServer
from worker.checkpoint import Checkpoint, canonical
from worker.journal import parse_entries
from worker.protocol import EpisodeBatch
from worker.remote.client import LeaseLost, RequestRejected, WorkerClient
from worker.settings import RunSettings

SETTINGS = RunSettings(
    algorithm="SAGG-RIAC",
    seed=1,
    iterations=60,
    evaluation={"early": [0, 10], "every": 20, "analysis_goals": 0},
)


def checkpoints_of(settings: RunSettings) -> tuple[list[EpisodeBatch], list[Checkpoint]]:
    _, batches, cps = checkpointed_run(settings, 20)
    return batches, cps


@pytest.fixture
def claimed(live_server: LiveServer, admin_token: str, worker_token: str):  # type: ignore[no-untyped-def]
    api = httpx.Client(base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"})
    api.post("/api/runs", json={"settings": SETTINGS.model_dump(mode="json")}).raise_for_status()
    client = WorkerClient(live_server.url, worker_token, "w1")
    a = client.claim()
    assert a is not None and a.resume_from == 0
    yield api, client, a
    client.close()
    api.close()


def test_a_verified_checkpoint_makes_the_next_attempt_resume_from_it(claimed) -> None:  # type: ignore[no-untyped-def]
    api, client, a = claimed
    batches, cps = checkpoints_of(SETTINGS)  # batches end at 20, 40 and 60
    assert [cp.iteration for cp in cps] == [20, 40]
    with pytest.raises(RequestRejected, match="upload the batches first"):
        client.upload_checkpoint(a, cps[0].to_bytes())
    for seq, batch in enumerate(batches[:2]):
        client.upload(a, seq, batch)
    assert client.upload_checkpoint(a, cps[0].to_bytes())["iteration"] == 20
    client.release(a)

    b = client.claim()
    assert b is not None and b.resume_from == 20
    assert Checkpoint.from_bytes(client.download_checkpoint(b)) == cps[0]
    data, next_seq = client.download_kept_log(b)
    (kept,) = parse_entries(data)
    assert kept.digest() == batches[0].digest() and next_seq == 1
    with pytest.raises(LeaseLost):
        client.download_checkpoint(a)  # the old lease reads nothing
    assert api.get(f"/api/runs/{b.run_id}").json()["records"] == 20

    client.discard_checkpoint(b)
    client.release(b)
    c = client.claim()
    assert c is not None and c.resume_from == 0
    with pytest.raises(RequestRejected, match="no checkpoint"):
        client.download_checkpoint(c)
    assert api.get(f"/api/runs/{c.run_id}").json()["records"] == 0


@pytest.mark.parametrize(
    "damage", ["digest", "version", "other run", "not json", "iteration 20.9", "iteration 20.0"]
)
def test_a_checkpoint_that_does_not_verify_is_refused(claimed, damage: str) -> None:  # type: ignore[no-untyped-def]
    _, client, a = claimed
    batches, cps = checkpoints_of(SETTINGS)
    client.upload(a, 0, batches[0])
    if damage == "other run":
        _, others = checkpoints_of(SETTINGS.model_copy(update={"seed": 2}))
        data = others[0].to_bytes()
    elif damage == "not json":
        data = b"\x00\x01pickle?"
    else:
        doc = json.loads(cps[0].to_bytes())
        if damage == "digest":
            doc["body"]["log_sha256"] = "0" * 64
        elif damage.startswith("iteration"):  # digest recomputed: only the number is wrong
            doc["body"]["iteration"] = float(damage.split()[1])
            doc["sha256"] = hashlib.sha256(canonical(doc["body"])).hexdigest()
        else:
            doc["version"] = 2
        data = json.dumps(doc).encode()
    with pytest.raises(RequestRejected) as err:
        client.upload_checkpoint(a, data)
    assert err.value.status == 422
    client.release(a)
    b = client.claim()
    assert b is not None and b.resume_from == 0  # nothing was kept


def test_only_the_lease_holder_stores_a_checkpoint(claimed, worker_token: str) -> None:  # type: ignore[no-untyped-def]
    _, client, a = claimed
    batches, cps = checkpoints_of(SETTINGS)
    client.upload(a, 0, batches[0])
    forged = type(a)(a.run_id, "f" * 32, a.lease_seconds, a.attempt, a.settings)
    with pytest.raises(LeaseLost):
        client.upload_checkpoint(forged, cps[0].to_bytes())
