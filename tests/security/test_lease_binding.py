"""A lease is bound to the token and the worker name that claimed it: another worker quoting
it (another token, or the same token under another worker name, as the tasks of one ``impb
slurm`` array are) gets 409 ``lease_lost`` on every route that takes a lease, exactly as a lost
lease does, and changes nothing; the claiming worker carries on to a succeeded run. Real worker
clients against a real uvicorn, on SQLite and PostgreSQL.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import httpx
import pytest

from server.stores.auth import create_token
from tests.helpers.live_client import client
from tests.helpers.live_server import LiveServer
from worker import runner
from worker.checkpoint import Checkpoint
from worker.protocol import EpisodeBatch
from worker.remote.client import Assignment, LeaseLost, WorkerClient
from worker.settings import RunSettings

SETTINGS = RunSettings(
    algorithm="RandomPolicy",
    seed=3,
    iterations=40,
    evaluation={"early": [0, 10], "every": 20, "analysis_goals": 0},
)


@pytest.fixture(scope="module")
def work() -> tuple[list[EpisodeBatch], list[Checkpoint], runner.RunOutput]:
    """The run's batches (20 records each), its checkpoint at 20 and its output."""
    batches: list[EpisodeBatch] = []
    cps: list[Checkpoint] = []
    out = runner.run(
        SETTINGS,
        on_batch=batches.append,
        batch_size=20,
        checkpoint_every=20,
        on_checkpoint=cps.append,
    )
    return batches, cps, out


def _lease_routes(
    c: WorkerClient, a: Assignment, work: tuple[list[EpisodeBatch], list[Checkpoint], Any]
) -> dict[str, Callable[[], object]]:
    """Every call of the worker API that quotes a lease, made by ``c`` with assignment ``a``."""
    batches, cps, out = work
    return {
        "heartbeat": lambda: c.heartbeat(a, iteration=1, rate=1.0),
        "upload": lambda: c.upload(a, 1, batches[1]),
        "checkpoint": lambda: c.upload_checkpoint(a, cps[0].to_bytes()),
        "checkpoint download": lambda: c.download_checkpoint(a),
        "kept log download": lambda: c.download_kept_log(a),
        "checkpoint discard": lambda: c.discard_checkpoint(a),
        "log": lambda: c.put_log(a, "not my run\n"),
        "complete": lambda: c.complete(
            a,
            iterations_done=out.iterations_done,
            seconds=out.seconds,
            curves=out.curves,
            analysis=out.analysis,
            regions=out.regions,
        ),
        "fail": lambda: c.fail(a, "not my run"),
        "release": lambda: c.release(a),
    }


@pytest.fixture
def clients(live_server: LiveServer, admin_token: str, worker_token: str) -> Iterator[Any]:
    other_token = create_token(live_server.db, "other-worker", "worker")
    made = {
        "a": WorkerClient(live_server.url, worker_token, "array-task-0"),
        "other token": WorkerClient(live_server.url, other_token, "array-task-0"),
        "other name": WorkerClient(live_server.url, worker_token, "array-task-1"),
    }
    yield made
    for c in made.values():
        c.close()


def test_only_the_claiming_token_and_worker_name_may_use_a_lease(
    live_server: LiveServer, admin_token: str, clients: dict[str, WorkerClient], work: Any
) -> None:
    admin = client(live_server.url, admin_token)
    run_id = admin.post("/api/runs", json={"settings": SETTINGS.model_dump(mode="json")}).json()[
        "id"
    ]
    a_client = clients["a"]
    a = a_client.claim()
    assert a is not None and a.run_id == run_id
    batches, cps, out = work
    a_client.upload(a, 0, batches[0])  # the checkpoint at 20 is then storable by the holder
    a_client.heartbeat(a, iteration=20, rate=1.0)
    before = admin.get(f"/api/runs/{run_id}").json()

    for who in ("other token", "other name"):
        for route, call in _lease_routes(clients[who], a, work).items():
            with pytest.raises(LeaseLost) as err:
                call()
            assert err.value.status == 409 and err.value.code == "lease_lost", (who, route)
            assert "another worker" in str(err.value), (who, route)

    after = admin.get(f"/api/runs/{run_id}").json()
    assert after == before  # nothing changed: still running, one attempt, 20 records
    assert after["status"] == "running" and after["attempts"] == 1 and after["records"] == 20
    assert admin.get(f"/api/runs/{run_id}/log").status_code == 404  # no log was stored

    # The claiming worker is unaffected: checkpoint, log, the rest of the log, completion.
    assert a_client.upload_checkpoint(a, cps[0].to_bytes())["iteration"] == 20
    a_client.put_log(a, "mine\n")
    for seq, batch in enumerate(batches[1:], start=1):
        assert a_client.upload(a, seq, batch)
    assert not a_client.heartbeat(a, iteration=40, rate=1.0).cancelled
    done = a_client.complete(
        a,
        iterations_done=out.iterations_done,
        seconds=out.seconds,
        curves=out.curves,
        analysis=out.analysis,
        regions=out.regions,
    )
    assert done["status"] == "succeeded" and done["records"] == 40 and done["attempts"] == 1
    assert done["worker"] == "array-task-0"
    assert admin.get(f"/api/runs/{run_id}/log").json()["text"] == "mine\n"


def test_the_claiming_token_without_a_worker_name_is_checked_by_its_token(
    live_server: LiveServer, admin_token: str, worker_token: str
) -> None:
    """A caller that names no worker (``curl``, a script) is held to the claim's token alone:
    the claiming token may renew the lease, another token may not."""
    admin = client(live_server.url, admin_token)
    admin.post("/api/runs", json={"settings": SETTINGS.model_dump(mode="json")})
    with WorkerClient(live_server.url, worker_token, "w") as c:
        a = c.claim()
    assert a is not None
    beat = {"lease_id": a.lease_id}
    mine = httpx.Client(
        base_url=live_server.url, headers={"Authorization": f"Bearer {worker_token}"}
    )
    assert mine.post(f"/api/worker/runs/{a.run_id}/heartbeat", json=beat).status_code == 200
    r = admin.post(f"/api/worker/runs/{a.run_id}/heartbeat", json=beat)
    assert r.status_code == 409 and r.json()["code"] == "lease_lost", r.text
