"""Grids from REST on a live server: product with de-duplication, whole-grid validation,
the 10,000-run bound, extend, cancel and progress."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator

import httpx
import pytest

from tests.helpers.live_client import claim, client, finish_next

ALL = ["RandomPolicy", "SAGG-RIAC", "Random-PB", "IM-PB"]
SMALL = {"iterations": 30, "evaluation": {"early": [0, 10], "every": 10, "analysis_goals": 5}}


@pytest.fixture
def api(live_server, admin_token: str) -> Iterator[httpx.Client]:
    with client(live_server.url, admin_token) as c:
        yield c


def _create(api: httpx.Client, **body) -> httpx.Response:
    return api.post("/api/experiments", json={"name": "grid", "settings": SMALL, **body})


def test_grid_is_the_product_without_duplicates(api: httpx.Client) -> None:
    grid = {"learner.cost_procedure": [1.0, 2.0], "learner.local_noise": [0.02, 0.05, 0.1]}
    r = _create(api, algorithms=ALL, seeds=[0, 1, 2], grid=grid)
    assert r.status_code == 201, r.text
    exp = r.json()
    assert exp["grid"] == grid
    per = Counter(run["algorithm"] for run in exp["runs"])
    # RandomPolicy and Random-PB read neither; SAGG-RIAC reads local_noise only; IM-PB both.
    assert per == {"RandomPolicy": 3, "Random-PB": 3, "SAGG-RIAC": 9, "IM-PB": 18}
    cells = {(run["algorithm"], tuple(sorted(run["cell"].items()))) for run in exp["runs"]}
    assert len(cells) == 1 + 1 + 3 + 6
    # Each run's settings hold its cell's values.
    impb = [x for x in exp["runs"] if x["algorithm"] == "IM-PB"]
    for run in impb:
        full = api.get(f"/api/runs/{run['id']}").json()["settings"]
        assert full["learner"]["cost_procedure"] == run["cell"]["learner.cost_procedure"]
        assert full["learner"]["local_noise"] == run["cell"]["learner.local_noise"]
    # The same 2 x 3 grid over settings every algorithm reads makes 4 x 6 x 3 = 72 runs.
    r = _create(
        api,
        algorithms=ALL,
        seeds=[0, 1, 2],
        grid={"learner.gamma": [1.2, 1.5], "world.grab_radius": [0.1, 0.15, 0.2]},
    )
    assert r.status_code == 201 and len(r.json()["runs"]) == 72


@pytest.mark.parametrize(
    ("grid", "where"),
    [
        ({"learner.gamma": [1.2, -1]}, "grid.learner.gamma[1]"),
        ({"learner.nope": [1]}, "grid.learner.nope"),
        ({"seed": [1]}, "grid.seed"),
        ({"learner.gamma": []}, "grid.learner.gamma"),
        ({"learner.gamma": [1.2, 1.2]}, "grid.learner.gamma[1]"),
        ({"learner.p_mode1": [0.25, 0.5]}, "grid.learner.p_mode1"),
        ({"evaluation.analysis_spaces": [[0, 1], [0, 7]]}, "grid.evaluation.analysis_spaces"),
        ({"learner.gamma": "1.2"}, "grid.learner.gamma"),
    ],
)
def test_bad_grid_is_refused_naming_it_and_queues_nothing(
    api: httpx.Client, grid: dict, where: str
) -> None:
    r = _create(api, algorithms=["IM-PB"], seeds=[0], grid=grid)
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    text = detail if isinstance(detail, str) else str(detail)
    assert where in text or (isinstance(detail, list) and "grid" in str(detail[0]["loc"]))
    assert api.get("/api/runs").json()["total"] == 0
    assert api.get("/api/experiments").json()["total"] == 0


def test_cross_field_rule_checked_without_a_grid_too(api: httpx.Client) -> None:
    bad = {**SMALL, "evaluation": {**SMALL["evaluation"], "analysis_spaces": [0, 6]}}
    r = api.post(
        "/api/experiments",
        json={"name": "x", "algorithms": ["IM-PB"], "seeds": [0], "settings": bad},
    )
    assert r.status_code == 422 and "analysis_spaces" in str(r.json()["detail"])
    r = api.post(
        "/api/runs", json={"settings": {"algorithm": "IM-PB", "evaluation": bad["evaluation"]}}
    )
    assert r.status_code == 422 and "analysis_spaces" in str(r.json()["detail"])


def test_at_most_ten_thousand_runs(api: httpx.Client) -> None:
    grid = {"learner.gamma": [1.0 + i / 100 for i in range(100)]}
    r = _create(api, algorithms=["IM-PB", "SAGG-RIAC"], seeds=list(range(51)), grid=grid)
    assert r.status_code == 422
    assert "10,200 runs" in r.json()["detail"] and "at most 10,000" in r.json()["detail"]
    # Cells an algorithm does not read do not count: RandomPolicy x 100 cost_procedure values
    # is one cell.
    r = _create(
        api,
        algorithms=["RandomPolicy"],
        seeds=list(range(51)),
        grid={"learner.cost_procedure": [1.0 + i for i in range(100)]},
    )
    assert r.status_code == 201 and len(r.json()["runs"]) == 51
    assert api.get("/api/runs").json()["total"] == 51


def test_extend_cancel_and_progress(api: httpx.Client) -> None:
    exp = _create(
        api, algorithms=["SAGG-RIAC"], seeds=[0], grid={"learner.local_noise": [0.02, 0.05]}
    ).json()
    eid = exp["id"]
    p = api.get(f"/api/experiments/{eid}/progress").json()
    assert (p["runs"], p["done"], p["iterations_total"], p["eta_seconds"]) == (2, 0, 60, None)
    finish_next(api)
    p = api.get(f"/api/experiments/{eid}/progress").json()
    assert (p["done"], p["iterations_done"]) == (1, 30)
    # More seeds and one more value: the runs missing from the 3 x 2 product are added.
    r = api.post(
        f"/api/experiments/{eid}/extend",
        json={"seeds": [1], "grid": {"learner.local_noise": [0.05, 0.1]}},
    )
    assert r.status_code == 201, r.text
    ext = r.json()
    assert ext["grid"] == {"learner.local_noise": [0.02, 0.05, 0.1]} and ext["seeds"] == [0, 1]
    assert len(ext["added"]) == 4
    keys = {(x["seed"], x["cell"]["learner.local_noise"]) for x in ext["added"]}
    assert keys == {(1, 0.02), (1, 0.05), (0, 0.1), (1, 0.1)}
    assert api.post(f"/api/experiments/{eid}/extend", json={}).json()["added"] == []
    bad = api.post(f"/api/experiments/{eid}/extend", json={"grid": {"learner.gamma": [1.5]}})
    assert bad.status_code == 422 and "grid.learner.gamma" in bad.json()["detail"]
    bad = api.post(f"/api/experiments/{eid}/extend", json={"grid": {"learner.local_noise": [-1]}})
    assert bad.status_code == 422 and "grid.learner.local_noise[0]" in bad.json()["detail"]
    # One running (with a rate), the rest queued: the ETA is the iterations left over the rate.
    a = claim(api)
    hb = api.post(
        f"/api/worker/runs/{a['run_id']}/heartbeat",
        json={"lease_id": a["lease_id"], "iteration": 10, "rate": 5.0},
    )
    assert hb.status_code == 200, hb.text
    p = api.get(f"/api/experiments/{eid}/progress").json()
    assert p["runs"] == 6 and p["rate"] == 5.0
    assert p["eta_seconds"] == pytest.approx((180 - 30 - 10) / 5.0)
    c = api.post(f"/api/experiments/{eid}/cancel").json()
    assert c["cancelled"] == 5 and c["status_counts"] == {"succeeded": 1, "cancelled": 5}
    assert c["done"] == 6
    hb = api.post(
        f"/api/worker/runs/{a['run_id']}/heartbeat",
        json={"lease_id": a["lease_id"], "iteration": 11},
    )
    assert hb.status_code != 200 or hb.json()["cancelled"] is True
    assert api.post(f"/api/experiments/{eid}/cancel").json()["cancelled"] == 0


def test_one_at_a_time_queues_the_base_and_each_variation_and_keeps_its_design(
    api: httpx.Client, db
) -> None:
    from server.stores import runs as store

    grid = {"learner.cost_procedure": [1.0, 2.0, 3.0], "learner.local_noise": [0.02, 0.1]}
    r = _create(api, algorithms=ALL, seeds=[0, 1], grid=grid, design="one-at-a-time")
    assert r.status_code == 201, r.text
    exp = r.json()
    assert exp["design"] == "one-at-a-time" and exp["grid"] == grid
    cells = Counter((run["algorithm"], tuple(sorted(run["cell"].items()))) for run in exp["runs"])
    # RandomPolicy and Random-PB read neither path: the base alone; SAGG-RIAC reads
    # local_noise: 2 cells; IM-PB both: the base, 2 more cost_procedure, 1 more local_noise.
    noise, cost = "learner.local_noise", "learner.cost_procedure"
    assert cells == {
        ("RandomPolicy", ()): 2,
        ("Random-PB", ()): 2,
        ("SAGG-RIAC", ((noise, 0.02),)): 2,
        ("SAGG-RIAC", ((noise, 0.1),)): 2,
        ("IM-PB", ((cost, 1.0), (noise, 0.02))): 2,
        ("IM-PB", ((cost, 2.0), (noise, 0.02))): 2,
        ("IM-PB", ((cost, 3.0), (noise, 0.02))): 2,
        ("IM-PB", ((cost, 1.0), (noise, 0.1))): 2,
    }
    for run in exp["runs"]:
        full = api.get(f"/api/runs/{run['id']}").json()["settings"]
        for path, value in run["cell"].items():
            assert full["learner"][path.split(".")[1]] == value
    assert api.get("/api/runs", params={"experiment_id": exp["id"]}).json()["total"] == 16
    # Stored, and read back by every view of the experiment.
    stored, _ = store.read_experiment(db, exp["id"])
    assert stored.design == "one-at-a-time"
    assert api.get(f"/api/experiments/{exp['id']}").json()["design"] == "one-at-a-time"
    listed = api.get("/api/experiments").json()["items"]
    assert [e["design"] for e in listed if e["id"] == exp["id"]] == ["one-at-a-time"]
    # Extended in its own design: a new value is its variation alone (IM-PB and SAGG-RIAC read
    # it; the base keeps its first values), a new seed every cell once more.
    r = api.post(
        f"/api/experiments/{exp['id']}/extend",
        json={"seeds": [2], "grid": {noise: [0.05]}},
    )
    assert r.status_code == 201, r.text
    ext = r.json()
    assert ext["design"] == "one-at-a-time" and ext["grid"][noise] == [0.02, 0.1, 0.05]
    added = Counter((x["algorithm"], x["seed"], x["cell"].get(noise)) for x in ext["added"])
    # Cells now: 1 + 1 + 3 + 5, each over 3 seeds; the 16 runs there are kept.
    assert len(ext["added"]) == (1 + 1 + 3 + 5) * 3 - 16
    assert api.get("/api/runs", params={"experiment_id": exp["id"]}).json()["total"] == 30
    assert added[("SAGG-RIAC", 0, 0.05)] == added[("IM-PB", 1, 0.05)] == 1
    assert {x["cell"].get(cost) for x in ext["added"] if x["cell"].get(noise) == 0.05} == {
        None,
        1.0,
    }


def test_a_grid_experiment_says_so_and_a_bad_design_is_refused_naming_it(
    api: httpx.Client,
) -> None:
    r = _create(api, algorithms=["IM-PB"], seeds=[0], grid={"learner.cost_procedure": [1, 2]})
    assert r.status_code == 201 and r.json()["design"] == "grid"
    bad = _create(api, algorithms=["IM-PB"], seeds=[0], design="latin-square")
    assert bad.status_code == 422
    assert [e["loc"] for e in bad.json()["detail"]] == [["body", "design"]]
    assert api.get("/api/runs").json()["total"] == 2


def test_seeds_may_be_a_count_as_in_a_sweep_file(api: httpx.Client) -> None:
    """``"seeds": 2`` is seeds 0 and 1, as ``impb sweep``'s file (the same body) and
    ``Lab.launch`` say; a count out of range or a boolean is refused naming ``seeds``."""
    from worker.cli.sweep import read_sweep

    r = _create(api, algorithms=["IM-PB"], seeds=2)
    assert r.status_code == 201, r.text
    assert r.json()["seeds"] == [0, 1] and len(r.json()["runs"]) == 2
    as_file = read_sweep_body({"algorithms": ["IM-PB"], "seeds": 2}, read_sweep)
    assert as_file["seeds"] == r.json()["seeds"]
    for bad in (0, -1, 10_001, True):
        got = _create(api, algorithms=["IM-PB"], seeds=bad)
        assert got.status_code == 422, bad
        assert ["body", "seeds"] in [e["loc"][:2] for e in got.json()["detail"]], got.text
    seeds = api.get("/openapi.json").json()["components"]["schemas"]["ExperimentCreate"][
        "properties"
    ]["seeds"]
    assert {s["type"] for s in seeds["anyOf"]} == {"array", "integer"}


def read_sweep_body(body: dict, read_sweep) -> dict:
    import json
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "grid.json"
        path.write_text(json.dumps(body))
        return read_sweep(str(path))
