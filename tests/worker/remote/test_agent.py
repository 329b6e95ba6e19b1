"""The worker loop in this process against a real uvicorn server: retries, failures, limits.

The runs are ``bench.synthetic.run`` (real world executions, the runner's callbacks), so these
tests do not depend on the learners.
"""

from __future__ import annotations

import socket
import threading
import time

from bench.synthetic import records
from bench.synthetic import run as synthetic_run
from server.db.session import Database
from server.settings import Settings
from server.stores import episodes
from server.stores import runs as store
from server.stores.failures import summary
from tests.helpers.live_server import LiveServer, start_server
from worker.protocol import EpisodeBatch
from worker.remote.agent import Agent, AgentConfig
from worker.remote.client import WorkerClient
from worker.settings import RunSettings

# The server tests' fixtures, used here by name.

SETTINGS = RunSettings(algorithm="RandomPolicy", seed=5, iterations=45)


def _status(db: Database, run_id: int) -> str:
    with db.transaction(write=False) as s:
        return store.get_run(s, run_id).status


def test_agent_runs_uploads_in_batches_and_completes(
    live_server: LiveServer, db: Database, admin_token: str
) -> None:
    run = store.create_run(db, SETTINGS, None, 2)
    with WorkerClient(live_server.url, admin_token, "t1") as client:
        agent = Agent(client, AgentConfig(max_runs=1, batch_size=10), run_fn=synthetic_run)
        assert agent.serve() == 0
    assert _status(db, run.id) == "succeeded"
    assert episodes.chunk_seqs(db, run.id) == [0, 1, 2, 3, 4]
    stored = episodes.load_log(db, run.id)
    assert stored.digest() == EpisodeBatch.from_records(records(SETTINGS, 0, 45)).digest()
    result = store.get_result(db, run.id)
    assert result.curves == synthetic_run(SETTINGS).curves


def test_agent_waits_for_a_server_that_is_not_up_yet(
    settings: Settings, db: Database, admin_token: str
) -> None:
    run = store.create_run(db, SETTINGS, None, 2)
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    sock.close()
    client = WorkerClient(f"http://127.0.0.1:{port}", admin_token, "early")
    # idle_exit shorter than the outage: waiting for a server that is away is not being idle.
    config = AgentConfig(max_runs=1, backoff_max=0.5, idle_exit=0.5)
    agent = Agent(client, config, run_fn=synthetic_run)
    result: list[int] = []
    thread = threading.Thread(target=lambda: result.append(agent.serve()))
    thread.start()
    time.sleep(1.5)  # the agent is retrying against a closed port
    assert thread.is_alive()
    assert _status(db, run.id) == "queued"
    import uvicorn

    from server.app import create_app

    server = uvicorn.Server(
        uvicorn.Config(create_app(settings, db), host="127.0.0.1", port=port, log_level="warning")
    )
    st = threading.Thread(target=server.run, daemon=True)
    st.start()
    try:
        thread.join(timeout=30)
        assert result == [0] and _status(db, run.id) == "succeeded"
    finally:
        server.should_exit = True
        st.join(timeout=10)
        client.close()


def test_a_run_that_raises_is_failed_with_its_reason_in_one_line(
    live_server: LiveServer, db: Database, admin_token: str
) -> None:
    run = store.create_run(db, SETTINGS, None, 2)

    def broken(settings: RunSettings, **kwargs: object) -> object:
        raise RuntimeError("learner exploded")

    with WorkerClient(live_server.url, admin_token, "t2") as client:
        Agent(client, AgentConfig(max_runs=1), run_fn=broken).serve()
    with db.transaction(write=False) as s:
        r = store.get_run(s, run.id)
        assert r.status == "failed"
        # One line first: the exception, its message and where; the full traceback below it.
        line, _, traceback_text = r.error.partition("\n\n")
        assert line.startswith("RuntimeError: learner exploded (at test_agent.py:")
        assert line.endswith(" in broken)") and "\n" not in line
        assert traceback_text.startswith("Traceback (most recent call last):")
        assert summary(r.error) == line  # the one line the run list and the run page show


def test_idle_exit_and_bad_token(live_server: LiveServer, admin_token: str) -> None:
    with WorkerClient(live_server.url, admin_token, "idle") as client:
        t0 = time.monotonic()
        assert Agent(client, AgentConfig(idle_exit=0.5), run_fn=synthetic_run).serve() == 0
        assert time.monotonic() - t0 >= 0.5  # it waited its idle time before leaving
    with WorkerClient(live_server.url, "impb_wrong", "bad") as client:
        assert Agent(client, AgentConfig(idle_exit=5), run_fn=synthetic_run).serve() == 2


def test_a_refused_upload_fails_the_run_and_the_worker_goes_on(
    settings: Settings, db: Database, admin_token: str
) -> None:
    """A batch the server will never accept (here: over its body limit, 413) fails the run with
    the server's reason instead of killing the worker; the next run is claimed as usual."""
    small = settings.model_copy(update={"max_body_bytes": 100_000})
    big = RunSettings(algorithm="RandomPolicy", seed=1, iterations=200)
    first = store.create_run(db, big, None, 2)
    second = store.create_run(db, SETTINGS, None, 2)
    live, server, thread = start_server(small, db)
    try:
        with WorkerClient(live.url, admin_token, "refused") as client:
            config = AgentConfig(max_runs=2, batch_size=200)  # ~190 kB for 200 records
            assert Agent(client, config, run_fn=synthetic_run).serve() == 0
        with db.transaction(write=False) as s:
            failed = store.get_run(s, first.id)
            assert failed.status == "failed" and "HTTP 413" in (failed.error or "")
        # The second run's 45 records (~42 kB) fit: it succeeds on the same worker.
        assert _status(db, second.id) == "succeeded"
    finally:
        server.should_exit = True  # type: ignore[attr-defined]
        thread.join(timeout=10)
