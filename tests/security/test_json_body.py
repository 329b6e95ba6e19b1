"""Non-finite numbers and invalid unicode in a JSON body: 422 naming the field, never a 500, and
the connection stays up. Over every route that takes a JSON body, read from the app's OpenAPI
document (a new route is covered without editing this test). A real uvicorn on loopback.
"""

from __future__ import annotations

import json
import re
from typing import Any

import httpx
import pytest

from server.strict_json import check_body, printable
from tests.helpers.live_server import LiveServer


def _json_routes(doc: dict[str, Any]) -> list[tuple[str, str, str]]:
    """(method, concrete path, a top-level property of the body) of each JSON-bodied route."""
    out = []
    schemas = doc.get("components", {}).get("schemas", {})
    for path, item in doc["paths"].items():
        for method, op in item.items():
            content = op.get("requestBody", {}).get("content", {})
            if "application/json" not in content:
                continue
            schema = content["application/json"]["schema"]
            if "$ref" in schema:
                schema = schemas[schema["$ref"].rsplit("/", 1)[1]]
            props = sorted(schema.get("properties", {})) or ["value"]
            prop = (schema.get("required") or props)[0]
            out.append((method.upper(), re.sub(r"\{[^}]+\}", "1", path), prop))
    return out


# Raw JSON texts (the literals are not JSON; Python's parser takes them) and the loc expected.
def _cases(prop: str) -> list[tuple[str, str, list[Any]]]:
    p = json.dumps(prop)
    return [
        ("NaN", f"{{{p}: NaN}}", ["body", prop]),
        ("Infinity nested", f'{{{p}: {{"a": [1, 2, Infinity]}}}}', ["body", prop, "a", 2]),
        ("-Infinity", f"{{{p}: [-Infinity]}}", ["body", prop, 0]),
        ("a number overflowing to inf", f'{{{p}: {{"b": -1E+999}}}}', ["body", prop, "b"]),
        ("lone surrogate", f'{{{p}: "x\\ud800y"}}', ["body", prop]),
        ("low surrogate in a list", f'{{{p}: ["ok", "\\uDC00"]}}', ["body", prop, 1]),
        ("surrogate key", f'{{{p}: {{"\\ud83d": 1}}}}', ["body", prop, "\\ud83d"]),
    ]


def test_every_json_route_answers_422_naming_the_field(
    live_server: LiveServer, admin_token: str
) -> None:
    with httpx.Client(
        base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"}, timeout=30
    ) as api:
        doc = api.get("/openapi.json").json()
        routes = _json_routes(doc)
        assert len(routes) >= 8, routes  # runs, experiments, reach, the worker API
        for method, path, prop in routes:
            for name, text, loc in _cases(prop):
                r = api.request(
                    method, path, content=text, headers={"Content-Type": "application/json"}
                )
                assert r.status_code == 422, (method, path, name, r.status_code, r.text)
                body = r.json()
                assert body["detail"][0]["loc"] == loc, (method, path, name, body)
                assert body["code"] == "invalid"
            # Bytes that are not UTF-8 under another content type (FastAPI's 422 echoes them).
            for kind in ("text/plain", "application/octet-stream", "application/json"):
                r = api.request(method, path, content=b"\xff\xfe{", headers={"Content-Type": kind})
                assert r.status_code == 422, (method, path, kind, r.status_code, r.text)
            # The connection survived every refusal: the same client still gets answers.
            assert api.get("/api/health").status_code == 200


def test_a_valid_body_with_a_surrogate_pair_and_big_numbers_still_passes(
    live_server: LiveServer, admin_token: str
) -> None:
    """Only what JSON cannot carry is refused: a proper pair (an emoji) and 1e308 are fine."""
    api = httpx.Client(base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"})
    text = (
        '{"name": "run \\ud83d\\ude00", "algorithms": ["IM-PB"], "seeds": [0],'
        ' "settings": {"iterations": 5, "learner": {"explore_slope": 1e308}}}'
    )
    r = api.post("/api/experiments", content=text, headers={"Content-Type": "application/json"})
    assert r.status_code == 201, r.text
    assert r.json()["name"] == "run \U0001f600"


def test_infinity_in_settings_is_refused_not_stored_as_null(
    live_server: LiveServer, admin_token: str
) -> None:
    """``learner.gamma: Infinity`` was accepted (201), stored as null, and failed the run."""
    api = httpx.Client(base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"})
    for text in (
        '{"settings": {"algorithm": "IM-PB", "learner": {"gamma": Infinity}}}',
        '{"settings": {"algorithm": "IM-PB", "learner": {"gamma": "Infinity"}}}',
        '{"settings": {"algorithm": "IM-PB", "iterations": true}}',
    ):
        r = api.post("/api/runs", content=text, headers={"Content-Type": "application/json"})
        assert r.status_code == 422, (text, r.text)
        locs = [e["loc"] for e in r.json()["detail"]]
        assert any(loc[-1] in ("gamma", "iterations") for loc in locs), locs
    assert api.get("/api/runs").json()["total"] == 0


def test_a_body_that_is_not_utf8_is_422() -> None:
    err = check_body(b'{"name": "\xff"}')
    assert err is not None and err["detail"][0]["loc"] == ["body"]
    assert check_body(b'{"a": 1.5, "b": [null, "\\u00e9"]}') is None
    assert check_body(b"{not json") is None  # left to FastAPI's own 422 (with the position)


def test_a_body_nested_too_deeply_is_422_not_500(live_server: LiveServer, admin_token: str) -> None:
    api = httpx.Client(base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"})
    for path in ("/api/runs", "/api/worker/claim"):
        r = api.post(path, content=b"[" * 100_000, headers={"Content-Type": "application/json"})
        assert r.status_code == 422, (path, r.status_code, r.text)
    assert api.get("/api/health").status_code == 200


def test_printable_makes_any_error_detail_encodable() -> None:
    weird = {"\ud800": [float("nan"), float("inf"), "a\udfffb", (1, -float("inf"))]}
    out = printable(weird)
    json.dumps(out, allow_nan=False).encode("utf-8")  # neither raises
    assert out == {"\\ud800": ["nan", "inf", "a\\udfffb", [1, "-inf"]]}


@pytest.mark.parametrize(
    "query", ["limit=nan", "limit=inf", "offset=%ED%A0%80", "experiment_id=1e400"]
)
def test_odd_query_values_are_422_not_500(
    live_server: LiveServer, admin_token: str, query: str
) -> None:
    api = httpx.Client(base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"})
    r = api.get(f"/api/runs?{query}")
    assert r.status_code == 422, (query, r.status_code, r.text)
