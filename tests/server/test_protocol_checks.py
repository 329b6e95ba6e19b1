"""What the worker API stores, over HTTP against a real uvicorn server: each of the probe's
bad batches, curves and heartbeats is refused with a message naming the field, and every view
of the run (choices, scatter, reach, the three exports) answers on what was stored."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
import subprocess
import sys
import threading
from typing import Any

import httpx
import numpy as np
import pytest
from pydantic import ValidationError

from bench.synthetic import records
from bench.synthetic import run as synthetic_run
from server.db.models import RunResult
from server.db.session import Database
from server.schemas.workers import CurvesIn, HeartbeatRequest
from server.settings import Settings
from server.stores import queue
from server.stores import runs as store
from server.stores.episodes import csv_header
from tests.helpers.live_client import finish_next
from tests.helpers.live_server import ROOT, LiveServer, start_server
from tests.helpers.npz_bomb import bomb
from worker.protocol import PROTOCOL_VERSION, EpisodeBatch
from worker.remote.agent import Agent, AgentConfig
from worker.remote.client import (
    Assignment,
    LeaseLost,
    ProtocolMismatch,
    RequestRejected,
    WorkerBusy,
    WorkerClient,
)
from worker.settings import RunSettings

SETTINGS = RunSettings.model_validate(
    {
        "algorithm": "RandomPolicy",
        "seed": 3,
        "iterations": 20,
        "evaluation": {"early": [0, 10], "every": 10, "analysis_goals": 5},
    }
)


def _api(live: LiveServer, token: str) -> httpx.Client:
    return httpx.Client(base_url=live.url, headers={"Authorization": f"Bearer {token}"}, timeout=30)


def _new_run(api: httpx.Client, settings: RunSettings = SETTINGS) -> int:
    r = api.post("/api/runs", json={"settings": settings.model_dump(mode="json")})
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


def _strict_json(line: str) -> object:
    def refuse(name: str) -> None:
        raise ValueError(f"bare {name} in the export")

    return json.loads(line, parse_constant=refuse)


def test_the_probes_batches_are_refused_and_every_view_answers(
    live_server: LiveServer, admin_token: str
) -> None:
    api = _api(live_server, admin_token)
    run_id = _new_run(api)
    client = WorkerClient(live_server.url, admin_token, "probe")
    a = client.claim()
    assert a is not None and a.run_id == run_id
    recs = records(SETTINGS, 0, 20)
    good = EpisodeBatch.from_records(recs[:10])

    def refused(batch: EpisodeBatch, status: int, text: str) -> None:
        with pytest.raises(RequestRejected) as got:
            client.upload(a, 1 if stored else 0, batch)
        assert got.value.status == status and text in str(got.value), str(got.value)

    stored = False
    far = dataclasses.replace(good, iteration=np.arange(10**12, 10**12 + 10))
    refused(far, 422, "outside this run's iterations 1..20")  # the petabyte choices
    refused(dataclasses.replace(good, policies=good.policies[:, :7]), 422, "13 parameters")
    nan_policy = good.policies.copy()
    nan_policy[0, 0] = np.nan
    refused(dataclasses.replace(good, policies=nan_policy), 422, "not a finite number")
    inf_outcome = good.outcomes.copy()
    inf_outcome[0, 0] = np.inf
    refused(dataclasses.replace(good, outcomes=inf_outcome), 422, "infinite value")
    assert client.upload(a, 0, good) is True
    assert client.upload(a, 0, good) is False  # re-sent: taken once, as before
    stored = True
    refused(EpisodeBatch.from_records(recs[:5]), 409, "overlap the stored log")  # 1-5 twice
    with pytest.raises(RequestRejected, match="10 episode records stored") as busy:
        client.complete(
            a, iterations_done=20, seconds=1.0, curves=synthetic_run(SETTINGS).curves,
            analysis={}, regions={},
        )  # fmt: skip
    assert busy.value.status == 409

    # What was stored is what a run makes: every view of it answers.
    base = f"/api/runs/{run_id}"
    assert api.get(f"{base}/choices").status_code == 200
    assert api.get(f"{base}/scatter", params={"space": "Omega0"}).status_code == 200
    reach = api.post(f"{base}/reach", json={"space": "Omega0", "goal": [0.1, 0.1, 0.0]})
    assert reach.status_code in (200, 404), reach.text  # 404: Omega0 never reached
    npz = api.get(f"{base}/episodes", params={"format": "npz"})
    assert npz.status_code == 200 and len(EpisodeBatch.from_bytes(npz.content)) == 10
    lines = api.get(f"{base}/episodes").text.splitlines()
    assert [_strict_json(line)["iteration"] for line in lines] == list(range(1, 11))  # type: ignore[index]
    rows = list(csv.reader(io.StringIO(api.get(f"{base}/episodes", params={"format": "csv"}).text)))
    assert rows[0] == csv_header() and all(len(r) == len(rows[0]) for r in rows)

    assert client.upload(a, 1, EpisodeBatch.from_records(recs[10:])) is True
    out = synthetic_run(SETTINGS)
    done = client.complete(
        a, iterations_done=20, seconds=1.0, curves=out.curves, analysis={}, regions={}
    )
    assert done["status"] == "succeeded" and done["records"] == 20
    client.close()


def _curves(points: list[int], value: float = 0.5) -> dict:
    return {
        "iterations": points,
        "spaces": {f"Omega{i}": [value] * len(points) for i in range(6)},
        "global": [value] * len(points),
    }


def test_heartbeats_and_live_curves_are_checked_and_served(
    live_server: LiveServer, admin_token: str
) -> None:
    api = _api(live_server, admin_token)
    run_id = _new_run(api)
    client = WorkerClient(live_server.url, admin_token, "beats")
    a = client.claim()
    assert a is not None
    errors = {f"Omega{i}": 1.0 for i in range(6)}

    def rejected(status: int, text: str, **progress: object) -> None:
        with pytest.raises(RequestRejected) as got:
            client.heartbeat(a, **progress)  # type: ignore[arg-type]
        assert got.value.status == status and text in str(got.value), str(got.value)

    assert client.heartbeat(a).cancelled is False  # no progress yet: the lease is renewed
    client.heartbeat(a, iteration=10, rate=5.0, errors=errors, global_error=1.0,
                     curves=_curves([0, 10]))  # fmt: skip
    assert api.get(f"/api/runs/{run_id}/curves").json() == _curves([0, 10])  # live
    rejected(422, "beyond this run's 20 iterations", iteration=21)
    rejected(409, "goes backwards", iteration=9)
    rejected(422, "unknown 'Omega7'", iteration=10, errors={**errors, "Omega7": 1.0})
    junk = _curves([0, 10])
    junk["spaces"]["Omega0"] = [0.5]  # mismatched lengths
    rejected(422, "'Omega0' has 1 values for 2 iterations", iteration=10, curves=junk)
    rejected(422, "points up to it ([0, 10])", iteration=12, curves=_curves([0]))
    run = api.get(f"/api/runs/{run_id}").json()
    assert run["progress"]["iteration"] == 10 and run["progress"]["errors"] == errors
    client.close()


def test_non_finite_progress_and_curves_fail_their_schemas() -> None:
    """NaN and infinities cannot be written in JSON; Python's parser takes them anyway (and a
    huge exponent is an infinity): the schemas refuse them field by field."""
    for field, value in [("rate", math.nan), ("rate", math.inf), ("global_error", -math.inf)]:
        with pytest.raises(ValidationError, match=field):
            HeartbeatRequest.model_validate({"lease_id": "x", "iteration": 1, field: value})
    with pytest.raises(ValidationError, match=r"errors\.Omega0"):
        HeartbeatRequest.model_validate({"lease_id": "x", "errors": {"Omega0": math.nan}})
    for bad in (math.nan, math.inf, None, -1.0):
        curves = _curves([0, 10])
        curves["spaces"]["Omega3"][1] = bad
        with pytest.raises(ValidationError, match=r"spaces\.Omega3\.1"):
            CurvesIn.model_validate(curves)
    with pytest.raises(ValidationError, match="global must be the mean"):
        CurvesIn.model_validate({**_curves([0, 10]), "global": [0.5, 0.7]})
    with pytest.raises(ValidationError, match="increase strictly"):
        CurvesIn.model_validate(_curves([10, 10]))


def test_one_worker_name_holds_one_run_by_default(
    settings: Settings, db: Database, admin_token: str
) -> None:
    assert Settings.from_env({"IMPB_MAX_RUNS_PER_WORKER": "3"}).max_runs_per_worker == 3
    assert Settings().max_runs_per_worker == 1
    live, server, thread = start_server(settings, db)
    try:
        api = _api(live, admin_token)
        first, second = _new_run(api), _new_run(api)
        body = {"worker": "one", "protocol": PROTOCOL_VERSION}
        got = api.post("/api/worker/claim", json=body).json()["assignment"]
        assert got["run_id"] == first
        r = api.post("/api/worker/claim", json=body)
        assert r.status_code == 409 and r.json()["code"] == "worker_busy"
        assert f"holds run {first} already" in r.json()["detail"]
        assert "IMPB_MAX_RUNS_PER_WORKER" in r.json()["detail"]
        other = api.post("/api/worker/claim", json={**body, "worker": "two"}).json()
        assert other["assignment"]["run_id"] == second
    finally:
        server.should_exit = True  # type: ignore[attr-defined]
        thread.join(timeout=10)
    live, server, thread = start_server(settings.model_copy(update={"max_runs_per_worker": 2}), db)
    try:
        api = _api(live, admin_token)
        third = _new_run(api)
        r = api.post("/api/worker/claim", json=body)
        assert r.status_code == 200 and r.json()["assignment"]["run_id"] == third
    finally:
        server.should_exit = True  # type: ignore[attr-defined]
        thread.join(timeout=10)


def test_a_busy_worker_name_waits_instead_of_exiting(
    live_server: LiveServer, db: Database, admin_token: str
) -> None:
    """An agent whose name still holds a run (its last report was lost) waits for it to end and
    then claims; it does not exit."""
    api = _api(live_server, admin_token)
    held, queued = _new_run(api), _new_run(api)
    stale = WorkerClient(live_server.url, admin_token, "node-7")
    a = stale.claim()
    assert a is not None and a.run_id == held
    agent_client = WorkerClient(live_server.url, admin_token, "node-7")
    agent = Agent(agent_client, AgentConfig(max_runs=1, poll=0.2), run_fn=synthetic_run)
    result: list[int] = []
    thread = threading.Thread(target=lambda: result.append(agent.serve()))
    thread.start()
    with pytest.raises(WorkerBusy):
        stale.claim()  # the bound holds meanwhile
    assert thread.is_alive() and not result
    stale.release(a)
    thread.join(timeout=120)
    assert result == [0]
    statuses = {r["id"]: r["status"] for r in api.get("/api/runs").json()["items"]}
    assert statuses[held] == "succeeded" or statuses[queued] == "succeeded"
    stale.close()
    agent_client.close()


def test_a_worker_of_another_protocol_is_refused_and_exits(
    live_server: LiveServer, admin_token: str
) -> None:
    api = _api(live_server, admin_token)
    run_id = _new_run(api)
    old = WorkerClient(live_server.url, admin_token, "old", protocol=1)
    with pytest.raises(ProtocolMismatch) as got:
        old.claim()
    old.close()
    assert got.value.status == 409
    assert f"worker protocol {PROTOCOL_VERSION}, the worker 1" in str(got.value)
    r = api.post("/api/worker/claim", json={"worker": "older"})  # the first release's claim
    assert r.status_code == 409 and r.json()["code"] == "protocol_mismatch"
    assert "none (a worker from before protocol versions)" in r.json()["detail"]
    # A real `impb worker` process of protocol 1 exits at once with the message (no loop).
    script = (
        "import functools, sys\n"
        "import worker.remote.client as c\n"
        "c.WorkerClient.__init__ = functools.partialmethod(c.WorkerClient.__init__, protocol=1)\n"
        "from worker.cli.worker import main\n"
        f"sys.exit(main(['--server', {live_server.url!r}, '--name', 'old-proc']))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script],
        cwd=ROOT,
        env={**os.environ, "IMPB_TOKEN": admin_token},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert f"this server speaks worker protocol {PROTOCOL_VERSION}, the worker 1" in proc.stderr
    run = api.get(f"/api/runs/{run_id}").json()
    assert run["status"] == "queued" and run["attempts"] == 0  # never handed out


def test_an_agent_resumes_after_the_kept_prefix(
    live_server: LiveServer, db: Database, admin_token: str
) -> None:
    """Contract 2 end to end: the first attempt stores iterations 1..40 and the server keeps
    1..25 (set_resume_from); the next agent's assignment says so, it uploads 26..60 only
    (seq from next_seq), and the log is exactly the uninterrupted run's."""
    settings = RunSettings(algorithm="RandomPolicy", seed=9, iterations=60)
    run = store.create_run(db, settings, None, 3)
    first = WorkerClient(live_server.url, admin_token, "first")
    a = first.claim()
    assert a is not None and (a.resume_from, a.next_seq) == (0, 0)
    recs = records(settings, 0, 60)
    first.upload(a, 0, EpisodeBatch.from_records(recs[:20]))
    first.upload(a, 1, EpisodeBatch.from_records(recs[20:40]))
    queue.set_resume_from(db, run.id, a.lease_id, 25)
    first.release(a)
    with pytest.raises(LeaseLost):
        first.upload(a, 2, EpisodeBatch.from_records(recs[40:60]))
    client = WorkerClient(live_server.url, admin_token, "second")
    seen: list[Assignment] = []
    claim = client.claim
    client.claim = lambda: seen.append(got := claim()) or got  # type: ignore[method-assign]
    agent = Agent(client, AgentConfig(max_runs=1, batch_size=20), run_fn=synthetic_run)
    assert agent.serve() == 0
    assert (seen[0].resume_from, seen[0].next_seq) == (25, 2)
    from server.stores import episodes

    assert episodes.chunk_seqs(db, run.id) == [0, 1, 2, 3]  # 1-20, 21-25, 26-40, 41-60
    assert episodes.load_log(db, run.id).digest() == EpisodeBatch.from_records(recs).digest()
    with db.transaction(write=False) as s:
        assert store.get_run(s, run.id).status == "succeeded"
    first.close()
    client.close()


def _complete(api: httpx.Client, a: Assignment, out: Any, **changes: Any) -> httpx.Response:
    body = {
        "lease_id": a.lease_id,
        "iterations_done": out.iterations_done,
        "seconds": 1.0,
        "curves": out.curves,
        "analysis": out.analysis,
        "regions": out.regions,
        **changes,
    }
    return api.post(f"/api/worker/runs/{a.run_id}/complete", json=body)


def _histogram(sizes: list[Any], counts: list[Any], goals: int = 5) -> dict[str, Any]:
    return {"gamma": 1.2, "goals": goals, "spaces": {"Omega0": {"sizes": sizes, "counts": counts}}}


def _leaf(**changes: Any) -> dict[str, Any]:
    leaf = {"lo": [-1, -1, -0.2], "hi": [1, 1, 1], "points": 3, "interest": {"policy": 0.1}}
    return {**leaf, **changes}


def test_a_completions_analysis_and_regions_are_checked_against_the_run(
    live_server: LiveServer, admin_token: str
) -> None:
    """Each bad analysis or region is a 422 whose pydantic-style detail names the field; the
    run stays running, and then completes with its real results."""
    api = _api(live_server, admin_token)
    run_id = _new_run(api)
    client = WorkerClient(live_server.url, admin_token, "w")
    a = client.claim()
    assert a is not None and a.run_id == run_id
    assert client.upload(a, 0, EpisodeBatch.from_records(records(SETTINGS, 0, 20))) is True
    out = synthetic_run(SETTINGS)
    spaces = ("body", "analysis", "spaces")
    cases: list[tuple[dict[str, Any], tuple[Any, ...]]] = [
        ({"analysis": _histogram(["x"], [5])}, (*spaces, "Omega0", "sizes", 0)),
        ({"analysis": _histogram([3_000_000], [5])}, (*spaces, "Omega0", "sizes", 0)),
        ({"analysis": _histogram([1, 11], [2, 3])}, (*spaces, "Omega0", "sizes")),
        ({"analysis": _histogram([2, 1], [2, 3])}, (*spaces, "Omega0")),
        ({"analysis": _histogram([1, 2], [5])}, (*spaces, "Omega0")),
        ({"analysis": _histogram([1, 2], [-1, 6])}, (*spaces, "Omega0", "counts", 0)),
        ({"analysis": _histogram([1, 2], [1.5, 3.5])}, (*spaces, "Omega0", "counts", 0)),
        ({"analysis": _histogram([1, 2], [1, 3])}, (*spaces, "Omega0", "counts")),
        (
            {
                "analysis": {
                    "gamma": 1.2,
                    "goals": 5,
                    "spaces": {"Omega9": {"sizes": [1], "counts": [5]}},
                }
            },
            (*spaces, "Omega9"),
        ),
        ({"analysis": {**_histogram([1], [5]), "gamma": -1}}, ("body", "analysis", "gamma")),
        ({"analysis": {**_histogram([1], [5]), "more": 1}}, ("body", "analysis", "more")),
        (
            {"analysis": {**_histogram([1], [5]), "readings": [_histogram([1], [5])] * 65}},
            ("body", "analysis", "readings"),
        ),
        (
            {"analysis": {**_histogram([1], [5]), "readings": [_histogram([1], [4])]}},
            ("body", "analysis", "readings", 0, "spaces", "Omega0", "counts"),
        ),
        ({"regions": {"Omega0": "x"}}, ("body", "regions", "Omega0")),
        ({"regions": {"Omega7": []}}, ("body", "regions", "Omega7")),
        ({"regions": {"Omega0": [_leaf(lo=[0, 0])]}}, ("body", "regions", "Omega0", 0)),
        (
            {"regions": {"Omega0": [_leaf(lo=[1, 1, 1], hi=[0, 0, 0])]}},
            ("body", "regions", "Omega0", 0),
        ),
        ({"regions": {"Omega0": [_leaf(points=-1)]}}, ("body", "regions", "Omega0", 0, "points")),
        (
            {"regions": {"Omega0": [_leaf(interest={"policy": "x"})]}},
            ("body", "regions", "Omega0", 0, "interest", "policy"),
        ),
        ({"regions": {"Omega0": [_leaf()] * (20 * 10 + 2)}}, ("body", "regions", "Omega0")),
    ]
    for changes, loc in cases:
        r = _complete(api, a, out, **changes)
        assert r.status_code == 422, (changes, r.text)
        detail = r.json()["detail"]
        assert isinstance(detail, list) and detail, r.text
        assert tuple(detail[0]["loc"]) == loc, (changes, detail)
        assert detail[0]["msg"] and detail[0]["type"], detail
    assert api.get(f"/api/runs/{run_id}").json()["status"] == "running"
    done = _complete(api, a, out)
    assert done.status_code == 200, done.text
    assert api.get(f"/api/runs/{run_id}/analysis").json() == out.analysis
    assert api.get(f"/api/runs/{run_id}/regions").json() == out.regions
    client.close()


def test_the_views_skip_stored_results_that_fail_the_checks(
    live_server: LiveServer, admin_token: str, db: Database
) -> None:
    """Results stored without the completion's checks (written here straight into the
    database) are left out of every experiment view and listed under ``skipped``; no view
    answers 500, and the good runs are summarised as before."""
    api = _api(live_server, admin_token)
    small = {"iterations": 20, "evaluation": {"early": [0, 10], "every": 10, "analysis_goals": 5}}
    exp = api.post(
        "/api/experiments",
        json={
            "name": "stored",
            "algorithms": ["RandomPolicy", "IM-PB"],
            "seeds": [0, 1, 2],
            "settings": small,
        },
    ).json()
    for _ in exp["runs"]:
        finish_next(api)
    ids = sorted(r["id"] for r in exp["runs"])
    bad_analysis = {ids[0]: _histogram(["x"], [1]), ids[1]: _histogram([3_000_000], [5])}
    bad_analysis[ids[3]] = {"spaces": {"Omega0": {"sizes": [1], "counts": ["many"]}}}
    bad_curves = {ids[2]: {"iterations": "x"}, ids[4]: {"iterations": [0], "global": [1.0]}}
    with db.transaction() as s:
        for run_id, analysis in bad_analysis.items():
            s.get(RunResult, run_id).analysis = analysis  # type: ignore[union-attr]
        for run_id, curves in bad_curves.items():
            s.get(RunResult, run_id).curves = curves  # type: ignore[union-attr]
    base = f"/api/experiments/{exp['id']}"

    def skipped(path: str) -> list[int]:
        r = api.get(f"{base}/{path}")
        assert r.status_code == 200, (path, r.text)
        body = r.json()
        assert all(k["reason"] for k in body["skipped"])
        return sorted(k["run_id"] for k in body["skipped"])

    assert skipped("histograms") == sorted(bad_analysis)
    assert skipped("cell-histograms") == sorted(bad_analysis)
    assert skipped("curves") == sorted(bad_curves)
    assert skipped("cell-curves") == sorted(bad_curves)
    assert skipped("claims") == sorted({*bad_analysis, *bad_curves})
    hist = api.get(f"{base}/histograms").json()["algorithms"]
    assert sum(a["runs"] for a in hist.values()) == len(ids) - len(bad_analysis)
    assert all(len(h["sizes"]) <= 10 for a in hist.values() for h in a["spaces"].values())
    curves = api.get(f"{base}/curves").json()
    assert sorted(i for a in curves["algorithms"].values() for i in a["run_ids"]) == sorted(
        set(ids) - set(bad_curves)
    )
    text = api.get(f"{base}/curves.csv")
    assert text.status_code == 200
    listed = {int(row["run_id"]) for row in csv.DictReader(io.StringIO(text.text))}
    assert listed == set(ids) - set(bad_curves)
    for run_id in ids:  # the run page's reads: said skipped, not a 500
        analysis = api.get(f"/api/runs/{run_id}/analysis")
        assert analysis.status_code == 200, analysis.text
        assert ("skipped" in analysis.json()) == (run_id in bad_analysis)
        curves = api.get(f"/api/runs/{run_id}/curves")
        assert curves.status_code == 200, curves.text
        assert ("skipped" in curves.json()) == (run_id in bad_curves)
        if run_id in bad_curves:
            assert curves.json()["iterations"] == []
    with db.transaction() as s:
        s.get(RunResult, ids[5]).regions = {"Omega0": [{"lo": "x"}]}  # type: ignore[union-attr]
    assert "regions.Omega0.0.lo" in api.get(f"/api/runs/{ids[5]}/regions").json()["skipped"]


@pytest.mark.parametrize("world", [{"n_basis": 4}, {"n_joints": 4, "reset_angles": [0.0] * 4}])
def test_a_runs_exports_have_its_worlds_policy_width(
    live_server: LiveServer, admin_token: str, world: dict[str, Any]
) -> None:
    """The CSV export of a run whose world has another policy width than the default: the
    header has the run's ``p0..`` columns and every row its width; the NDJSON's policies too."""
    settings = RunSettings.model_validate({**SETTINGS.model_dump(mode="json"), "world": world})
    width = settings.world.primitive_size
    assert width != 13
    api = _api(live_server, admin_token)
    run_id = _new_run(api, settings)
    client = WorkerClient(live_server.url, admin_token, "w")
    a = client.claim()
    assert a is not None and a.run_id == run_id
    recs = records(settings, 0, 20)
    assert client.upload(a, 0, EpisodeBatch.from_records(recs)) is True
    r = api.get(f"/api/runs/{run_id}/episodes", params={"format": "csv"})
    rows = list(csv.reader(io.StringIO(r.text)))
    assert rows[0] == csv_header(width) and len(rows) - 1 == sum(x.size for x in recs)
    assert all(len(row) == len(rows[0]) for row in rows)
    p0 = rows[0].index("p0")
    got = np.array([[float(v) for v in row[p0 : p0 + width]] for row in rows[1:]])
    np.testing.assert_array_equal(got, np.concatenate([x.policy for x in recs]))
    lines = api.get(f"/api/runs/{run_id}/episodes").text.splitlines()
    assert all(len(p) == width for line in lines for p in json.loads(line)["policy"])
    client.close()


def test_a_decompression_bomb_upload_is_a_422_naming_the_member(
    live_server: LiveServer, worker_token: str, admin_token: str
) -> None:
    """Over HTTP with a worker token: the 1 MB ``savez_compressed`` batch declaring 1 GB of
    policies is refused naming its first compressed member, and nothing is stored."""
    api = _api(live_server, admin_token)
    run_id = _new_run(api)
    worker = _api(live_server, worker_token)
    a = worker.post("/api/worker/claim", json={"worker": "w", "protocol": PROTOCOL_VERSION})
    lease = a.json()["assignment"]["lease_id"]
    body = bomb(EpisodeBatch.from_records(records(SETTINGS, 0, 10)))
    r = worker.put(
        f"/api/worker/runs/{run_id}/episodes/0",
        content=body,
        headers={"X-Lease-Id": lease, "Content-Type": "application/octet-stream"},
    )
    assert r.status_code == 422, r.text
    assert "member iteration.npy is compressed" in r.json()["detail"]
    assert api.get(f"/api/runs/{run_id}").json()["records"] == 0
