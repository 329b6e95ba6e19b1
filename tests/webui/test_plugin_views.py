"""``GET /plugins/worlds/{name}/view.js``: a world's dashboard view, read from its package and
served as JavaScript under the CSP (the app in-process, a SQLite file)."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from importlib import resources
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from server.app import create_app, open_database
from server.http.headers import CSP
from server.settings import Settings
from worker.plugins import WorldDeclaration, registry
from worker.world.declaration import ARM

ARM_VIEW = resources.files("worker.world").joinpath("view/arm-view.js").read_bytes()


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    settings = Settings(data_dir=tmp_path)
    db = open_database(settings)
    with TestClient(create_app(settings, db)) as c:
        yield c
    db.dispose()


def test_the_arm_view_is_served_as_a_module_under_the_policy(client: TestClient) -> None:
    r = client.get("/plugins/worlds/arm/view.js")  # no login: code, like /static, not data
    assert r.status_code == 200
    assert r.content == ARM_VIEW and b"export function mount" in r.content
    assert r.headers["content-type"].startswith("text/javascript")
    assert r.headers["content-security-policy"] == CSP
    assert r.headers["x-content-type-options"] == "nosniff"
    assert r.headers["cache-control"] == "no-cache"
    etag = r.headers["etag"]
    again = client.get("/plugins/worlds/arm/view.js", headers={"If-None-Match": etag})
    assert again.status_code == 304 and again.content == b"" and again.headers["etag"] == etag
    stale = client.get("/plugins/worlds/arm/view.js", headers={"If-None-Match": '"other"'})
    assert stale.status_code == 200 and stale.content == ARM_VIEW
    head = client.head("/plugins/worlds/arm/view.js")
    assert head.status_code == 200 and head.content == b""


def test_an_unknown_world_or_one_without_a_view_is_404(
    client: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    for path in ("/plugins/worlds/nope/view.js", "/plugins/worlds/%2e%2e/view.js"):
        r = client.get(path)
        assert r.status_code == 404 and r.headers["content-type"].startswith("application/json")
    # Two more installed worlds: one declaring no view, one naming a file its package lacks.
    declared = {
        "arm": ARM,
        "bare": dataclasses.replace(ARM, name="bare", view=None),
        "lost": dataclasses.replace(ARM, name="lost", view="worker.world:view/lost.js"),
    }

    def world(name: str) -> WorldDeclaration:
        if name not in declared:
            raise registry.UnknownPluginError(name)
        return declared[name]

    monkeypatch.setattr(registry, "world", world)
    assert client.get("/plugins/worlds/bare/view.js").status_code == 404
    lost = client.get("/plugins/worlds/lost/view.js")
    assert lost.status_code == 404 and "cannot be read" in lost.json()["detail"]
    assert client.get("/plugins/worlds/arm/view.js").status_code == 200
