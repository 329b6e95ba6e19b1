"""The worker client against a real uvicorn server: a worker name of any text reaches the lease
checks intact (it travels percent-encoded in ``X-Worker-Name``), and a log or an error holding
what the server refuses in a string (NUL, a lone surrogate from a stray byte) is stored with
those characters written out, not refused and lost."""

from __future__ import annotations

from server.db.session import Database
from server.stores import runs as store
from tests.helpers.live_client import client
from tests.helpers.live_server import LiveServer
from worker.remote.client import WorkerClient, storable
from worker.settings import RunSettings

SETTINGS = RunSettings(algorithm="RandomPolicy", seed=5, iterations=45)


def test_any_worker_name_holds_its_lease(
    live_server: LiveServer, db: Database, worker_token: str
) -> None:
    store.create_run(db, SETTINGS, None, 2)
    name = "wörker 1/2 %41 \u2603"
    with WorkerClient(live_server.url, worker_token, name) as c:
        a = c.claim()
        assert a is not None
        assert not c.heartbeat(a).cancelled
        c.put_log(a, "hello\n")
        assert c.release(a)["status"] == "queued"
    with client(live_server.url, worker_token) as api:
        assert [w["name"] for w in api.get("/api/workers").json()] == [name]


def test_a_log_and_an_error_with_nul_or_a_lone_surrogate_are_stored_written_out(
    live_server: LiveServer, db: Database, worker_token: str
) -> None:
    run = store.create_run(db, SETTINGS, None, 2)
    raw = b"out: \x00 \xff end".decode("utf-8", "surrogateescape")  # as a subprocess's output
    assert storable(raw) == "out: \\x00 \\udcff end"
    with WorkerClient(live_server.url, worker_token, "w") as c:
        a = c.claim()
        assert a is not None
        c.put_log(a, raw + "\n")
        failed = c.fail(a, "RuntimeError: " + raw)
    assert failed["status"] == "failed"
    assert failed["error"] == "RuntimeError: out: \\x00 \\udcff end"
    with client(live_server.url, worker_token) as api:
        log = api.get(f"/api/runs/{run.id}/log").json()
    assert log["text"] == "out: \\x00 \\udcff end\n"
