"""Migrations: upgrade from empty, the models equal the migrated schema, old schemas refused,
0008's rewrite of the settings stored before ``learner.progress``, and 0009's lease owner."""

from __future__ import annotations

import threading
from datetime import UTC, datetime

import httpx
import pytest
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import delete, insert, inspect, select
from sqlalchemy.orm import Session

from server.app import open_database
from server.auth import create_token
from server.db import migrate
from server.db.engine import make_engine
from server.db.models import Base, Experiment, Run
from server.errors import LeaseLost, SchemaOutOfDate
from server.settings import Settings
from tests.helpers.live_server import start_server
from worker.settings import RunSettings


def test_upgrade_from_empty_reaches_head_and_matches_models(db_url: str) -> None:
    engine = make_engine(db_url)
    try:
        migrate.upgrade(engine)
        with engine.connect() as conn:
            assert migrate.current_revision(conn) == migrate.head_revision()
            assert set(inspect(conn).get_table_names()) >= set(Base.metadata.tables)
            ctx = MigrationContext.configure(conn, opts={"compare_type": True})
            assert compare_metadata(ctx, Base.metadata) == []
        migrate.upgrade(engine)  # a second upgrade is a no-op
        migrate.check(engine)
    finally:
        engine.dispose()


def test_out_of_date_database_is_refused_with_the_fix(db_url: str, tmp_path) -> None:
    settings = Settings(data_dir=tmp_path, database_url=db_url, auto_upgrade=False)
    with pytest.raises(SchemaOutOfDate, match="impb db upgrade"):
        open_database(settings)
    open_database(settings.model_copy(update={"auto_upgrade": True})).dispose()
    open_database(settings).dispose()  # now current: accepted


def test_concurrent_upgrades_run_once(db_url: str) -> None:
    engines = [make_engine(db_url) for _ in range(3)]
    errors: list[BaseException] = []

    def go(engine) -> None:  # type: ignore[no-untyped-def]
        try:
            migrate.upgrade(engine)
        except BaseException as exc:  # collected and asserted below
            errors.append(exc)

    threads = [threading.Thread(target=go, args=(e,)) for e in engines]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    migrate.check(engines[0])
    for e in engines:
        e.dispose()


def test_db_upgrade_command(tmp_path, capsys) -> None:
    from worker.cli.main import main

    assert main(["db", "upgrade", "--data-dir", str(tmp_path)]) == 0
    assert migrate.head_revision() in capsys.readouterr().out
    assert (tmp_path / "impb.sqlite3").exists()


# -- 0008: stored settings name their progress measure -------------------------------------------


def _old_settings(algorithm: str, seed: int) -> dict:
    """A run's settings as the code before ``learner.progress`` (and ``analysis_gammas``)
    stored them."""
    data = RunSettings(algorithm=algorithm, seed=seed, iterations=40).model_dump(mode="json")
    del data["learner"]["progress"]
    del data["evaluation"]["analysis_gammas"]
    return data


def _make_0007_database(db_url: str) -> tuple[int, int]:
    """A database at revision 0007 holding an experiment and its run, stored by that code."""
    engine = make_engine(db_url)
    try:
        migrate.upgrade(engine, "0007")
        settings = _old_settings("IM-PB", 0)
        shared = {k: v for k, v in settings.items() if k not in ("algorithm", "seed")}
        now = datetime.now(UTC).replace(tzinfo=None)
        with Session(engine) as s, s.begin():
            exp = Experiment(
                name="old", algorithms=["IM-PB"], seeds=[0], settings=shared, created_at=now
            )
            s.add(exp)
            s.flush()
            # Only the columns 0007 has (the model's later ones are not written).
            run_id = s.execute(
                insert(Run.__table__)
                .values(
                    experiment_id=exp.id,
                    algorithm="IM-PB",
                    seed=0,
                    iterations=40,
                    settings=settings,
                    status="queued",
                    attempts=0,
                    max_attempts=2,
                    created_at=now,
                    queued_at=now,
                    package_version="0.1.0",
                )
                .returning(Run.__table__.c.id)
            ).scalar_one()
            return exp.id, run_id
    finally:
        engine.dispose()


def test_runs_stored_before_0008_read_back_as_memory(db_url: str, tmp_path) -> None:
    """An old database, upgraded as a server starting on it does: the old run and experiment
    say ``memory`` through the API, an extension of the old experiment queues ``memory`` runs,
    and a new request without the key gets the default."""
    exp_id, run_id = _make_0007_database(db_url)
    settings = Settings(data_dir=tmp_path / "data", database_url=db_url, auto_upgrade=True)
    db = open_database(settings)
    live, server, thread = start_server(settings, db)
    try:
        with db.transaction(write=False) as s:
            assert migrate.current_revision(s.connection()) == migrate.head_revision()
        headers = {"Authorization": f"Bearer {create_token(db, 'admin')}"}
        with httpx.Client(base_url=live.url, headers=headers) as c:
            run = c.get(f"/api/runs/{run_id}").json()
            assert run["settings"]["learner"]["progress"] == "memory"
            old = _old_settings("IM-PB", 0)
            assert {k: v for k, v in run["settings"]["learner"].items() if k != "progress"} == (
                old["learner"]
            )
            assert run["settings"]["evaluation"]["analysis_gammas"] == []  # its gamma alone
            exp = c.get(f"/api/experiments/{exp_id}").json()
            assert exp["settings"]["learner"]["progress"] == "memory"
            assert exp["settings"]["evaluation"]["analysis_gammas"] == []
            added = c.post(f"/api/experiments/{exp_id}/extend", json={"seeds": [1]})
            assert added.status_code == 201, added.text
            (new_run,) = added.json()["added"]
            detail = c.get(f"/api/runs/{new_run['id']}").json()
            assert detail["settings"]["learner"]["progress"] == "memory"
            fresh = c.post("/api/runs", json={"settings": {"algorithm": "IM-PB"}})
            assert fresh.status_code == 201, fresh.text
            assert fresh.json()["settings"]["learner"]["progress"] == "sgim-acts"
            assert fresh.json()["settings"]["evaluation"]["analysis_gammas"] == [1.0]
    finally:
        server.should_exit = True  # type: ignore[attr-defined]
        thread.join(timeout=10)
        db.dispose()


def _run_settings(s: Session, run_id: int) -> dict:
    """A run's stored settings, read with the columns every revision has."""
    return s.execute(select(Run.settings).where(Run.id == run_id)).scalar_one()


def _downgrade(engine, revision: str) -> None:
    with engine.connect() as conn:
        cfg = migrate.alembic_config()
        cfg.attributes["connection"] = conn
        command.downgrade(cfg, revision)
        conn.commit()


def test_0008_downgrade_gives_back_what_0007_stored(db_url: str) -> None:
    """Downgrading removes the key it added; while a run of ``sgim-acts`` (which 0007's code
    cannot run) is stored, it refuses and changes nothing."""
    exp_id, run_id = _make_0007_database(db_url)
    engine = make_engine(db_url)
    try:
        with Session(engine) as s:
            before = (_run_settings(s, run_id), s.get(Experiment, exp_id).settings)
        migrate.upgrade(engine)
        with Session(engine) as s, s.begin():
            new = s.get(Run, run_id)
            s.add(
                Run(
                    **{c: getattr(new, c) for c in ("algorithm", "seed", "iterations", "status")},
                    settings=RunSettings(algorithm="IM-PB").model_dump(mode="json"),
                    max_attempts=2,
                    created_at=new.created_at,
                    queued_at=new.queued_at,
                    package_version="0.1.0",
                )
            )
        with pytest.raises(RuntimeError, match="sgim-acts"):
            _downgrade(engine, "0007")
        with engine.connect() as conn:
            assert migrate.current_revision(conn) in ("0008", migrate.head_revision())
        with Session(engine) as s, s.begin():
            s.execute(delete(Run).where(Run.id != run_id))
        _downgrade(engine, "0007")
        with Session(engine) as s:
            assert (_run_settings(s, run_id), s.get(Experiment, exp_id).settings) == before
    finally:
        engine.dispose()


# -- 0009: a lease is bound to the token that claimed it -----------------------------------------


def test_0009_adds_the_lease_owner_in_place_and_keeps_running_leases(db_url: str) -> None:
    """Upgrading a database holding a running run (claimed before the column existed) keeps
    the run and its lease usable by its worker, whichever token it now calls with; a new claim
    records its token; downgrading drops the column and keeps the rows."""
    from server import queue
    from server.db.session import Database

    _, run_id = _make_0007_database(db_url)
    engine = make_engine(db_url)
    try:
        migrate.upgrade(engine, "0008")
        now = datetime.now(UTC).replace(tzinfo=None)
        with engine.begin() as conn:
            conn.execute(
                Run.__table__.update()
                .where(Run.__table__.c.id == run_id)
                .values(status="running", worker="w", lease_id="L", lease_expires_at=now)
            )
        migrate.upgrade(engine)
        with engine.connect() as conn:
            assert "lease_token_id" in {c["name"] for c in inspect(conn).get_columns("runs")}
        db = Database(engine)
        queue.heartbeat(
            db,
            run_id,
            "L",
            60,
            iteration=None,
            rate=None,
            errors=None,
            global_error=None,
            owner=queue.LeaseOwner(token_id=12345, worker="w"),
        )
        with pytest.raises(LeaseLost):  # its worker name is still checked
            queue.release(db, run_id, "L", queue.LeaseOwner(token_id=12345, worker="other"))
        queue.release(db, run_id, "L", queue.LeaseOwner(token_id=12345, worker="w"))
        got = queue.claim(db, "w2", 60, token_id=7)
        assert got is not None and got.run_id == run_id
        with Session(engine) as s:
            assert s.get(Run, run_id).lease_token_id == 7
        _downgrade(engine, "0008")
        with engine.connect() as conn:
            assert migrate.current_revision(conn) == "0008"
            assert "lease_token_id" not in {c["name"] for c in inspect(conn).get_columns("runs")}
        with Session(engine) as s:
            status = s.execute(select(Run.status, Run.lease_id).where(Run.id == run_id)).one()
            assert status == ("running", got.lease_id)
    finally:
        engine.dispose()
