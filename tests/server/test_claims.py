"""The claims' verdicts per IM-PB cell (``GET /api/experiments/{id}/claims``) on a live server.

The runs are finished through the worker API with curves and analyses made by hand, so the
verdicts are known: IM-PB is far ahead at ``local_noise = 0.02``; at ``0.1`` the SAGG-RIAC cell
of the same noise (and only it) beats IM-PB on Omega0. A wrong cell match flips the verdicts.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from scipy import stats

from tests.helpers.live_client import claim, client, upload_synthetic_log
from worker.settings import RunSettings

SMALL = {"iterations": 30, "evaluation": {"early": [0, 10], "every": 10, "analysis_goals": 5}}
SPACES = [f"Omega{i}" for i in range(6)]
# Final error per (algorithm, local_noise or None): every space gets it, Omega0 its own.
FINAL = {
    ("IM-PB", 0.02): (0.10, 0.30),
    ("IM-PB", 0.1): (0.10, 0.30),
    ("IM-PB", 0.05): (0.10, 0.30),  # the default: the experiment without a grid
    ("SAGG-RIAC", 0.02): (0.50, 0.50),
    ("SAGG-RIAC", 0.1): (0.50, 0.20),
    ("Random-PB", None): (0.40, 0.40),
    ("RandomPolicy", None): (0.60, 0.60),
}


@pytest.fixture
def api(live_server, admin_token: str) -> Iterator[httpx.Client]:
    with client(live_server.url, admin_token) as c:
        yield c


def curves_of(settings: RunSettings, schedule: list[int]) -> dict[str, Any]:
    noise = settings.learner.local_noise if settings.algorithm in ("IM-PB", "SAGG-RIAC") else None
    rest, omega0 = FINAL[(settings.algorithm, noise)]
    wobble = 1 + 0.01 * (settings.seed - 1)  # three seeds: -1 %, 0, +1 %
    spaces = {}
    for s in SPACES:
        final = (omega0 if s == "Omega0" else rest) * wobble
        spaces[s] = [5.0 if t == 0 else final * (1 + 10 / t) for t in schedule]
    glob = [sum(spaces[s][k] for s in SPACES) / 6 for k in range(len(schedule))]
    return {"iterations": schedule, "spaces": spaces, "global": glob}


def analysis_of(settings: RunSettings, with_gamma1: bool) -> dict[str, Any]:
    def reading(gamma: float, modes: tuple[int, int, int]) -> dict[str, Any]:
        counts = {}
        for i, m in enumerate(modes):
            c = [1] * 5
            c[m - 1] = 20
            counts[f"Omega{i}"] = {"sizes": [1, 2, 3, 4, 5], "counts": c}
        return {"gamma": gamma, "goals": 24, "spaces": counts}

    out = reading(settings.learner.gamma, (1, 3, 3))
    if with_gamma1:
        out["readings"] = [reading(1.0, (1, 4, 5))]
    return out


def finish(api: httpx.Client, *, old_analysis: bool = False) -> dict[str, Any]:
    """Claim the next run, upload its (synthetic) log, complete it with hand-made results."""
    a = claim(api)
    settings = RunSettings.model_validate(a["settings"])
    out = upload_synthetic_log(api, a)
    analysis = {}
    if settings.algorithm == "IM-PB":
        # The runs at noise 0.1 were stored before the gamma = 1 reading existed.
        analysis = analysis_of(settings, not (old_analysis and settings.learner.local_noise == 0.1))
    r = api.post(
        f"/api/worker/runs/{a['run_id']}/complete",
        json={
            "lease_id": a["lease_id"],
            "iterations_done": out.iterations_done,
            "seconds": out.seconds,
            "curves": curves_of(settings, out.curves["iterations"]),
            "analysis": analysis,
            "regions": {},
        },
    )
    assert r.status_code == 200, r.text
    return a


def _by_noise(body: dict[str, Any]) -> dict[float, dict[str, Any]]:
    return {c["cell"]["learner.local_noise"]: c for c in body["cells"]}


def test_claims_per_impb_cell_against_the_matching_cells(api: httpx.Client) -> None:
    r = api.post(
        "/api/experiments",
        json={
            "name": "claims",
            "algorithms": ["RandomPolicy", "SAGG-RIAC", "Random-PB", "IM-PB"],
            "seeds": [0, 1, 2],
            "settings": SMALL,
            "grid": {"learner.local_noise": [0.02, 0.1]},
        },
    )
    assert r.status_code == 201, r.text
    exp = r.json()
    assert len(exp["runs"]) == 3 * (2 + 2 + 1 + 1)
    for _ in exp["runs"]:
        finish(api, old_analysis=True)
    got = api.get(f"/api/experiments/{exp['id']}/claims")
    assert got.status_code == 200, got.text
    cells = _by_noise(got.json())
    assert sorted(cells) == [0.02, 0.1]
    # The experiment's size against the paper's, and what 3 seeds let Welch's test see.
    context = got.json()["context"]
    assert context["iterations"] == [SMALL["iterations"]] and context["seeds"] == 3
    assert (context["paper_iterations"], context["paper_seeds"]) == (25_000, 5)
    assert context["smallest_detectable"] == pytest.approx(stats.t.ppf(0.975, 4) * (2 / 3) ** 0.5)
    assert context["paper_smallest_detectable"] < context["smallest_detectable"]
    assert context["smaller_than_paper"] is True
    for noise, c in cells.items():
        assert c["runs"] == 3
        assert c["compared"]["SAGG-RIAC"]["cell"] == {"learner.local_noise": noise}
        assert c["compared"]["RandomPolicy"]["cell"] == {}
        assert c["compared"]["Random-PB"]["runs"] == 3
        one, _two, three, _four, _five = c["claims"]
        assert one["holds"] and one["holds_from"] == 10 and one["comparisons"] == 4 * 3
        assert three["holds"]
    two = {n: cells[n]["claims"][1] for n in cells}
    assert two[0.02]["holds"] and two[0.02]["spaces_counted"] == SPACES
    assert not two[0.1]["holds"] and "Omega0" not in two[0.1]["spaces_counted"]
    pairs = {p["b"]: p for p in two[0.1]["per_space"]["Omega0"]["pairs"]}
    assert pairs["SAGG-RIAC"]["verdict"] == "loses" and pairs["SAGG-RIAC"]["p"] < 0.05
    assert pairs["Random-PB"]["verdict"] == "beats"
    assert all(p["n_a"] == 3 and p["n_b"] == 3 for p in pairs.values())
    # Claim 2's two readings: at noise 0.1 strict fails on Omega0 alone, and the reading
    # without it holds; both carry each pair's p, the per-space verdicts' own.
    for noise, holds_strictly in ((0.02, True), (0.1, False)):
        strict, without = two[noise]["readings"]
        assert (strict["name"], strict["spaces"]) == ("strict", SPACES)
        assert strict["holds"] is holds_strictly is two[noise]["holds"]
        assert (without["name"], without["spaces"]) == ("without Omega0", SPACES[1:])
        assert without["holds"] is True and without["globally"] is True
        assert without["p"]["Omega1"] == {
            c["b"]: c["p"] for c in two[noise]["per_space"]["Omega1"]["pairs"]
        }
    assert two[0.1]["readings"][0]["fails_on"] == ["Omega0"]
    assert two[0.1]["readings"][0]["p"]["Omega0"]["SAGG-RIAC"] == pairs["SAGG-RIAC"]["p"]
    # Claim 5: both readings where the runs have them; the old runs' gamma = 1 is not available.
    five = {n: cells[n]["claims"][4] for n in cells}
    paper, metric = five[0.02]["readings"]
    assert (paper["gamma"], paper["available"], paper["holds"]) == (1.0, True, False)
    assert paper["modes"] == {"Omega0": 1, "Omega1": 4, "Omega2": 5}
    assert (metric["gamma"], metric["holds"]) == (1.2, True)
    assert metric["spaces"]["Omega1"]["share_3_4"] == pytest.approx(21 / 24)
    assert not five[0.1]["readings"][0]["available"] and five[0.1]["readings"][1]["holds"]
    assert "gamma=1: not available" in five[0.1]["detail"]


def test_an_experiment_without_a_grid_has_its_one_cell(api: httpx.Client) -> None:
    r = api.post(
        "/api/experiments",
        json={"name": "one", "algorithms": ["IM-PB", "RandomPolicy"], "seeds": [0, 1],
              "settings": SMALL},
    )  # fmt: skip
    exp = r.json()
    empty = api.get(f"/api/experiments/{exp['id']}/claims").json()
    assert {k: v for k, v in empty.items() if k != "context"} == {
        "experiment_id": exp["id"],
        "cells": [],
        "skipped": [],
    }  # no finished IM-PB run yet
    assert empty["context"]["seeds"] == 2 and empty["context"]["smaller_than_paper"] is True
    for _ in exp["runs"]:
        finish(api)
    (cell,) = api.get(f"/api/experiments/{exp['id']}/claims").json()["cells"]
    assert cell["cell"] == {} and cell["runs"] == 2
    assert cell["compared"]["RandomPolicy"]["runs"] == 2
    assert cell["compared"]["SAGG-RIAC"] == {
        "cell": None,
        "runs": 0,
        "why": "no finished run in a matching cell",
    }
    assert [c["holds"] for c in cell["claims"][:4]] == [None] * 4
    assert "needs runs of" in cell["claims"][0]["detail"]
    assert api.get("/api/experiments/999999/claims").status_code == 404
