"""Runs stored before a settings check existed (here: an undamped DMP, ``world.D = 0``, valid
until the stability bound) stay readable, and the dashboard's routes that rebuild the run's world
answer 409 with the reason in one line instead of a 500."""

from __future__ import annotations

import httpx

from server.stores import runs as store
from tests.helpers.live_server import LiveServer
from worker.learners.config import LearnerConfig
from worker.settings import EvaluationConfig, RunSettings
from worker.world.config import WorldConfig


def test_a_run_whose_stored_settings_are_now_refused_is_409_not_500(
    live_server: LiveServer, admin_token: str
) -> None:
    old = RunSettings.model_construct(
        algorithm="IM-PB",
        seed=0,
        iterations=5,
        learner=LearnerConfig(),
        world=WorldConfig.model_construct(**{**WorldConfig().model_dump(), "D": 0.0}),
        evaluation=EvaluationConfig(),
    )
    run = store.create_run(live_server.db, old, None, 1)
    api = httpx.Client(base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"})
    assert api.get(f"/api/runs/{run.id}").json()["settings"]["world"]["D"] == 0.0  # still there
    for r in (
        api.get(f"/api/runs/{run.id}/choices"),
        api.get(f"/api/runs/{run.id}/scatter", params={"space": "Omega0"}),
        api.post(f"/api/runs/{run.id}/reach", json={"space": "Omega0", "goal": [0.1, 0.1, 0.0]}),
    ):
        assert r.status_code == 409, (r.request.url, r.status_code, r.text)
        detail = r.json()["detail"]
        assert (
            detail.startswith(f"run {run.id}: its stored settings: world:") and "\n" not in detail
        )
    # The episode exports read the policy width off the log when the settings are refused.
    csv_export = api.get(f"/api/runs/{run.id}/episodes", params={"format": "csv"})
    assert csv_export.status_code == 200, csv_export.text
    assert csv_export.text.splitlines()[0].count(",p12,") == 1
