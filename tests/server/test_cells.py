"""The experiment by cell (table, CSV, grouped curves) and comparison, on a live server."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterator

import httpx
import numpy as np
import pytest
from scipy import stats

from tests.helpers.live_client import client, finish_next

SMALL = {"iterations": 30, "evaluation": {"early": [0, 10], "every": 10, "analysis_goals": 5}}


@pytest.fixture
def api(live_server, admin_token: str) -> Iterator[httpx.Client]:
    with client(live_server.url, admin_token) as c:
        yield c


def _grid_experiment(api: httpx.Client) -> dict:
    r = api.post(
        "/api/experiments",
        json={
            "name": "cells",
            "algorithms": ["SAGG-RIAC", "RandomPolicy"],
            "seeds": [0, 1],
            "settings": SMALL,
            "grid": {"learner.local_noise": [0.02, 0.1], "iterations": [20, 30]},
        },
    )
    assert r.status_code == 201, r.text
    return r.json()


def test_table_by_cell_with_best_marked_and_csv(api: httpx.Client) -> None:
    exp = _grid_experiment(api)
    assert len(exp["runs"]) == 2 * 2 * 2 + 2 * 2
    for _ in range(len(exp["runs"]) - 1):  # all but the last (a queued one stays)
        finish_next(api)
    t = api.get(f"/api/experiments/{exp['id']}/cells").json()
    assert t["factors"] == ["learner.local_noise", "iterations"]
    rows = t["rows"]
    assert len(rows) == 4 + 2
    assert [r["algorithm"] for r in rows] == ["SAGG-RIAC"] * 4 + ["RandomPolicy"] * 2
    rp = [r for r in rows if r["algorithm"] == "RandomPolicy"]
    assert all(set(r["cell"]) == {"iterations"} for r in rp)  # noise is not read
    assert sum(r["runs"] for r in rows) == 12 and sum(r["done"] for r in rows) == 11
    # Mean and std of the final errors, recomputed from each run's curves.
    row = rows[0]
    finals = [api.get(f"/api/runs/{i}/curves").json()["global"][-1] for i in row["run_ids"]]
    assert row["final"]["global"]["mean"] == pytest.approx(np.mean(finals))
    assert row["final"]["global"]["std"] == pytest.approx(np.std(finals, ddof=1))
    best = min(
        (r for r in rows if r["final"]["global"]["mean"] is not None),
        key=lambda r: r["final"]["global"]["mean"],
    )
    assert best["key"] in t["best"]["global"]
    text = api.get(f"/api/experiments/{exp['id']}/cells.csv").text
    table = list(csv.DictReader(io.StringIO(text)))
    assert len(table) == 6 and table[-1]["learner.local_noise"] == "(not read)"
    assert float(table[0]["global_mean"]) == pytest.approx(row["final"]["global"]["mean"])
    # A space's columns say its label for the reader and keep its code for a program.
    assert "arm tip (Omega0)_mean" in table[0] and "pen (Omega1)_std" in table[0]
    assert not any(k.startswith("Omega") for k in table[0])
    # Grouped curves: one group per (algorithm, cell) with finished runs, on its own schedule.
    g = api.get(f"/api/experiments/{exp['id']}/cell-curves").json()["groups"]
    assert set(g) <= {r["key"] for r in rows} and len(g) == 6
    short = next(v for v in g.values() if v["cell"].get("iterations") == 20)
    assert short["iterations"][-1] == 20
    assert len(short["global"]["mean"]) == len(short["iterations"])
    # Each group's band statistics, recomputed from its runs' own curves.
    curves = [api.get(f"/api/runs/{i}/curves").json() for i in short["run_ids"]]
    at = [dict(zip(c["iterations"], c["global"], strict=True)) for c in curves]
    matrix = np.array([[a[it] for it in short["iterations"]] for a in at])
    assert short["global"]["count"] == [len(curves)] * len(short["iterations"])
    assert short["global"]["min"] == pytest.approx(matrix.min(axis=0).tolist(), abs=1e-6)
    assert short["global"]["max"] == pytest.approx(matrix.max(axis=0).tolist(), abs=1e-6)
    assert short["global"]["mean"] == pytest.approx(matrix.mean(axis=0).tolist(), abs=1e-6)
    # Policy sizes per (algorithm, cell): the runs' own counts summed, never pooled across cells.
    h = api.get(f"/api/experiments/{exp['id']}/cell-histograms").json()["groups"]
    assert set(h) == set(g)
    for key, group in h.items():
        row = next(r for r in rows if r["key"] == key)
        assert group["cell"] == row["cell"] and group["runs"] == row["done"]
        analyses = [api.get(f"/api/runs/{i}/analysis").json() for i in g[key]["run_ids"]]
        for space, hist in group["spaces"].items():
            counts = np.zeros(len(hist["sizes"]), dtype=int)
            for a in analyses:
                h_run = a["spaces"][space]
                for size, n in zip(h_run["sizes"], h_run["counts"], strict=True):
                    counts[size - 1] += n
            assert hist["counts"] == counts.tolist()
            assert sum(hist["fraction"]) == pytest.approx(1.0)
    # A new finished run shows at once (the cached views follow the runs' changes).
    finish_next(api)
    again = api.get(f"/api/experiments/{exp['id']}/cells").json()
    assert sum(r["done"] for r in again["rows"]) == 12


def test_compare_runs_and_experiments(api: httpx.Client) -> None:
    exp = _grid_experiment(api)
    a = finish_next(api)["run_id"]
    b = finish_next(api)["run_id"]
    c = api.get("/api/compare", params={"runs": f"{a},{b}"}).json()
    assert [r["id"] for r in c["runs"]] == [a, b]
    assert all(r["curves"]["global"] for r in c["runs"])
    differs = {row["path"] for row in c["settings"] if row["differs"]}
    assert "seed" in differs or "learner.local_noise" in differs or "iterations" in differs
    same = next(row for row in c["settings"] if row["path"] == "learner.gamma")
    assert same["differs"] is False and same["values"] == [1.2, 1.2]
    other = api.post(
        "/api/experiments",
        json={"name": "other", "algorithms": ["IM-PB"], "seeds": [0], "settings": SMALL},
    ).json()
    e = api.get("/api/compare", params={"experiments": f"{exp['id']},{other['id']}"}).json()
    assert [x["id"] for x in e["experiments"]] == [exp["id"], other["id"]]
    assert any(row["path"] == "algorithms" and row["differs"] for row in e["settings"])
    for bad in (
        {},
        {"runs": "1,x"},
        {"runs": ",".join(map(str, range(1, 30)))},
    ):
        assert api.get("/api/compare", params=bad).status_code == 422, bad
    assert api.get("/api/compare", params={"runs": "999999"}).status_code == 404


def test_compare_draws_one_line_per_cell_with_final_errors_and_welch(api: httpx.Client) -> None:
    exp = _grid_experiment(api)
    for _ in exp["runs"]:
        finish_next(api)
    other = api.post(
        "/api/experiments",
        json={"name": "one cell", "algorithms": ["SAGG-RIAC"], "seeds": [5, 6], "settings": SMALL},
    ).json()
    for _ in other["runs"]:
        finish_next(api)
    single = other["runs"][0]["id"]
    ids = {"runs": str(single), "experiments": f"{exp['id']},{other['id']}"}
    c = api.get("/api/compare", params=ids).json()
    cells = api.get(f"/api/experiments/{exp['id']}/cells").json()["rows"]
    # One line per run, then per (experiment, algorithm, cell): the grid's 6 cells, never pooled.
    keys = [ln["key"] for ln in c["lines"]]
    assert keys == [
        f"run {single}",
        *[f"experiment {exp['id']} {r['key']}" for r in cells],
        f"experiment {other['id']} SAGG-RIAC {{}}",
    ]
    assert [x["id"] for x in c["runs"]] == [single]
    assert [x["id"] for x in c["experiments"]] == [exp["id"], other["id"]]
    assert len(c["settings"][0]["values"]) == 3  # the run, then the two experiments
    assert c["columns"][-1] == "global" and len(c["columns"]) > 1
    by_key = {ln["key"]: ln for ln in c["lines"]}
    for r in cells:
        line = by_key[f"experiment {exp['id']} {r['key']}"]
        assert line["cell"] == r["cell"] and sorted(line["run_ids"]) == sorted(r["run_ids"])
        assert set(line["spaces"]) | {"global"} == set(c["columns"])
        for col in c["columns"]:
            # The final errors are each run's last evaluation, as the table by cell reads them.
            finals = [
                (lambda cv: cv["global"][-1] if col == "global" else cv["spaces"][col][-1])(
                    api.get(f"/api/runs/{i}/curves").json()
                )
                for i in line["run_ids"]
            ]
            got = line["final"][col]
            assert got["values"] == pytest.approx(finals)
            assert got["mean"] == pytest.approx(r["final"][col]["mean"])
            assert got["std"] == pytest.approx(np.std(finals, ddof=1))
    # Differences and Welch's p, from the first line by default, then from a chosen one.
    assert c["reference"] == keys[0]
    assert keys[0] not in c["differences"]
    one = c["differences"][keys[1]]["global"]
    assert one["p"] is None and one["test"] == "too few runs"  # a single run: no test
    ref = keys[-1]
    d = api.get("/api/compare", params={**ids, "reference": ref}).json()
    assert d["reference"] == ref and set(d["differences"]) == set(keys) - {ref}
    a, b = by_key[keys[1]]["final"]["global"], by_key[ref]["final"]["global"]
    got = d["differences"][keys[1]]["global"]
    assert got["difference"] == pytest.approx(a["mean"] - b["mean"])
    want = stats.ttest_ind(a["values"], b["values"], equal_var=False).pvalue
    assert got["p"] == pytest.approx(want, rel=1e-9)
    bad = api.get("/api/compare", params={**ids, "reference": "run 999"})
    assert bad.status_code == 422 and "reference" in bad.text
