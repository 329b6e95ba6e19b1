"""Runs record their plugins' versions and are handed only to workers that have them; a run no
connected worker can take says why; a world whose results differ by CPU resumes only on the CPU
its kept log was made on (a real database: SQLite, and PostgreSQL when configured)."""

from __future__ import annotations

import dataclasses

import pytest
from sqlalchemy import update

from bench.synthetic import records
from server.db.models import Run
from server.db.session import Database
from server.schemas.experiments import ExperimentCreate, ExperimentExtend
from server.schemas.runs import RunDetail
from server.stores import episodes, queue, run_waiting
from server.stores import runs as store
from tests.helpers.plugins import registered
from worker.plugins import registry
from worker.protocol import EpisodeBatch
from worker.settings import RunSettings
from worker.world.declaration import ARM

WINDOW = 30.0


def _run(db: Database, algorithm: str, seed: int = 0, iterations: int = 5) -> int:
    settings = RunSettings(algorithm=algorithm, seed=seed, iterations=iterations)
    return store.create_run(db, settings, None, 3).id


def _without(*names: str) -> dict[str, dict[str, str]]:
    have = registry.installed()
    return {kind: {n: v for n, v in have[kind].items() if n not in names} for kind in have}


def _at(name: str, version: str) -> dict[str, dict[str, str]]:
    have = registry.installed()
    return {
        kind: {n: (version if n == name else v) for n, v in have[kind].items()} for kind in have
    }


def _reason(db: Database, run_id: int) -> str | None:
    return run_waiting.reasons(db, [store.read_run(db, run_id)], WINDOW)[run_id]


def test_a_run_records_its_world_and_its_plugins_versions(db: Database) -> None:
    run = store.read_run(db, _run(db, "SAGG-RIAC"))
    assert (run.world, run.world_version, run.learner_version) == (
        "arm",
        registry.world("arm").version,
        registry.learner("SAGG-RIAC").version,
    )
    public = RunDetail.of(run).model_dump()
    assert public["world"] == "arm"
    assert public["plugins"] == {
        "world": {"name": "arm", "version": ARM.version},
        "learner": {"name": "SAGG-RIAC", "version": registry.learner("SAGG-RIAC").version},
    }


def test_a_worker_lacking_the_learner_never_claims_its_run_but_claims_the_other(
    db: Database,
) -> None:
    first = _run(db, "IM-PB")  # queued first: the oldest
    second = _run(db, "RandomPolicy")
    lacking = _without("IM-PB")
    got = queue.claim(db, "no-impb", 60, plugins=lacking)
    assert got is not None and got.run_id == second
    assert queue.claim(db, "no-impb", 60, plugins=lacking) is None
    run = store.read_run(db, first)
    assert (run.status, run.attempts, run.worker) == ("queued", 0, None)
    assert _reason(db, first) == "no connected worker has learner IM-PB at 1.0"
    full = queue.claim(db, "full", 60, plugins=registry.installed())
    assert full is not None and full.run_id == first
    assert _reason(db, first) is None  # running: it waits on nothing


def test_a_worker_with_another_version_never_claims(db: Database) -> None:
    run_id = _run(db, "IM-PB")
    assert queue.claim(db, "newer", 60, plugins=_at("IM-PB", "2.0")) is None
    assert queue.claim(db, "other-arm", 60, plugins=_at("arm", "1.1")) is None
    assert store.read_run(db, run_id).status == "queued"
    assert _reason(db, run_id) == (
        "no connected worker has both world arm at 1.0 and learner IM-PB at 1.0"
    )
    got = queue.claim(db, "exact", 60, plugins=registry.installed())
    assert got is not None and got.run_id == run_id


def test_the_waiting_reason_names_what_the_connected_workers_lack(db: Database) -> None:
    run_id = _run(db, "IM-PB")
    assert _reason(db, run_id) == (
        f"no worker is connected (none claimed or reported in the last {WINDOW:g} s)"
    )
    newer = _at("IM-PB", "2.0")
    newer["worlds"] = {"arm": "2.0"}
    assert queue.claim(db, "newer", 60, plugins=newer) is None
    assert _reason(db, run_id) == (
        "no connected worker has world arm at 1.0 (connected: 2.0); "
        "no connected worker has learner IM-PB at 1.0 (connected: 2.0)"
    )
    detail = RunDetail.of(store.read_run(db, run_id), _reason(db, run_id)).model_dump()
    assert detail["waiting_reason"].startswith("no connected worker has world arm at 1.0")
    # A worker seen longer ago than the window is not connected.
    assert run_waiting.reasons(db, [store.read_run(db, run_id)], 0.0)[run_id] == (
        "no worker is connected (none claimed or reported in the last 0 s)"
    )


def test_an_experiment_keeps_the_versions_it_started_with(
    db: Database, monkeypatch: pytest.MonkeyPatch
) -> None:
    body = ExperimentCreate(name="e", algorithms=["IM-PB"], seeds=[0], settings={"iterations": 5})
    exp, runs = store.create_experiment(db, body, 2)
    assert exp.plugins == {"worlds": {"arm": "1.0"}, "learners": {"IM-PB": "1.0"}}
    assert [r.learner_version for r in runs] == ["1.0"]
    # The server upgraded: IM-PB and RandomPolicy at 2.0. The experiment's new IM-PB runs still
    # run what its first one ran; a learner it gains starts at the registry's version.
    registered(monkeypatch, versions={"IM-PB": "2.0", "RandomPolicy": "2.0"})
    _, added = store.extend_experiment(
        db, exp.id, ExperimentExtend(seeds=[1], algorithms=["RandomPolicy"]), 2
    )
    assert sorted((r.algorithm, r.seed, r.learner_version) for r in added) == [
        ("IM-PB", 1, "1.0"),
        ("RandomPolicy", 0, "2.0"),
        ("RandomPolicy", 1, "2.0"),
    ]
    exp, _ = store.read_experiment(db, exp.id)
    assert exp.plugins == {
        "worlds": {"arm": "1.0"},
        "learners": {"IM-PB": "1.0", "RandomPolicy": "2.0"},
    }
    # A worker of the upgraded installation runs the new learner's runs, not the old IM-PB's.
    got = queue.claim(db, "upgraded", 60, plugins=registry.installed())
    assert got is not None
    assert store.read_run(db, got.run_id).algorithm == "RandomPolicy"
    lone = store.read_run(db, _run(db, "IM-PB", seed=9))
    assert lone.learner_version == "2.0"  # a run of no experiment: the registry's


# -- a world whose runs differ by CPU ------------------------------------------------------------

CPU_BOUND = dataclasses.replace(ARM, name="arm-cpu", cpu_independent=False)


def _resumable(db: Database, world: str, cpu: str) -> int:
    """A run of ``world`` whose first attempt, on ``cpu``, kept iterations 1..5 and gave its
    run back."""
    settings = RunSettings(algorithm="RandomPolicy", seed=0, iterations=10)
    run_id = store.create_run(db, settings, None, 3).id
    with db.transaction() as s:
        s.execute(update(Run).where(Run.id == run_id).values(world=world))
    got = queue.claim(db, "first", 60, plugins=registry.installed(), cpu=cpu)
    assert got is not None and got.run_id == run_id
    batch = EpisodeBatch.from_records(records(settings, 0, 5))
    episodes.store_chunk(db, run_id, got.lease_id, 0, batch.to_bytes())
    queue.set_resume_from(db, run_id, got.lease_id, 5)
    queue.release(db, run_id, got.lease_id)
    assert store.read_run(db, run_id).cpu == cpu
    return run_id


def test_a_cpu_bound_world_resumes_only_on_the_cpu_its_log_was_made_on(
    db: Database, monkeypatch: pytest.MonkeyPatch
) -> None:
    registered(monkeypatch, add=[CPU_BOUND])
    run_id = _resumable(db, "arm-cpu", "CPU A")
    got = queue.claim(db, "other", 60, plugins=registry.installed(), cpu="CPU B")
    assert got is not None and got.run_id == run_id
    assert (got.resume_from, got.next_seq) == (0, 0)
    run = store.read_run(db, run_id)
    assert (run.records, run.cpu) == (0, "CPU B")
    assert run.resume_note == (
        "attempt 1 started from scratch instead of resuming at iteration 5: the kept log was "
        "made on CPU A, this worker runs on CPU B, and world arm-cpu does not give the same "
        "results on every CPU"
    )
    assert RunDetail.of(run).resume_note == run.resume_note

    same = _resumable(db, "arm-cpu", "CPU A")
    got = queue.claim(db, "twin", 60, plugins=registry.installed(), cpu="CPU A")
    assert got is not None and got.run_id == same and got.resume_from == 5
    assert store.read_run(db, same).resume_note is None

    unknown = _resumable(db, "arm-cpu", "CPU A")
    got = queue.claim(db, "silent", 60, plugins=registry.installed(), cpu="")
    assert got is not None and got.run_id == unknown and got.resume_from == 0


def test_a_cpu_independent_world_resumes_on_any_cpu(db: Database) -> None:
    assert ARM.cpu_independent
    run_id = _resumable(db, "arm", "CPU A")
    got = queue.claim(db, "other", 60, plugins=registry.installed(), cpu="CPU B")
    assert got is not None and got.run_id == run_id and got.resume_from == 5
    run = store.read_run(db, run_id)
    assert (run.records, run.cpu, run.resume_note) == (5, "CPU B", None)
