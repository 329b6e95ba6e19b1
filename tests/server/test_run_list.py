"""The run list on a live server: sort by any column or setting, filter by seed, tag and any
setting, search names, tags and notes, pages past 1,000 runs with the total; unknown query
parameters are refused."""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest

from tests.helpers.live_client import client, finish_next

SMALL = {"iterations": 30, "evaluation": {"early": [0, 10], "every": 10, "analysis_goals": 5}}


@pytest.fixture
def api(live_server, admin_token: str) -> Iterator[httpx.Client]:
    with client(live_server.url, admin_token) as c:
        yield c


def _ids(page: dict) -> list[int]:
    return [r["id"] for r in page["items"]]


def test_filters_sorts_and_search(api: httpx.Client) -> None:
    exp = api.post(
        "/api/experiments",
        json={
            "name": "noise study",
            "algorithms": ["SAGG-RIAC", "RandomPolicy"],
            "seeds": [0, 1, 2],
            "settings": SMALL,
            "grid": {"learner.local_noise": [0.02, 0.1]},
        },
    ).json()
    runs = exp["runs"]
    assert len(runs) == 2 * 3 + 3
    first = runs[0]["id"]
    api.patch(f"/api/runs/{first}", json={"name": "Baseline A", "tags": ["keep", "Paper"]})
    api.patch(f"/api/runs/{first + 1}", json={"notes": "diverged at 20k, check the ridge"})
    get = lambda **p: api.get("/api/runs", params=p)  # noqa: E731

    assert _ids(get(seed=1).json()) == [r["id"] for r in runs if r["seed"] == 1]
    two = get(seed=[0, 2]).json()
    assert two["total"] == 6 and {r["seed"] for r in two["items"]} == {0, 2}
    # Any number setting, by its path: SAGG-RIAC reads local_noise; RandomPolicy's runs hold
    # the first value.
    noisy = api.get("/api/runs", params={"learner.local_noise": "0.1"}).json()
    assert noisy["total"] == 3 and {r["algorithm"] for r in noisy["items"]} == {"SAGG-RIAC"}
    assert (
        api.get("/api/runs", params={"learner.local_noise": "0.02", "seed": 0}).json()["total"] == 2
    )
    assert api.get("/api/runs", params={"iterations": 30}).json()["total"] == 9
    # A list of integers, as written or in brackets.
    assert api.get("/api/runs", params={"evaluation.early": "0,10"}).json()["total"] == 9
    assert api.get("/api/runs", params={"evaluation.early": "[0, 10]"}).json()["total"] == 9
    assert api.get("/api/runs", params={"evaluation.early": "0"}).json()["total"] == 0
    # Search names, tags and notes (case-insensitive), and the experiment's name; exact tag.
    assert _ids(get(q="baseline").json()) == [first]
    assert _ids(get(q="paper").json()) == [first]
    assert _ids(get(q="RIDGE").json()) == [first + 1]
    assert get(q="noise stud").json()["total"] == 9
    assert _ids(get(tag="keep").json()) == [first]
    assert get(tag="kee").json()["total"] == 0
    assert get(q="100%").json()["total"] == 0  # LIKE wildcards are literal
    # Sort by columns and settings, both ways, ties by id.
    assert _ids(get(sort="-id").json()) == sorted(_ids(get().json()), reverse=True)
    by_seed = get(sort="seed").json()["items"]
    assert [r["seed"] for r in by_seed] == sorted(r["seed"] for r in by_seed)
    down = get(sort="-learner.local_noise").json()["items"]
    assert [r["algorithm"] for r in down[:3]] == ["SAGG-RIAC"] * 3
    assert get(sort="name").json()["items"][0]["id"] == first  # named first, nulls last
    # Finished runs sort by their final global error.
    finish_next(api)
    finish_next(api)
    ranked = get(sort="global_error").json()["items"]
    assert ranked[0]["progress"]["global_error"] is not None
    assert ranked[-1]["progress"]["global_error"] is None


@pytest.mark.parametrize(
    ("params", "word"),
    [
        ({"colour": "red"}, "colour"),
        ({"sort": "nope"}, "sort"),
        ({"learner.nope": "1"}, "learner.nope"),
        ({"learner.gamma": "big"}, "learner.gamma"),
        ({"evaluation.early": "a,b"}, "evaluation.early"),
        ({"world.reset_angles": "0,a,0"}, "world.reset_angles"),
        ({"world.reset_angles": "[0,,0]"}, "world.reset_angles"),
        ({"world.reset_angles": "0,inf"}, "world.reset_angles"),
        ({"sort": "evaluation.early"}, "cannot be sorted"),
        ({"sort": "-world.reset_angles"}, "cannot be sorted"),
        ({"world.n_joints": "2.5"}, "world.n_joints"),
        ({"seed": "x"}, "seed"),
        ({"learner.gamma": "NaN"}, "learner.gamma"),
        ({"world.n_joints": "1e20"}, "world.n_joints"),
        ({"q": "a\x00b"}, "NUL"),
        ({"tag": "\x00"}, "NUL"),
    ],
)
def test_unknown_or_bad_parameters_answer_422(api: httpx.Client, params: dict, word: str) -> None:
    r = api.get("/api/runs", params=params)
    assert r.status_code == 422, r.text
    assert word in str(r.json()["detail"])


def test_list_settings_filter_by_the_whole_list(api: httpx.Client) -> None:
    """A list setting (of floats too) equals the whole list, each item in its place: as JSON
    or comma-separated, integers matching the stored floats, no prefix or longer list."""
    launch = lambda name, seeds, **world: api.post(  # noqa: E731
        "/api/experiments",
        json={
            "name": name,
            "algorithms": ["RandomPolicy"],
            "seeds": seeds,
            "settings": {**SMALL, "world": world},
        },
    ).json()
    plain = launch("plain", [0, 1])
    bent = launch("bent", [0], reset_angles=[0.25, -0.5, 0.1])
    get = lambda value: api.get("/api/runs", params={"world.reset_angles": value})  # noqa: E731
    bent_ids = [r["id"] for r in bent["runs"]]
    assert _ids(get("[0.25, -0.5, 0.1]").json()) == bent_ids
    assert _ids(get("0.25,-0.5,0.1").json()) == bent_ids
    assert _ids(get("[0, 0, 0]").json()) == [r["id"] for r in plain["runs"]]
    assert _ids(get("0.0,0,0.0").json()) == [r["id"] for r in plain["runs"]]
    assert get("[0.25, -0.5]").json()["total"] == 0  # a prefix is not the list
    assert get("[0.25, -0.5, 0.1, 0]").json()["total"] == 0
    assert get("[0.1, -0.5, 0.25]").json()["total"] == 0  # order matters
    assert get("[]").json()["total"] == 0
    # With the other filters, and a float list beside an int list.
    both = {"world.reset_angles": "0.25,-0.5,0.1", "evaluation.early": "[0,10]", "seed": 0}
    assert _ids(api.get("/api/runs", params=both).json()) == bent_ids
    assert api.get("/api/runs", params={"world.pen_rest": "[1, 2]"}).json()["total"] == 0
    # A setting given twice is refused, not read as its last value.
    twice = api.get("/api/runs", params=[("world.reset_angles", "0"), ("world.reset_angles", "1")])
    assert twice.status_code == 422 and "more than once" in twice.json()["detail"]


def test_search_and_tags_in_any_script(api: httpx.Client) -> None:
    """Non-ASCII names, tags and notes are found by substring and tag, case aside: the tags'
    JSON may hold them as \\u escapes."""
    exp = api.post(
        "/api/experiments",
        json={"name": "Straßenlärm", "algorithms": ["RandomPolicy"], "seeds": [0, 1, 2]},
    ).json()
    a, b, c = (r["id"] for r in exp["runs"])
    api.patch(f"/api/runs/{a}", json={"tags": ["Lärm", "δ"]})
    api.patch(f"/api/runs/{b}", json={"name": "Ärger", "notes": "Σ über alles"})
    api.patch(f"/api/experiments/{exp['id']}", json={"tags": ["Δ-Studie"], "notes": "Ölfilm"})
    get = lambda **p: _ids(api.get("/api/runs", params=p).json())  # noqa: E731
    assert get(q="lärm", tag="Lärm") == [a]
    assert get(q="Lärm", tag="lärm") == [a]
    assert get(q="LÄRM") == [a, b, c]  # a's tag, and the experiment's name for all three
    assert get(q="ärm", tag="LÄRM") == [a]
    assert get(q="δ") == [a]
    assert get(q="Δ") == [a]
    assert get(tag="δ") == [a] and get(tag="Δ") == [a]
    assert get(q="ärger") == [b] and get(q="ÜBER") == [b]
    assert get(tag="Lär") == []  # a tag is matched whole
    assert get(q="\\u00e4") == []  # no match on the escapes themselves
    listed = lambda **p: [  # noqa: E731
        e["id"] for e in api.get("/api/experiments", params=p).json()["items"]
    ]
    assert listed(q="δ-stud") == [exp["id"]]
    assert listed(tag="δ-studie") == [exp["id"]]
    assert listed(q="ÖLFILM") == [exp["id"]]
    assert listed(q="straßenlärm") == [exp["id"]]
    assert listed(tag="Δ") == []


def test_token_parameter_and_other_routes(api: httpx.Client) -> None:
    assert api.get("/api/runs", params={"token": "x"}).status_code == 200
    assert api.get("/api/experiments", params={"limit": 5, "typo": 1}).status_code == 422
    assert api.get("/api/experiments/1/curves", params={"x": 1}).status_code == 422


def test_pages_past_a_thousand_runs_with_the_total(api: httpx.Client) -> None:
    r = api.post(
        "/api/experiments",
        json={"name": "many", "algorithms": ["RandomPolicy"], "seeds": list(range(1500))},
    )
    assert r.status_code == 201
    seen: list[int] = []
    offset = 0
    while True:
        page = api.get(
            "/api/runs", params={"offset": offset, "limit": 1000, "sort": "-seed"}
        ).json()
        assert page["total"] == 1500
        seen += [x["seed"] for x in page["items"]]
        offset += len(page["items"])
        if offset >= page["total"]:
            break
    assert seen == list(range(1499, -1, -1))


def test_chosen_columns_carry_each_runs_settings(api: httpx.Client) -> None:
    """``columns`` adds the named settings' values to each run (null where its learner has no
    such setting); without it a run carries none; an unknown path is a 422 naming it."""
    exp = api.post(
        "/api/experiments",
        json={
            "name": "columns",
            "algorithms": ["SAGG-RIAC", "RandomPolicy"],
            "seeds": [0],
            "settings": SMALL,
            "grid": {"learner.local_noise": [0.02, 0.1]},
        },
    ).json()
    params = {
        "experiment_id": exp["id"],
        "columns": "learner.local_noise, iterations,evaluation.early,learner.local_noise",
    }
    page = api.get("/api/runs", params=params).json()
    for run in page["items"]:
        assert list(run["columns"]) == ["learner.local_noise", "iterations", "evaluation.early"]
        assert run["columns"]["iterations"] == 30
        assert run["columns"]["evaluation.early"] == [0, 10]
    noise = sorted(
        r["columns"]["learner.local_noise"] for r in page["items"] if r["algorithm"] == "SAGG-RIAC"
    )
    assert noise == [0.02, 0.1]
    plain = api.get("/api/runs", params={"experiment_id": exp["id"]}).json()
    assert all(r["columns"] == {} for r in plain["items"])
    bad = api.get("/api/runs", params={"columns": "learner.gama"})
    assert bad.status_code == 422 and "learner.gama" in bad.text, bad.text
