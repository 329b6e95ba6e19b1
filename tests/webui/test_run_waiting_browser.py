"""The run page in Chromium: a queued run no connected worker can take shows why, and the run's
plugins with their versions."""

from __future__ import annotations

from typing import Any

from sqlalchemy import update

from server.app import open_database
from server.db.models import Run
from server.settings import Settings
from tests.helpers.browser import Server


def _record_version(server: Server, run_id: int, version: str) -> None:
    """The run's learner version set in the server's own database (a version no worker has)."""
    settings = Settings.from_env(data_dir=server.data_dir, auto_upgrade=False)
    db = open_database(settings)
    try:
        with db.transaction() as s:
            s.execute(update(Run).where(Run.id == run_id).values(learner_version=version))
    finally:
        db.dispose()


def test_a_waiting_run_says_why_on_its_page(page: Any, server: Server) -> None:
    with server.api() as api:
        body = {"settings": {"algorithm": "RandomPolicy", "iterations": 1_000_000}}
        run_id = api.post("/api/runs", json=body).json()["id"]
        # Cancelled first, so that no worker holds it while its recorded version changes.
        api.post(f"/api/runs/{run_id}/cancel").raise_for_status()
        _record_version(server, run_id, "0.9")
        api.post(f"/api/runs/{run_id}/requeue").raise_for_status()
        reason = api.get(f"/api/runs/{run_id}").json()["waiting_reason"]
    assert reason is not None  # no worker has RandomPolicy 0.9 (or none is connected)
    page.goto(f"{server.url}/runs/{run_id}")
    line = page.locator("#run-waiting")
    line.wait_for()
    assert line.inner_text() == f"Waiting: {reason}."
    facts = page.locator("#run-facts").inner_text()
    assert "learner RandomPolicy 0.9" in facts and "world arm 1.0" in facts
    assert page.locator("#run-resume-note").is_hidden()
