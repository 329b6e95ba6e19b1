"""Live runs over the API: a heartbeat's curves, phase and ETA; run logs; failure kinds."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.db.session import Database
from server.settings import Settings
from server.stores.failures import summary
from server.stores.run_logs import tail
from worker.protocol import PROTOCOL_VERSION

SPACES = [f"Omega{i}" for i in range(6)]
UPTO_300 = [0, 10, 25, 50, 100, 250]  # the default schedule's points up to iteration 300
CLAIM = {"worker": "w", "protocol": PROTOCOL_VERSION}
LOG_BYTES = 2048


@pytest.fixture
def client(settings: Settings, db: Database, admin_token: str) -> Iterator[TestClient]:
    app = create_app(settings.model_copy(update={"run_log_bytes": LOG_BYTES}), db)
    with TestClient(app) as c:
        c.headers["Authorization"] = f"Bearer {admin_token}"
        yield c


def _claimed(client: TestClient, iterations: int = 1000, seed: int = 0) -> dict:
    settings = {"algorithm": "IM-PB", "iterations": iterations, "seed": seed}
    assert client.post("/api/runs", json={"settings": settings}).status_code == 201
    a = client.post("/api/worker/claim", json=CLAIM).json()["assignment"]
    assert a is not None
    return a


def _curves(iterations: list[int]) -> dict:
    values = [5.0 / (1 + i) for i in range(len(iterations))]
    return {"iterations": iterations, "spaces": {s: values for s in SPACES}, "global": values}


def _beat(client: TestClient, a: dict, **extra: object):
    body = {"lease_id": a["lease_id"], "iteration": 300, "rate": 100.0, **extra}
    return client.post(f"/api/worker/runs/{a['run_id']}/heartbeat", json=body)


def test_heartbeat_curves_phase_and_eta_are_the_runs_while_it_runs(client: TestClient) -> None:
    a = _claimed(client)
    rid = a["run_id"]
    assert client.get(f"/api/runs/{rid}/curves").status_code == 404  # nothing sent yet
    got = _beat(client, a, curves=_curves(UPTO_300), phase="iterating", eta_seconds=7.0)
    assert got.status_code == 200, got.text
    run = client.get(f"/api/runs/{rid}").json()
    assert run["progress"]["phase"] == "iterating"
    assert run["progress"]["eta_seconds"] == 7.0
    assert client.get(f"/api/runs/{rid}/curves").json()["iterations"] == UPTO_300
    # A beat without curves keeps the stored ones; the next with more points replaces them.
    assert _beat(client, a, phase="analysing").status_code == 200
    assert client.get(f"/api/runs/{rid}/curves").json()["iterations"] == UPTO_300
    assert client.get(f"/api/runs/{rid}").json()["progress"] == {
        **run["progress"],
        "phase": "analysing",
        "eta_seconds": None,
    }
    assert _beat(client, a, iteration=500, curves=_curves([*UPTO_300, 500])).status_code == 200
    assert len(client.get(f"/api/runs/{rid}/curves").json()["global"]) == 7


def test_a_running_runs_curves_stay_out_of_the_experiment_aggregate(client: TestClient) -> None:
    exp = client.post(
        "/api/experiments",
        json={
            "name": "one",
            "algorithms": ["IM-PB"],
            "seeds": [0],
            "settings": {"iterations": 900},
        },
    ).json()
    a = client.post("/api/worker/claim", json=CLAIM).json()["assignment"]
    assert _beat(client, a, curves=_curves(UPTO_300)).status_code == 200
    agg = client.get(f"/api/experiments/{exp['id']}/curves").json()
    assert agg["algorithms"] == {} and agg["iterations"] == []


@pytest.mark.parametrize(
    ("curves", "field"),
    [
        (_curves([*UPTO_300, 500]), "curves.iterations"),  # beyond the iteration reported
        (_curves([0, 10, 10]), "iterations must increase"),
        ({**_curves(UPTO_300), "spaces": {"Omega0": _curves(UPTO_300)["global"]}}, "curves.spaces"),
        ({**_curves(UPTO_300), "global": [1.0]}, "'global' has 1 values"),
    ],
)
def test_curves_that_are_not_the_runs_get_422_naming_the_field(
    client: TestClient, curves: dict, field: str
) -> None:
    a = _claimed(client)
    got = _beat(client, a, curves=curves)
    assert got.status_code == 422
    assert field in str(got.json()["detail"])
    assert client.get(f"/api/runs/{a['run_id']}/curves").status_code == 404  # nothing stored


def test_a_new_attempt_starts_without_the_previous_attempts_curves(client: TestClient) -> None:
    a = _claimed(client)
    assert _beat(client, a, curves=_curves(UPTO_300), phase="analysing").status_code == 200
    release = {"lease_id": a["lease_id"]}
    assert client.post(f"/api/worker/runs/{a['run_id']}/release", json=release).status_code == 200
    b = client.post("/api/worker/claim", json={**CLAIM, "worker": "w2"}).json()["assignment"]
    assert b["run_id"] == a["run_id"]
    assert client.get(f"/api/runs/{a['run_id']}/curves").status_code == 404
    assert client.get(f"/api/runs/{a['run_id']}").json()["progress"]["phase"] == "iterating"


def test_run_log_is_stored_bounded_to_its_tail_and_lease_checked(client: TestClient) -> None:
    a = _claimed(client)
    rid = a["run_id"]
    assert client.get(f"/api/runs/{rid}/log").status_code == 404
    lines = "".join(f"line {i:05d} of the worker\n" for i in range(1000))
    put = client.put(f"/api/worker/runs/{rid}/log", json={"lease_id": a["lease_id"], "text": lines})
    assert put.status_code == 200, put.text
    got = client.get(f"/api/runs/{rid}/log").json()
    assert len(got["text"].encode()) <= LOG_BYTES
    assert got["text"].endswith("line 00999 of the worker\n")  # the end (where a failure is) kept
    assert got["text"].startswith("line ")  # cut at a line start
    assert got["dropped_bytes"] == len(lines.encode()) - len(got["text"].encode())
    stale = client.put(f"/api/worker/runs/{rid}/log", json={"lease_id": "x" * 32, "text": "late"})
    assert stale.status_code == 409
    assert client.get(f"/api/runs/{rid}/log").json()["text"] == got["text"]


def test_a_settings_failure_is_marked_and_refused_re_queueing(client: TestClient) -> None:
    a = _claimed(client)
    rid = a["run_id"]
    error = "settings rejected: learner.gamma: Input should be greater than 0\n\nTraceback ..."
    body = {"lease_id": a["lease_id"], "error": error, "kind": "settings"}
    assert client.post(f"/api/worker/runs/{rid}/fail", json=body).status_code == 200
    run = client.get(f"/api/runs/{rid}").json()
    assert run["failure_kind"] == "settings"
    assert (
        run["error_summary"] == "settings rejected: learner.gamma: Input should be greater than 0"
    )
    got = client.post(f"/api/runs/{rid}/requeue")
    assert got.status_code == 409
    assert "settings" in got.json()["detail"] and "would fail again" in got.json()["detail"]
    assert client.get(f"/api/runs/{rid}").json()["status"] == "failed"


def test_an_error_failure_re_queues_and_forgets_its_kind(client: TestClient) -> None:
    a = _claimed(client)
    rid = a["run_id"]
    tb = 'Traceback (most recent call last):\n  File "x.py", line 1\n    f()\nValueError: boom\n'
    body = {"lease_id": a["lease_id"], "error": tb}  # an older worker: no kind, a bare traceback
    assert client.post(f"/api/worker/runs/{rid}/fail", json=body).status_code == 200
    run = client.get(f"/api/runs/{rid}").json()
    assert (run["failure_kind"], run["error_summary"]) == ("error", "ValueError: boom")
    assert client.post(f"/api/runs/{rid}/requeue").status_code == 200
    run = client.get(f"/api/runs/{rid}").json()
    assert run["failure_kind"] is None and run["error_summary"] is None
    assert run["progress"]["phase"] == "queued"


def test_summary_and_tail() -> None:
    assert summary(None) is None
    assert (
        summary("Traceback (most recent call last):\n  File ...\nKeyError: 'x'") == "KeyError: 'x'"
    )
    assert summary("one line\nmore") == "one line"
    assert len(summary("x" * 1000) or "") == 300
    assert tail("short", 10) == ("short", 0)
    text, dropped = tail("aaaa\nbbbb\ncccc\n", 8)
    assert (text, dropped) == ("cccc\n", 10)
    text, dropped = tail("é" * 10, 5)  # never half a character
    assert text == "éé" and dropped == 16
