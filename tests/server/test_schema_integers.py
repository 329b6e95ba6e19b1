"""Every integer the API takes refuses a number with a decimal point (``5.9``, and ``5.0``
alike: JSON writes an integer without one): each integer field of each request model, found by
walking the models of the app's routes (a new model or field is covered by itself), and over a
real server the path and query integers and a heartbeat's iteration (a checkpoint's iteration:
``tests/server/test_checkpoints.py``)."""

from __future__ import annotations

import types
from collections.abc import Iterator
from typing import Annotated, Any, Union, get_args, get_origin

import pydantic
import pytest
from fastapi.routing import APIRoute

from server.app import create_app
from server.settings import Settings
from tests.helpers.live_client import claim, client
from tests.helpers.live_server import LiveServer
from worker.settings import PluginSection


def _request_models() -> list[type[pydantic.BaseModel]]:
    """The body models of every route (FastAPI >= 0.16x keeps an included router as one entry
    with its ``original_router``: walked)."""
    models: list[type[pydantic.BaseModel]] = []

    def walk(routes: list[Any]) -> None:
        for route in routes:
            inner = getattr(route, "original_router", None)
            if inner is not None:
                walk(inner.routes)
            elif isinstance(route, APIRoute):
                for param in route.dependant.body_params:
                    models.extend(_models_in(param.field_info.annotation))

    walk(create_app(Settings(database_url="sqlite://")).routes)
    return list(dict.fromkeys(models))


def _models_in(tp: Any) -> Iterator[type[pydantic.BaseModel]]:
    if isinstance(tp, type) and issubclass(tp, pydantic.BaseModel):
        yield tp
    for arg in get_args(tp):
        yield from _models_in(arg)


def _int_paths(tp: Any, seen: frozenset[type] = frozenset()) -> Iterator[tuple[Any, ...]]:
    """The paths (field names, ``0`` for a list item, ``"k"`` for a dict value) of every
    integer below type ``tp``; a path's value is built by ``_at``."""
    origin = get_origin(tp)
    if origin is Annotated:
        yield from _int_paths(get_args(tp)[0], seen)
    elif origin in (Union, types.UnionType):
        for arg in get_args(tp):
            yield from _int_paths(arg, seen)
    elif origin in (list, tuple, set, frozenset):
        for arg in get_args(tp):
            if arg is not Ellipsis:
                yield from ((0, *p) for p in _int_paths(arg, seen))
    elif origin is dict:
        yield from (("k", *p) for p in _int_paths(get_args(tp)[1], seen))
    elif isinstance(tp, type) and issubclass(tp, pydantic.BaseModel) and tp not in seen:
        for name, info in tp.model_fields.items():
            key = info.alias or name
            # A plugin's section (``learner``, ``world``): every installed plugin's own model.
            sections = [m for m in info.metadata if isinstance(m, PluginSection)]
            inner = [m for s in sections for m in s.models()] or [info.annotation]
            for annotation in inner:
                yield from ((key, *p) for p in _int_paths(annotation, seen | {tp}))
    elif tp is int:
        yield ()


def _at(path: tuple[Any, ...], value: float) -> Any:
    for step in reversed(path):
        value = [value] if step == 0 else {step: value}  # type: ignore[assignment]
    return value


CASES = [(model, path) for model in _request_models() for path in dict.fromkeys(_int_paths(model))]


def test_the_walk_finds_the_integers() -> None:
    found = {(m.__name__, p) for m, p in CASES}
    assert ("HeartbeatRequest", ("iteration",)) in found
    assert ("CompleteRequest", ("curves", "iterations", 0)) in found
    assert ("ExperimentCreate", ("settings", "learner", "neighbours")) in found
    assert ("RunCreate", ("settings", "evaluation", "early", 0)) in found
    assert ("TokenCreate", ("expires_in_seconds",)) in found
    assert len(CASES) >= 30, len(CASES)


@pytest.mark.parametrize("value", [5.9, 5.0])
@pytest.mark.parametrize(("model", "path"), CASES, ids=lambda x: getattr(x, "__name__", str(x)))
def test_every_integer_of_every_request_model_refuses_a_decimal_point(
    model: type[pydantic.BaseModel], path: tuple[Any, ...], value: float
) -> None:
    with pytest.raises(pydantic.ValidationError) as err:
        model.model_validate(_at(path, value))
    locs = [e["loc"] for e in err.value.errors()]
    assert tuple(path) in locs, (model.__name__, path, locs)


def test_integer_strings_still_pass_and_floats_still_do_where_floats_belong() -> None:
    from server.schemas.experiments import ExperimentCreate

    got = ExperimentCreate.model_validate(
        {"name": "x", "algorithms": ["IM-PB"], "seeds": ["3"], "settings": {"iterations": "40"}}
    )
    assert got.seeds == [3] and got.settings.iterations == 40
    got = ExperimentCreate.model_validate(
        {"name": "x", "algorithms": ["IM-PB"], "seeds": [3], "settings": {"learner": {"gamma": 2}}}
    )
    assert got.settings.learner.gamma == 2.0


def test_decimal_points_are_refused_over_the_wire(
    live_server: LiveServer, admin_token: str, worker_token: str
) -> None:
    admin, worker = client(live_server.url, admin_token), client(live_server.url, worker_token)
    for url, loc in (
        ("/api/runs?limit=5.0", ["query", "limit"]),
        ("/api/runs?offset=1.5", ["query", "offset"]),
        ("/api/runs/1.0", ["path", "run_id"]),
        ("/api/experiments/2.0/progress", ["path", "experiment_id"]),
    ):
        r = admin.get(url)
        assert r.status_code == 422 and r.json()["detail"][0]["loc"] == loc, (url, r.text)
    settings = {"algorithm": "RandomPolicy", "iterations": 5, "evaluation": {"analysis_goals": 0}}
    r = admin.post("/api/runs", json={"settings": {**settings, "iterations": 5.0}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][-1] == "iterations", r.text
    assert admin.post("/api/runs", json={"settings": settings}).status_code == 201
    a = claim(worker, "w")
    beat = f"/api/worker/runs/{a['run_id']}/heartbeat"
    for iteration in (2.9, 2.0):
        r = worker.post(beat, json={"lease_id": a["lease_id"], "iteration": iteration})
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["loc"] == ["body", "iteration"], r.text
    assert admin.get(f"/api/runs/{a['run_id']}").json()["progress"]["iteration"] == 0
    r = worker.put(
        f"/api/worker/runs/{a['run_id']}/episodes/0.0",
        content=b"x",
        headers={"X-Lease-Id": a["lease_id"], "Content-Type": "application/octet-stream"},
    )
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["path", "seq"], r.text
