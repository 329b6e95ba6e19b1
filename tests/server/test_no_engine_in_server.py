"""Serving the runs of every installed world, pages included, loads none of a world's engine
modules (``WorldDeclaration.engine_modules``) nor a learner's implementation in the server
process (docs/plugins.md, "Two halves").

A real ``impb serve`` (no local workers) runs in a process of its own under
``tests.helpers.modules_on_signal``, which writes the modules it has loaded when sent SIGUSR1:
the product keeps no endpoint for it. For each world the test queues an experiment of every
learner that can act in it, plays each run in this process with the real learner and world
(``worker.runner.run``) and hands its log and completion to the server through the worker API,
as a worker would; then it asks for every page, every JSON and CSV view of the runs and their
experiment, the "Reach it" answer and the world's view module, and only then reads what the
server process holds.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import numpy as np
import pytest

from bench import loopback
from tests.helpers.live_client import claim, client
from tests.helpers.procs import ROOT, STARTUP_S, wait_for
from worker import runner
from worker.plugins import registry
from worker.protocol import EpisodeBatch
from worker.settings import RunSettings

ITERATIONS = 60
EVALUATION = {"early": [0, 10, 30], "every": 30, "analysis_goals": 200}
# Query values some views need; every other parameter keeps its default.
FORMATS = ("ndjson", "csv", "npz")


@dataclass
class Served:
    """What the server answered, and the modules its process held afterwards."""

    answers: dict[str, int] = field(default_factory=dict)  # request -> status
    expected: dict[str, int] = field(default_factory=dict)  # request -> its right status
    views: dict[str, int] = field(default_factory=dict)  # the worlds' view modules -> status
    modules: set[str] = field(default_factory=set)
    runs: int = 0


def _module(implementation: str) -> str:
    return implementation.partition(":")[0]


def forbidden() -> dict[str, str]:
    """Each engine or algorithm module the server must never load, with whose it is."""
    out: dict[str, str] = {}
    for name, world in registry.worlds().items():
        for module in (*world.engine_modules, _module(world.implementation)):
            out[module] = f"world {name}"
    for name, learner in registry.learners().items():
        out[_module(learner.implementation)] = f"learner {name}"
    return out


def _serve(tmp: Path) -> tuple[subprocess.Popen[bytes], str, str, Path, Path]:
    data_dir, port = tmp / "data", loopback.free_port()
    modules, log = tmp / "modules.txt", tmp / "serve.log"
    out = open(log, "ab")  # noqa: SIM115 - the process owns it
    cmd = [sys.executable, "-m", "tests.helpers.modules_on_signal", str(modules), "serve"]
    cmd += ["--data-dir", str(data_dir), "--port", str(port), "--workers", "0"]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, env={**os.environ, "OMP_NUM_THREADS": "1"}, stdout=out, stderr=out
    )
    out.close()
    url = f"http://127.0.0.1:{port}"
    token = loopback.wait_serving(url, proc, data_dir, log, STARTUP_S)
    return proc, url, token, modules, log


@dataclass(frozen=True)
class Played:
    """A run played in this process: its settings, the batches it sent and its output."""

    settings: RunSettings
    batches: list[EpisodeBatch]
    out: runner.RunOutput


def _play(api: httpx.Client, run_id: int) -> Played:
    """Run ``run_id``'s settings here with its real learner and world (before any claim, so no
    lease runs out while this process compiles the kernels)."""
    settings = RunSettings.model_validate(api.get(f"/api/runs/{run_id}").json()["settings"])
    batches: list[EpisodeBatch] = []
    out = runner.run(settings, on_batch=batches.append, batch_size=25)
    return Played(settings, batches, out)


def _hand_in(api: httpx.Client, played: dict[int, Played]) -> None:
    """Claim the next run as a worker would and send its log, its worker log and completion."""
    a = claim(api)
    run = played[int(a["run_id"])]
    assert RunSettings.model_validate(a["settings"]) == run.settings
    lease = {"X-Lease-Id": a["lease_id"], "Content-Type": "application/octet-stream"}
    for seq, batch in enumerate(run.batches):
        up = api.put(
            f"/api/worker/runs/{a['run_id']}/episodes/{seq}",
            content=batch.to_bytes(),
            headers=lease,
        )
        assert up.status_code == 200, up.text
    text = f"run {a['run_id']}: {run.out.iterations_done} iterations\n"
    put = api.put(
        f"/api/worker/runs/{a['run_id']}/log", json={"lease_id": a["lease_id"], "text": text}
    )
    assert put.status_code == 200, put.text
    done = api.post(
        f"/api/worker/runs/{a['run_id']}/complete",
        json={
            "lease_id": a["lease_id"],
            "iterations_done": run.out.iterations_done,
            "seconds": run.out.seconds,
            "curves": run.out.curves,
            "analysis": run.out.analysis,
            "regions": run.out.regions,
        },
    )
    assert done.status_code == 200, done.text


def _views(api: httpx.Client) -> list[str]:
    """Every GET route of the API a reader calls (not the worker's), as templates."""
    spec = api.get("/openapi.json")
    spec.raise_for_status()
    out = []
    for path, methods in spec.json()["paths"].items():
        op = methods.get("get")
        if op is None or path.startswith("/api/worker/"):
            continue
        params = op.get("parameters", [])
        names = {p["name"] for p in params if p["in"] == "path"}
        required = [p for p in params if p["in"] == "query" and p.get("required")]
        if names <= {"run_id", "experiment_id"} and not required:
            out.append(path)
    return out


def _requests(
    views: list[str], experiment: int, runs: dict[int, EpisodeBatch], space: str
) -> Iterator[str]:
    run_ids = ",".join(map(str, runs))
    yield from ("/", "/runs", "/launch", "/docs", "/redoc", f"/experiments/{experiment}")
    yield from (f"/compare?runs={run_ids}", f"/compare?experiments={experiment}")
    for path in views:
        if "{run_id}" in path:
            for run in runs:
                url = path.replace("{run_id}", str(run))
                if url.endswith("/episodes"):
                    yield from (f"{url}?format={f}" for f in FORMATS)
                elif url.endswith("/scatter"):
                    yield f"{url}?space={space}"
                else:
                    yield url
        elif "{experiment_id}" in path:
            yield path.replace("{experiment_id}", str(experiment))
        elif path == "/api/compare":
            yield from (f"{path}?runs={run_ids}", f"{path}?experiments={experiment}")
        else:
            yield path
    for run in runs:
        yield f"/runs/{run}"
    yield f"/api/runs?experiment_id={experiment}"


def _reach(api: httpx.Client, run: int, log: EpisodeBatch, world_name: str) -> tuple[str, int]:
    """ "Reach it" for the middle of a space the run reached (it has an entry to answer with)."""
    world = registry.world(world_name)
    settings = RunSettings.model_validate(api.get(f"/api/runs/{run}").json()["settings"])
    for sp in world.shape(settings.world).spaces:
        if not np.isnan(log.outcomes[:, sp.offset]).all():
            goal = [(lo + hi) / 2 for lo, hi in zip(sp.lo, sp.hi, strict=True)]
            r = api.post(f"/api/runs/{run}/reach", json={"space": sp.name, "goal": goal})
            return f"POST /api/runs/{run}/reach {sp.name}", r.status_code
    raise AssertionError(f"run {run} reached no space")


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Served]:
    proc, url, token, modules, log = _serve(tmp_path_factory.mktemp("no-engine"))
    got = Served()
    try:
        with client(url, token) as api:
            views = _views(api)
            for name, world in registry.worlds().items():
                algorithms = [
                    n for n, d in registry.learners().items() if d.needs <= world.features
                ]
                exp = api.post(
                    "/api/experiments",
                    json={
                        "name": f"every learner in {name}",
                        "algorithms": algorithms,
                        "seeds": [0],
                        "settings": {
                            "iterations": ITERATIONS,
                            "world_name": name,
                            "evaluation": EVALUATION,
                        },
                    },
                )
                assert exp.status_code == 201, exp.text
                listed = api.get("/api/runs", params={"experiment_id": exp.json()["id"]}).json()
                played = {r["id"]: _play(api, r["id"]) for r in listed["items"]}
                assert len(played) == len(algorithms)
                for _ in played:
                    _hand_in(api, played)
                runs = {i: EpisodeBatch.concatenate(p.batches) for i, p in played.items()}
                got.runs += len(runs)
                first = world.shape(world.settings()).spaces[0].name
                for request in _requests(views, exp.json()["id"], runs, first):
                    # A world that declares no claims check has none to serve: 404, as the
                    # route says (and it must still not load an engine to say so).
                    none = request.endswith("/claims") and world.claims is None
                    got.answers[request] = api.get(request).status_code
                    got.expected[request] = 404 if none else 200
                for run, batch in runs.items():
                    what, status = _reach(api, run, batch, name)
                    got.answers[what] = status
                if world.view is not None:
                    view = f"/plugins/worlds/{name}/view.js"
                    got.views[view] = api.get(view).status_code
        proc.send_signal(signal.SIGUSR1)
        wait_for(modules.exists, 30, "the server's list of its modules")
        got.modules = set(modules.read_text().split())
        yield got
    finally:
        loopback.stop(proc)
        if proc.returncode not in (0, None):
            print(log.read_text()[-4000:])


def test_every_page_and_view_of_every_worlds_runs_answers(served: Served) -> None:
    """The requests below are the ones the isolation is checked on: each must have been served,
    and the list read from the server process must be that process's (its app and registry)."""
    assert served.runs >= len(registry.worlds())
    assert len(served.answers) > 20
    assert {k: v for k, v in served.answers.items() if v != served.expected.get(k, 200)} == {}
    assert {"server.app", "webui.pages", "worker.plugins.registry"} <= served.modules


def test_serving_every_worlds_runs_loads_no_engine_or_learner_module(served: Served) -> None:
    loaded = {m: whose for m, whose in forbidden().items() if m in served.modules}
    unserved = {v: status for v, status in served.views.items() if status != 200}
    assert (loaded, unserved) == ({}, {})
