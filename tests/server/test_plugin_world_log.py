"""A run of a world and learner that are not the arm's (``tests.helpers.plugins``: two spaces of
dimensions 1 and 5, a 4-parameter primitive, two record fields): the server accepts its
batches, stores them, exports CSV and NDJSON of its widths with the record fields, and refuses
a batch of the arm's widths for it."""

from __future__ import annotations

import csv
import io
import json
import re

import httpx
import numpy as np
import pytest

from bench.synthetic import records as arm_records
from server.db.session import Database
from server.errors import InvalidInput
from server.stores import episodes, queue
from server.stores import runs as store
from tests.helpers.live_server import LiveServer
from tests.helpers.plugins import TINY_FIELDS, TINY_LEARNER, TINY_WORLD, install, random_records
from worker.protocol import EpisodeBatch, EpisodeRecord
from worker.remote.client import RequestRejected, WorkerClient
from worker.settings import RunSettings, run_shape


@pytest.fixture
def tiny(monkeypatch: pytest.MonkeyPatch) -> RunSettings:
    install(monkeypatch, TINY_WORLD, TINY_LEARNER)
    return RunSettings(algorithm="Tiny", world_name="tiny", seed=2, iterations=30)


def _claimed(db: Database, settings: RunSettings) -> tuple[int, str]:
    run = store.create_run(db, settings, None, 2)
    c = queue.claim(db, "w", 30)
    assert c is not None and c.run_id == run.id
    return run.id, c.lease_id


def test_a_plugin_worlds_log_is_stored_and_exported_at_its_widths(
    db: Database, tiny: RunSettings
) -> None:
    shape = run_shape(tiny)
    recs = random_records(shape, TINY_FIELDS, np.random.default_rng(5), 1, 30)
    run_id, lease = _claimed(db, tiny)
    for seq, start in enumerate(range(0, 30, 12)):
        batch = EpisodeBatch.from_records(recs[start : start + 12], shape, TINY_FIELDS)
        assert episodes.store_chunk(db, run_id, lease, seq, batch.to_bytes())[0]
    log = episodes.load_log(db, run_id)
    assert log.policies.shape[1] == 4 and log.outcomes.shape[1] == 6 and log.goal.shape[1] == 5
    assert list(log.extra) == ["temperature", "visits"]
    for got, want in zip(log.records(), recs, strict=True):
        np.testing.assert_array_equal(got.outcomes, want.outcomes)
        assert float(got.fields["temperature"]) == float(want.fields["temperature"])
        np.testing.assert_array_equal(got.fields["visits"], want.fields["visits"])

    seqs = episodes.chunk_seqs(db, run_id)
    text = b"".join(
        episodes.csv_export(db, run_id, episodes.iter_batches(db, run_id, seqs))
    ).decode()
    rows = list(csv.reader(io.StringIO(text)))
    header = rows[0]
    assert header[-4:] == ["temperature", "visits.0", "visits.1", "visits.2"]
    assert [c for c in header if re.fullmatch(r"goal_\d+", c)] == [f"goal_{i}" for i in range(5)]
    assert [c for c in header if re.fullmatch(r"p\d+", c)] == ["p0", "p1", "p2", "p3"]
    assert [c for c in header if "." in c and not c.startswith("visits")] == [
        "Line.u",
        "Box.a",
        "Box.b",
        "Box.c",
        "Box.d",
        "Box.e",
    ]
    assert len(rows) - 1 == sum(r.size for r in recs)
    assert all(len(r) == len(header) for r in rows)
    first = dict(zip(header, rows[1], strict=True))
    assert float(first["temperature"]) == float(recs[0].fields["temperature"])
    assert int(first["visits.2"]) == int(recs[0].fields["visits"][2])
    assert float(first["p3"]) == recs[0].policy[0, 3]

    lines = b"".join(episodes.ndjson_lines(episodes.iter_batches(db, run_id, seqs))).splitlines()
    assert [json.loads(x) for x in lines] == [json.loads(json.dumps(r.to_json())) for r in recs]
    assert lines == [json.dumps(r.to_json()).encode() for r in recs]  # byte for byte
    doc = json.loads(lines[0])
    assert set(doc["fields"]) == {"temperature", "visits"} and len(doc["fields"]["visits"]) == 3
    back = [EpisodeRecord.from_json(json.loads(x)) for x in lines]
    np.testing.assert_array_equal(back[-1].fields["visits"], recs[-1].fields["visits"])


def test_a_batch_of_the_arms_widths_is_refused_for_a_plugin_worlds_run(
    db: Database, tiny: RunSettings
) -> None:
    run_id, lease = _claimed(db, tiny)
    arm = RunSettings(algorithm="RandomPolicy", seed=2, iterations=30)
    batch = EpisodeBatch.from_records(arm_records(arm, 0, 5))  # the arm's widths, no fields
    with pytest.raises(InvalidInput, match="members must be exactly"):
        episodes.store_chunk(db, run_id, lease, 0, batch.to_bytes())
    shape = run_shape(tiny)
    arm_shape = run_shape(arm)
    wide = EpisodeBatch.from_records(
        random_records(arm_shape, TINY_FIELDS, np.random.default_rng(1), 1, 5, 3),
        arm_shape,
        TINY_FIELDS,
    )  # the learner's fields, the arm's widths
    with pytest.raises(InvalidInput, match=r"goal|policies|outcomes"):
        episodes.store_chunk(db, run_id, lease, 0, wide.to_bytes())
    nothing = episodes.chunk_seqs(db, run_id)
    assert nothing == []
    ok = EpisodeBatch.from_records(
        random_records(shape, TINY_FIELDS, np.random.default_rng(1), 1, 5), shape, TINY_FIELDS
    )
    assert episodes.store_chunk(db, run_id, lease, 0, ok.to_bytes()) == (True, 5)


def test_a_plugin_worlds_run_over_http(
    live_server: LiveServer, admin_token: str, tiny: RunSettings
) -> None:
    """Over a real uvicorn server: the run is created, claimed, its batches uploaded; the
    exports, the choices, the spaces endpoint and the run's page use the tiny world's."""
    api = httpx.Client(
        base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"}, timeout=30
    )
    r = api.post("/api/runs", json={"settings": tiny.model_dump(mode="json")})
    assert r.status_code == 201, r.text
    run_id = int(r.json()["id"])
    client = WorkerClient(live_server.url, admin_token, "w")
    a = client.claim()
    assert a is not None and a.run_id == run_id
    shape = run_shape(tiny)
    recs = random_records(shape, TINY_FIELDS, np.random.default_rng(9), 1, 20)
    arm = EpisodeBatch.from_records(
        arm_records(RunSettings(algorithm="RandomPolicy", iterations=30), 0, 5)
    )
    with pytest.raises(RequestRejected, match="members must be exactly"):
        client.upload(a, 0, arm)
    assert client.upload(a, 0, EpisodeBatch.from_records(recs, shape, TINY_FIELDS)) is True

    text = api.get(f"/api/runs/{run_id}/episodes", params={"format": "csv"}).text
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0][-4:] == ["temperature", "visits.0", "visits.1", "visits.2"]
    assert "Box.e" in rows[0] and "Omega0.x" not in rows[0]
    assert len(rows) - 1 == sum(x.size for x in recs) and {len(x) for x in rows} == {len(rows[0])}
    lines = api.get(f"/api/runs/{run_id}/episodes").text.splitlines()
    assert lines == [json.dumps(x.to_json()) for x in recs]
    npz = api.get(f"/api/runs/{run_id}/episodes", params={"format": "npz"}).content
    assert (
        EpisodeBatch.from_bytes(npz).digest()
        == EpisodeBatch.from_records(recs, shape, TINY_FIELDS).digest()
    )

    choices = api.get(f"/api/runs/{run_id}/choices").json()
    assert set(choices["spaces"]) == {"Line", "Box", "none"}
    scatter = api.get(f"/api/runs/{run_id}/scatter", params={"space": "Box", "x": 4, "y": 0})
    assert scatter.status_code == 200 and scatter.json()["space"]["dim"] == 5
    spaces = api.get("/api/ui/spaces", params={"world": "tiny"}).json()
    assert [s["name"] for s in spaces] == ["Line", "Box"] and spaces[0]["hi"] == [1.0]
    assert [s["name"] for s in api.get("/api/ui/spaces").json()][:1] == ["Omega0"]
    assert api.get("/api/ui/spaces", params={"world": "nowhere"}).status_code == 422
    page = api.get(f"/runs/{run_id}").text
    found = re.search(r'<script id="impb-context" type="application/json">(.*?)</script>', page)
    assert found is not None
    assert [s["name"] for s in json.loads(found.group(1))["spaces"]] == ["Line", "Box"]
    client.close()
