"""The example learner plugin (examples/impb-random-goal, installed by ./dev) in the whole lab:
launched through the REST API beside a core learner, run by a real ``impb worker`` process on a
real server, its curves aggregated, its pages served; offered by the launch form's data; run by
``impb run`` from the command line."""

from __future__ import annotations

import html
import json
import math
import os
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from impb_random_goal import RANDOM_GOAL, RandomGoalSettings

from tests.helpers.live_server import ROOT, LiveServer
from tests.helpers.procs import STARTUP_S, wait_for
from tests.helpers.worker_with import impb_command

EXAMPLE = "Random-Goal"
CORE = "SAGG-RIAC"
SMALL = {
    "iterations": 300,
    "evaluation": {"early": [0, 50, 100], "every": 100, "analysis_goals": 200},
}


@pytest.fixture
def workers() -> Iterator[list[subprocess.Popen[bytes]]]:
    started: list[subprocess.Popen[bytes]] = []
    yield started
    for p in started:
        if p.poll() is None:
            p.kill()
        p.wait(timeout=10)


def _api(live: LiveServer, token: str) -> httpx.Client:
    return httpx.Client(base_url=live.url, headers={"Authorization": f"Bearer {token}"}, timeout=30)


def _finite(values: list[Any]) -> bool:
    return bool(values) and all(v is not None and math.isfinite(v) for v in values)


def test_an_experiment_of_the_example_and_a_core_learner_runs_on_a_real_worker(
    live_server: LiveServer, admin_token: str, workers: list, tmp_path: Path
) -> None:
    api = _api(live_server, admin_token)
    exp = api.post(
        "/api/experiments",
        json={"name": "plugin", "algorithms": [EXAMPLE, CORE], "seeds": [0, 1], "settings": SMALL},
    )
    assert exp.status_code == 201, exp.text
    exp = exp.json()
    log = tmp_path / "worker.log"
    with open(log, "wb") as out:
        workers.append(
            subprocess.Popen(
                [*impb_command(), "worker", "--server", live_server.url, "--idle-exit", "2"],
                cwd=ROOT,
                env={**os.environ, "IMPB_TOKEN": admin_token, "OMP_NUM_THREADS": "1"},
                stdout=out,
                stderr=subprocess.STDOUT,
            )
        )

    def finished() -> bool:
        counts = api.get(f"/api/experiments/{exp['id']}").json()["status_counts"]
        assert not set(counts) - {"queued", "running", "succeeded"}, (counts, log.read_text())
        if counts.get("succeeded") == 4:
            return True
        assert workers[0].poll() is None, log.read_text()[-3000:]
        return False

    wait_for(finished, STARTUP_S, "the experiment", every=0.2)

    curves = api.get(f"/api/experiments/{exp['id']}/curves").json()
    assert set(curves["algorithms"]) == {EXAMPLE, CORE}
    for algorithm, agg in curves["algorithms"].items():
        assert agg["runs"] == 2, algorithm
        assert _finite(agg["global"]["mean"]), algorithm
        assert all(_finite(s["mean"]) for s in agg["spaces"].values()), algorithm
    assert curves["iterations"] == [0, 50, 100, 200, 300]

    run = next(r for r in exp["runs"] if r["algorithm"] == EXAMPLE)
    for path in (f"/experiments/{exp['id']}", f"/runs/{run['id']}"):
        page = httpx.get(live_server.url + path, timeout=30)
        assert page.status_code == 200, path
        assert page.headers["content-type"].startswith("text/html")
        assert EXAMPLE in page.text, path
    stored = api.get(f"/api/runs/{run['id']}").json()
    assert stored["algorithm"] == EXAMPLE and stored["records"] == 300
    assert workers[0].wait(timeout=30) == 0


def test_the_api_schema_and_the_launch_form_offer_the_example(
    live_server: LiveServer, admin_token: str
) -> None:
    """The learner is a choice of the API's schema (the algorithm's enum), its settings are
    fields of the launch form's schema, and the form offers it with what it reads."""
    api = _api(live_server, admin_token)
    spec = api.get("/openapi.json").json()
    enums = [
        s["enum"]
        for s in _schemas(spec)
        if isinstance(s.get("enum"), list) and "SAGG-RIAC" in s["enum"]
    ]
    assert enums and all(EXAMPLE in e for e in enums), enums
    groups = api.get("/api/ui/settings-schema").json()["groups"]
    learner = {f["name"] for g in groups for f in g["fields"] if g["key"] == "learner"}
    assert {f"settings.learner.{n}" for n in RandomGoalSettings.model_fields} <= learner
    form = httpx.get(live_server.url + "/launch", timeout=30)
    assert form.status_code == 200 and f'value="{EXAMPLE}"' in form.text
    reads = json.loads(html.unescape(re.search(r'data-reads="([^"]*)"', form.text)[1]))
    assert reads[EXAMPLE] == sorted(RANDOM_GOAL.reads)


def _schemas(node: Any) -> Iterator[dict[str, Any]]:
    """Every JSON object in an OpenAPI document."""
    if isinstance(node, dict):
        yield node
        for v in node.values():
            yield from _schemas(v)
    elif isinstance(node, list):
        for v in node:
            yield from _schemas(v)


def test_impb_run_runs_the_example_from_the_command_line(tmp_path: Path) -> None:
    out, config = tmp_path / "rge", tmp_path / "config.json"
    config.write_text(json.dumps({"evaluation": {"analysis_goals": 100}}))
    done = subprocess.run(
        [sys.executable, "-m", "worker.cli", "run", "--algorithm", EXAMPLE, "--iterations", "50"]
        + ["--seed", "3", "--config", str(config), "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    settings = json.loads((out / "settings.json").read_text())
    assert settings["algorithm"] == EXAMPLE and settings["seed"] == 3
    curves = json.loads((out / "curves.json").read_text())
    assert curves["iterations"][-1] == 50 and _finite(curves["global"])
