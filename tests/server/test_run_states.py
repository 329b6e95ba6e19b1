"""A run's state on the server (``server.stores.run_states``): the lease holder uploads it,
streamed, before the checkpoint naming it; the server verifies its own digest and that it is the
declared one, keeps it in pieces, serves it to the attempt that resumes from that checkpoint,
keeps only the checkpoint's (and one uploaded since), and drops it when the checkpoint is
discarded, the run completes or is deleted."""

from __future__ import annotations

import httpx
import numpy as np
import pytest
from sqlalchemy import func, select

from server.db.models import RunStateChunk
from server.db.session import Database
from server.settings import Settings
from server.stores import run_states
from tests.helpers.checkpointed_run import checkpointed_run
from tests.helpers.live_server import LiveServer
from worker.checkpoint import Checkpoint
from worker.protocol import EpisodeBatch
from worker.remote.client import LeaseLost, RequestRejected, WorkerClient
from worker.settings import RunSettings
from worker.state_container import Encoded, decode, encode

SETTINGS = RunSettings(
    algorithm="IM-PB",
    seed=1,
    iterations=60,
    evaluation={"early": [0, 10], "every": 20, "analysis_goals": 0},
)


def checkpoints() -> tuple[list[EpisodeBatch], list[Checkpoint]]:
    _, batches, cps = checkpointed_run(SETTINGS, 20)
    return batches, cps


def stored(db: Database) -> dict[str, int]:
    """Bytes stored per state digest."""
    with db.transaction() as s:
        rows = s.execute(
            select(RunStateChunk.sha256, func.sum(func.length(RunStateChunk.data))).group_by(
                RunStateChunk.sha256
            )
        ).all()
    return {sha: int(n) for sha, n in rows}


LIMIT = 1 << 20


@pytest.fixture
def settings(settings: Settings) -> Settings:
    """The suite's (tests/fixtures/databases.py), with a state limit small enough to pass in a
    test."""
    return settings.model_copy(update={"max_state_bytes": LIMIT})


@pytest.fixture
def claimed(live_server: LiveServer, admin_token: str, worker_token: str):  # type: ignore[no-untyped-def]
    api = httpx.Client(base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"})
    api.post("/api/runs", json={"settings": SETTINGS.model_dump(mode="json")}).raise_for_status()
    client = WorkerClient(live_server.url, worker_token, "w1")
    a = client.claim()
    assert a is not None
    yield api, client, a
    client.close()
    api.close()


def test_a_state_is_stored_in_pieces_served_to_the_resume_and_replaced(  # type: ignore[no-untyped-def]
    claimed, db: Database, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(run_states, "CHUNK_BYTES", 4096)  # several pieces even for a small state
    _api, client, a = claimed
    batches, cps = checkpoints()
    first, second = cps
    assert first.state is not None and second.state is not None
    for seq, batch in enumerate(batches[:2]):
        client.upload(a, seq, batch)
    got = client.upload_state(a, first.state)
    assert got == {"run_id": a.run_id, "sha256": first.state.sha256, "bytes": first.state.size}
    client.upload_checkpoint(a, first.to_bytes())
    with db.transaction() as s:
        pieces = s.scalar(select(func.count()).select_from(RunStateChunk))
    assert pieces == -(-first.state.size // 4096)
    client.upload_state(a, second.state)  # uploaded, its checkpoint not (yet) stored
    assert stored(db) == {
        first.state.sha256: first.state.size,
        second.state.sha256: second.state.size,
    }
    client.release(a)

    b = client.claim()
    assert b is not None and b.resume_from == 20
    data = client.download_state(b)
    assert data == first.state.to_bytes() and decode(data, first.state_sha256)
    with pytest.raises(LeaseLost):
        client.download_state(a)
    client.upload_state(b, first.state)  # a retried upload of the kept one: still one copy
    assert stored(db)[first.state.sha256] == first.state.size
    client.upload(b, 1, batches[1])
    client.upload_checkpoint(b, second.to_bytes())  # names the second: the first goes
    client.upload_state(b, second.state)
    client.upload_checkpoint(b, second.to_bytes())
    assert stored(db) == {second.state.sha256: second.state.size}

    client.discard_checkpoint(b)
    assert stored(db) == {}
    client.release(b)
    c = client.claim()
    assert c is not None and c.resume_from == 0
    with pytest.raises(RequestRejected, match="no checkpoint"):
        client.download_state(c)


def test_a_checkpoint_naming_a_state_not_stored_is_kept_and_serves_none(claimed) -> None:  # type: ignore[no-untyped-def]
    _, client, a = claimed
    batches, cps = checkpoints()
    client.upload(a, 0, batches[0])
    client.upload_checkpoint(a, cps[0].to_bytes())
    client.release(a)
    b = client.claim()
    assert b is not None and b.resume_from == 20
    with pytest.raises(RequestRejected, match="not stored") as err:
        client.download_state(b)
    assert err.value.status == 404


@pytest.mark.parametrize("damage", ["byte", "declared", "short"])
def test_a_state_that_does_not_verify_is_refused_and_not_kept(  # type: ignore[no-untyped-def]
    claimed, db: Database, damage: str
) -> None:
    _, client, a = claimed
    good = encode({"x": list(range(100))})
    if damage == "byte":
        data = bytearray(good.to_bytes())
        data[40] ^= 1
        bad = Encoded(bytes(data), (), (), 0, good.sha256)
    elif damage == "declared":
        other = encode({"x": 1})
        bad = Encoded(good.to_bytes()[:-32], (), (), 0, other.sha256)  # good's bytes, other's name
    else:
        bad = Encoded(good.to_bytes()[:-32], (), (), 0, good.sha256)
        bad = Encoded(bad.head[:-40], (), (), 0, good.sha256)
    with pytest.raises(RequestRejected) as err:
        client.upload_state(a, bad)
    assert err.value.status == 422, err.value
    assert stored(db) == {}


def test_a_state_over_the_limit_is_refused(claimed) -> None:  # type: ignore[no-untyped-def]
    _, client, a = claimed
    big = encode({"x": np.zeros(LIMIT // 8 + 1)})
    with pytest.raises(RequestRejected, match="IMPB_MAX_STATE_BYTES") as err:
        client.upload_state(a, big)
    assert err.value.status == 413


def test_deleting_a_run_drops_its_state(claimed, db: Database) -> None:  # type: ignore[no-untyped-def]
    api, client, a = claimed
    _, cps = checkpoints()
    client.upload_state(a, cps[0].state)
    assert stored(db)
    client.release(a)
    api.post(f"/api/runs/{a.run_id}/cancel")
    assert api.delete(f"/api/runs/{a.run_id}").status_code in (200, 204)
    assert stored(db) == {}
