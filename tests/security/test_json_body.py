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

from server.http.strict_json import (
    ECHO_CHARS,
    ECHO_DEPTH,
    MAX_DEPTH,
    check_body,
    nesting_depth,
    printable,
)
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
        ("NUL", f'{{{p}: "a\\u0000b"}}', ["body", prop]),
        ("NUL in a nested value", f'{{{p}: {{"a": ["ok", "\\u0000"]}}}}', ["body", prop, "a", 1]),
        ("NUL in a nested key", f'{{{p}: [{{"k\\u0000": 1}}]}}', ["body", prop, 0, "k\x00"]),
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


# -- nesting: bounded by a scan of the raw body, a 422 at any depth ------------------------------

DEPTHS = [MAX_DEPTH - 1, MAX_DEPTH, MAX_DEPTH + 1, 500, 900, 5_000, 100_000]


def _nested(kind: str, depth: int) -> str:
    """A JSON text nesting ``depth`` arrays or objects (``[[]]`` is 2)."""
    if kind == "array":
        return "[" * depth + "]" * depth
    return '{"a": ' * (depth - 1) + "{}" + "}" * (depth - 1)


def _depth(value: object) -> int:
    level, todo = 0, [(1, value)]
    while todo:
        d, v = todo.pop()
        if isinstance(v, dict | list):
            level = max(level, d)
            todo.extend((d + 1, x) for x in (v.values() if isinstance(v, dict) else v))
    return level


@pytest.mark.parametrize("scope", ["admin", "worker"])
def test_nesting_past_the_bound_is_422_at_any_depth(
    live_server: LiveServer, admin_token: str, worker_token: str, scope: str
) -> None:
    """Every JSON route, nested 63, 64, 65, 500, 900, 5,000 and 100,000 levels deep: past
    ``MAX_DEPTH`` a 422 ``json_depth`` before the body is parsed (from some hundreds of levels a
    recursive echo of the input fails: a 500, or a reset connection); up to it the route's own
    422 (or 403 for a route the worker token may not call), whose echo of the input is a few
    levels deep. The connection stays up throughout."""
    token = admin_token if scope == "admin" else worker_token
    with httpx.Client(
        base_url=live_server.url, headers={"Authorization": f"Bearer {token}"}, timeout=60
    ) as api:
        routes = _json_routes(api.get("/openapi.json").json())
        assert len(routes) >= 8, routes
        for method, path, _ in routes:
            for kind in ("array", "object"):
                for depth in DEPTHS:
                    text = _nested(kind, depth)
                    assert nesting_depth(text.encode()) == depth
                    r = api.request(
                        method, path, content=text, headers={"Content-Type": "application/json"}
                    )
                    where = (scope, method, path, kind, depth)
                    assert r.status_code in (403, 422), (*where, r.status_code, r.text[:300])
                    if depth > MAX_DEPTH:
                        assert r.status_code == 422, where
                        (error,) = r.json()["detail"]
                        assert error["type"] == "json_depth" and error["loc"] == ["body"], where
                        assert str(depth) in error["msg"], where
                    elif r.status_code == 422:
                        for error in r.json()["detail"]:
                            assert error["type"] != "json_depth", where
                            assert _depth(error.get("input")) <= ECHO_DEPTH, where
            assert api.get("/api/health").status_code == 200


def test_the_depth_scan_skips_strings_and_escapes() -> None:
    """Brackets inside strings do not count, whatever their escapes; an unterminated string
    runs to the end; ``[[]]`` nests 2."""
    assert nesting_depth(b"[[]]") == 2 and nesting_depth(b"{}") == 1
    assert nesting_depth(b'"[[["') == nesting_depth(b"17") == 0
    assert nesting_depth(b'["' + b"[{" * 100 + b'"]') == 1
    backslash = b'"\\\\"'  # a string holding one backslash: it ends at its second quote
    assert nesting_depth(b"[" + backslash + b"[" * 100 + b'"' + b"]" * 100 + b'"]') == 101
    quote = b'"\\\\\\"'  # a backslash, then an escaped quote: the string goes on
    assert nesting_depth(b"[" + quote + b"[" * 100 + b'"]') == 1
    assert nesting_depth(b"[" * 70 + b'"' + b"]" * 70) == 70  # unterminated: the rest is text
    deep = check_body(b"[" * (MAX_DEPTH + 1) + b"]" * (MAX_DEPTH + 1))
    assert deep is not None and deep["detail"][0]["type"] == "json_depth"
    assert check_body(b"[" * MAX_DEPTH + b"]" * MAX_DEPTH) is None


def test_a_validation_error_echoes_a_bounded_input(
    live_server: LiveServer, admin_token: str
) -> None:
    """A refused value is shown back cut to ``ECHO_CHARS`` characters and a few items: a
    900 kB name is not sent back whole, nor a list of 300 lists of 300 numbers."""
    api = httpx.Client(base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"})
    r = api.post(
        "/api/experiments",
        json={"name": "n" * 900_000, "algorithms": ["IM-PB"], "seeds": list(range(5_000))},
    )
    assert r.status_code == 422, r.text[:300]
    assert len(r.content) < 10_000, len(r.content)
    (error,) = [e for e in r.json()["detail"] if e["loc"] == ["body", "name"]]
    assert error["input"].startswith("n" * ECHO_CHARS) and len(error["input"]) < ECHO_CHARS + 10
    r = api.post("/api/runs", json=[list(range(300))] * 300)
    assert r.status_code == 422 and len(r.content) < 10_000, len(r.content)
