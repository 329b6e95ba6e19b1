"""The pusher world in the whole lab, as a user meets it once ``pip install`` has run: a short
experiment launched through the REST API, run by a real ``impb worker`` process on a real server,
its curves, pages, view and "reach it" answer served; offered by the launch form and the API's
schema; launched by ``Lab``; run by ``impb run``."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from impb_pusher import PUSHER

from tests.helpers.live_server import ROOT, LiveServer
from tests.helpers.procs import STARTUP_S, wait_for
from tests.helpers.worker_with import impb_command
from worker.remote.lab import Lab

WORLD = "pusher"
ALGORITHMS = ["IM-PB", "Random-Goal"]
SMALL = {
    "world_name": WORLD,
    "iterations": 200,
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


# The world never meets the database (the lab's own suite runs both backends), so its one long
# experiment runs on SQLite alone: it is the plugin's share of the suite's time.
@pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)
def test_a_short_experiment_in_the_pusher_runs_on_a_real_worker(
    live_server: LiveServer, admin_token: str, workers: list, tmp_path: Path
) -> None:
    api = _api(live_server, admin_token)
    exp = api.post(
        "/api/experiments",
        json={"name": "pusher", "algorithms": ALGORITHMS, "seeds": [0], "settings": SMALL},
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
        if counts.get("succeeded") == len(ALGORITHMS):
            return True
        assert workers[0].poll() is None, log.read_text()[-3000:]
        return False

    wait_for(finished, STARTUP_S, "the experiment", every=0.2)

    curves = api.get(f"/api/experiments/{exp['id']}/curves").json()
    assert set(curves["algorithms"]) == set(ALGORITHMS)
    for algorithm, agg in curves["algorithms"].items():
        assert _finite(agg["global"]["mean"]), algorithm
        assert set(agg["spaces"]) == {"fingertip", "object", "push"}, algorithm
    assert curves["iterations"] == [0, 50, 100, 200]

    run = next(r for r in exp["runs"] if r["algorithm"] == "IM-PB")
    stored = api.get(f"/api/runs/{run['id']}").json()
    assert stored["world"] == WORLD and stored["records"] == 200
    assert stored["plugins"]["world"] == {"name": WORLD, "version": PUSHER.version}
    # Not CPU-independent: the attempt records the CPU it ran on.
    assert stored["cpu"]
    for path in (f"/experiments/{exp['id']}", f"/runs/{run['id']}"):
        page = httpx.get(live_server.url + path, timeout=30)
        assert page.status_code == 200, path
        assert page.headers["content-type"].startswith("text/html")
    view = httpx.get(live_server.url + f"/plugins/worlds/{WORLD}/view.js", timeout=30)
    assert view.status_code == 200 and "export function mount" in view.text
    assert view.headers["content-type"].startswith("text/javascript")
    # "Reach it": the stored entry the learner would use for a fingertip goal, with its policy
    # (rows of four joint targets) and its outcome records.
    reach = api.post(
        f"/api/runs/{run['id']}/reach", json={"space": "fingertip", "goal": [0.6, -0.6, -0.2]}
    )
    assert reach.status_code == 200, reach.text
    answer = reach.json()
    assert answer["world_name"] == WORLD
    assert len(answer["policy"]) == answer["entry"]["size"] >= 1
    assert all(len(row) == 4 for row in answer["policy"])
    assert len(answer["outcomes"]) == answer["entry"]["size"]
    assert workers[0].wait(timeout=30) == 0


def test_the_api_schema_and_the_launch_form_offer_the_world(
    live_server: LiveServer, admin_token: str
) -> None:
    api = _api(live_server, admin_token)
    plugins = api.get("/api/plugins").json()
    assert WORLD in json.dumps(plugins)
    form = httpx.get(live_server.url + "/launch", timeout=30)
    assert form.status_code == 200 and WORLD in form.text
    refused = api.post(
        "/api/experiments",
        json={
            "name": "bad",
            "algorithms": ["IM-PB"],
            "seeds": [0],
            "settings": {"world_name": WORLD, "world": {"kp": -1}},
        },
    )
    assert refused.status_code == 422 and "kp" in refused.text
    # The notebook client launches in it by name.
    lab = Lab(live_server.url, admin_token)
    queued = lab.launch("pusher from Lab", ["RandomPolicy"], 1, world=WORLD)
    assert queued.info()["plugins"]["worlds"] == {WORLD: PUSHER.version}
    queued.cancel()


def test_impb_run_runs_the_world_from_the_command_line(tmp_path: Path) -> None:
    out, config = tmp_path / "pusher", tmp_path / "config.json"
    config.write_text(json.dumps({"evaluation": {"analysis_goals": 100}}))
    done = subprocess.run(
        [sys.executable, "-m", "worker.cli", "run", "--algorithm", "SAGG-RIAC", "--world", WORLD]
        + ["--iterations", "40", "--seed", "1", "--config", str(config), "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    settings = json.loads((out / "settings.json").read_text())
    assert settings["world_name"] == WORLD
    curves = json.loads((out / "curves.json").read_text())
    assert curves["iterations"][-1] == 40 and _finite(curves["global"])
