"""What the server says of its plugins, on a live server with a test world and learner
registered in its process (``tests.helpers.registered_plugins``): ``GET /api/plugins`` and
``Lab.plugins()``, the launch form's schema, a sweep of another world, and the claims, which
only an experiment of a world declaring them (the arm) has."""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest

from tests.helpers import registered_plugins as test_plugins
from tests.helpers.live_server import LiveServer
from worker.learners.declarations import ALGORITHMS
from worker.plugins import registry
from worker.remote.lab import Lab, LabError
from worker.world.config import WorldConfig
from worker.world.declaration import arm_shape


@pytest.fixture
def api(
    live_server: LiveServer, admin_token: str, monkeypatch: pytest.MonkeyPatch
) -> Iterator[httpx.Client]:
    with (
        test_plugins.in_this_process(monkeypatch, broken=True),
        httpx.Client(
            base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"}
        ) as c,
    ):
        yield c


def test_the_plugins_route_lists_every_installed_world_and_learner(
    api: httpx.Client, live_server: LiveServer, admin_token: str
) -> None:
    got = api.get("/api/plugins").json()
    worlds = {w["name"]: w for w in got["worlds"]}
    learners = {lr["name"]: lr for lr in got["learners"]}
    assert list(worlds) == test_plugins.worlds_with_the_tests()  # the declared order
    # The paper's four first (their declared order), then every other installed one (the
    # example plugin where ./dev installed it) and the test's, in the registry's order.
    assert list(learners) == list(registry.learners())
    assert list(learners)[:4] == list(ALGORITHMS) and test_plugins.LEARNER_NAME in learners
    arm, plane = worlds["arm"], worlds[test_plugins.WORLD_NAME]
    assert arm["has_claims"] and arm["has_view"] and not plane["has_claims"]
    assert not plane["has_view"]
    assert arm["shape"] == arm_shape(WorldConfig()).to_dict()
    assert plane["shape"]["spaces"][0]["name"] == "Point" and plane["version"] == "0.3"
    assert arm["features"] == ["procedures", "sequences"] and plane["features"] == []
    assert "floor" in arm["settings_schema"]["properties"]
    assert set(plane["settings_schema"]["properties"]) == {"width"}
    mine = learners[test_plugins.LEARNER_NAME]
    assert mine["version"] == "0.7" and mine["colour"] is None
    assert mine["reads"] == ["gamma", "temperature"] and mine["needs"] == []
    assert mine["record_fields"] == [
        {
            "name": "temperature",
            "dtype": "float64",
            "tail": [],
            "description": "the draw's temperature",
        }
    ]
    assert set(mine["settings_schema"]["properties"]) == {"gamma", "temperature"}
    assert learners["IM-PB"]["colour"] == "#1f5fbf"
    assert learners["IM-PB"]["needs"] == ["procedures", "sequences"]
    assert "cost_procedure" in learners["IM-PB"]["reads"]
    assert "cost_procedure" not in learners["SAGG-RIAC"]["reads"]
    # An entry point that does not load is reported, not fatal.
    assert len(got["broken"]) == 1 and "Missing" in got["broken"][0]
    assert "ModuleNotFoundError" in got["broken"][0]
    # Lab: the same answer as data; no token, no answer.
    with Lab(live_server.url, admin_token) as lab:
        assert lab.plugins() == got
    assert httpx.get(f"{live_server.url}/api/plugins").status_code == 401


def test_the_form_schema_holds_every_learners_fields_with_who_reads_them(
    api: httpx.Client,
) -> None:
    schema = api.get("/api/ui/settings-schema").json()
    fields = {f["name"]: f for g in schema["groups"] for f in g["fields"]}
    temperature = fields["settings.learner.temperature"]
    assert temperature["learners"] == [test_plugins.LEARNER_NAME]
    assert temperature["read_by"] == [test_plugins.LEARNER_NAME]
    assert fields["settings.learner.cost_procedure"]["read_by"] == ["IM-PB"]
    having_gamma = {n for n, d in registry.learners().items() if "gamma" in d.settings.model_fields}
    assert {*ALGORITHMS, test_plugins.LEARNER_NAME} <= having_gamma
    assert set(fields["settings.learner.gamma"]["learners"]) == having_gamma
    assert fields["settings.world.width"]["worlds"] == [test_plugins.WORLD_NAME]
    assert fields["settings.world.floor"]["worlds"] == ["arm"]
    world = fields["settings.world_name"]  # more than one world installed: a choice
    assert world["kind"] == "choice" and world["default"] == "arm"
    assert [o["value"] for o in world["options"]] == test_plugins.worlds_with_the_tests()
    assert [lr["name"] for lr in schema["learners"]] == list(registry.learners())
    # Why the form sends a learner field only for the algorithms having it: the server refuses
    # a setting none of the sweep's algorithms has.
    r = api.post(
        "/api/experiments",
        json={
            "name": "t",
            "algorithms": ["IM-PB"],
            "seeds": [0],
            "settings": {"learner": {"temperature": 0.7}},
        },
    )
    assert r.status_code == 422 and "temperature" in r.text


def test_claims_only_for_an_experiment_of_a_world_declaring_them(
    api: httpx.Client, live_server: LiveServer, admin_token: str
) -> None:
    with Lab(live_server.url, admin_token) as lab:
        other = lab.launch(
            "plane",
            [test_plugins.LEARNER_NAME],
            seeds=1,
            world=test_plugins.WORLD_NAME,
            settings={
                "iterations": 20,
                "learner": {"temperature": 0.9},
                # The sweep's shared settings carry the evaluation's defaults, the arm's spaces.
                "evaluation": {"analysis_spaces": [0]},
            },
        )
        arm = lab.launch("arm", ["IM-PB", "SAGG-RIAC"], seeds=1, settings={"iterations": 20})
        info = other.info()
        assert info["settings"]["world_name"] == test_plugins.WORLD_NAME
        assert info["algorithms"] == [test_plugins.LEARNER_NAME]
        with pytest.raises(LabError) as refused:
            lab.launch("nope", ["No-Such-Learner"], seeds=1)
        assert test_plugins.LEARNER_NAME in str(refused.value)  # the installed ones named
        with pytest.raises(LabError) as needs:  # IM-PB needs what the plane does not offer
            lab.launch(
                "needs",
                ["IM-PB"],
                seeds=1,
                world=test_plugins.WORLD_NAME,
                settings={"evaluation": {"analysis_spaces": [0]}},
            )
        assert "procedures" in str(needs.value)
    r = api.get(f"/api/experiments/{other.id}/claims")
    assert r.status_code == 404 and r.json()["code"] == "not_found"
    assert test_plugins.WORLD_NAME in r.json()["detail"]
    ok = api.get(f"/api/experiments/{arm.id}/claims")
    assert ok.status_code == 200 and ok.json()["cells"] == []  # nothing finished yet
    assert api.get("/api/experiments/999999/claims").status_code == 404
