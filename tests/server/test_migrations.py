"""Migrations: upgrade from empty, the models equal the migrated schema, old schemas refused,
0008's rewrite of the settings stored before ``learner.progress``, and 0009's lease owner."""

from __future__ import annotations

import threading
from datetime import UTC, datetime
from typing import Any

import httpx
import pytest
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import MetaData, delete, insert, inspect, select, text
from sqlalchemy.orm import Session

from server.app import open_database
from server.db import migrate
from server.db.engine import make_engine
from server.db.models import Base, Experiment, Run
from server.db.session import Database
from server.errors import LeaseLost, SchemaOutOfDate
from server.settings import Settings
from server.stores.auth import create_token, issue_token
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
            # Only the columns 0007 has (the model's later ones are neither written nor read).
            exp_id = s.execute(
                insert(Experiment.__table__)
                .values(
                    name="old",
                    description="",
                    algorithms=["IM-PB"],
                    seeds=[0],
                    settings=shared,
                    created_at=now,
                )
                .returning(Experiment.__table__.c.id)
            ).scalar_one()
            run_id = s.execute(
                insert(Run.__table__)
                .values(
                    experiment_id=exp_id,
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
            return exp_id, run_id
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


def _experiment_settings(s: Session, exp_id: int) -> dict:
    """Read with the columns every revision has (the model's later ones are not read)."""
    return s.execute(select(Experiment.settings).where(Experiment.id == exp_id)).scalar_one()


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
            before = (_run_settings(s, run_id), _experiment_settings(s, exp_id))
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
            assert (_run_settings(s, run_id), _experiment_settings(s, exp_id)) == before
    finally:
        engine.dispose()


# -- 0010: a lease is bound to the token that claimed it -----------------------------------------


def test_0010_adds_the_lease_owner_in_place_and_keeps_running_leases(db_url: str) -> None:
    """Upgrading a database holding a running run (claimed before the column existed) keeps
    the run and its lease usable by its worker, whichever token it now calls with; a new claim
    records its token; downgrading drops the column and keeps the rows."""
    from server.db.session import Database
    from server.stores import queue

    _, run_id = _make_0007_database(db_url)
    engine = make_engine(db_url)
    try:
        migrate.upgrade(engine, "0009")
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
        _downgrade(engine, "0009")
        with engine.connect() as conn:
            assert migrate.current_revision(conn) == "0009"
            assert "lease_token_id" not in {c["name"] for c in inspect(conn).get_columns("runs")}
        with Session(engine) as s:
            status = s.execute(select(Run.status, Run.lease_id).where(Run.id == run_id)).one()
            assert status == ("running", got.lease_id)
    finally:
        engine.dispose()


# -- rebuilt tables keep every row; 0009: ids are never handed out twice ------------------------

NOW = datetime(2026, 1, 2, 3, 4, 5)
ROW_IDS = {"experiments": (1, 2, 4), "runs": (1, 2, 3, 5, 7), "tokens": (1, 2, 3)}  # with gaps
# Settings 0008 leaves as they are (they name their progress measure and analysis readings).
SETTINGS = {"learner": {"progress": "memory"}, "evaluation": {"analysis_gammas": []}}


def _stored_rows() -> dict[str, list[dict[str, Any]]]:
    """A row or more in every table, as revision 0005 and later store them: runs of experiments
    (and one of none) with their episode chunks, results, logs and checkpoints, tokens, a login
    code, a worker holding the newest run. Runs, experiments and tokens are numbered 1 to the
    largest of ``ROW_IDS``; those not in it are deleted before the rest is stored."""
    exp_of = {1: 1, 2: 1, 3: 2, 7: 4}
    return {
        "experiments": [
            {
                "id": i,
                "name": f"e{i}",
                "description": "",
                "algorithms": ["IM-PB"],
                "seeds": [0],
                "settings": SETTINGS,
                "created_at": NOW,
            }
            for i in range(1, max(ROW_IDS["experiments"]) + 1)
        ],
        "runs": [
            {
                "id": i,
                "experiment_id": exp_of.get(i),
                "algorithm": "IM-PB",
                "seed": i,
                "iterations": 40,
                "settings": SETTINGS,
                "status": "succeeded",
                "attempts": 1,
                "max_attempts": 2,
                "created_at": NOW,
                "queued_at": NOW,
                "iteration": 40,
                "records": 40,
                "next_seq": 2,
                "package_version": "0.1.0",
            }
            for i in range(1, max(ROW_IDS["runs"]) + 1)
        ],
        "tokens": [
            {"id": i, "name": f"t{i}", "scope": "admin", "hash": f"{i:064d}", "created_at": NOW}
            for i in range(1, max(ROW_IDS["tokens"]) + 1)
        ],
        "episode_chunks": [
            {
                "run_id": r,
                "seq": q,
                "first_iteration": 1 + 20 * q,
                "count": 20,
                "digest": f"{r}{q}".ljust(64, "0"),
                "data": bytes([r, q]) * 50,
            }
            for r in (1, 2, 3, 7)
            for q in (0, 1)
        ],
        "run_results": [
            {"run_id": r, "curves": {"global": [1.0, 0.5]}, "analysis": {}, "regions": {}}
            for r in (1, 3, 7)
        ],
        "run_logs": [
            {"run_id": r, "text": f"log of {r}", "dropped_bytes": 0, "updated_at": NOW}
            for r in (1, 2, 5, 7)
        ],
        "run_checkpoints": [
            {"run_id": r, "iteration": 20, "sha256": "c" * 64, "data": b"ckpt", "stored_at": NOW}
            for r in (2, 7)
        ],
        "login_codes": [
            {"id": 1, "hash": "h" * 64, "scope": "admin", "created_at": NOW, "expires_at": NOW}
        ],
        "workers": [
            {
                "name": "w1",
                "host": "node1",
                "version": "0.1.0",
                "first_seen_at": NOW,
                "last_seen_at": NOW,
                "run_id": 7,
                "runs_done": 3,
            }
        ],
    }


def _make_populated_database(db_url: str, revision: str) -> dict[str, int]:
    """A database at ``revision`` holding ``_stored_rows`` (the tables it has); returns the
    number of rows stored per table. Runs, experiments and tokens take the ids the database
    hands out (PostgreSQL's sequences advance), checked to be the rows' own."""
    engine = make_engine(db_url)
    try:
        migrate.upgrade(engine, revision)
        meta = MetaData()
        meta.reflect(engine)
        counts = {}
        with engine.begin() as conn:
            for name, rows in _stored_rows().items():
                if name not in meta.tables:
                    continue
                table = meta.tables[name]
                if name in ROW_IDS:
                    for row in rows:
                        values = {k: v for k, v in row.items() if k != "id"}
                        got = conn.execute(table.insert().values(values).returning(table.c.id))
                        assert got.scalar_one() == row["id"]
                    conn.execute(delete(table).where(table.c.id.not_in(ROW_IDS[name])))
                    counts[name] = len(ROW_IDS[name])
                else:
                    conn.execute(table.insert(), rows)
                    counts[name] = len(rows)
        return counts
    finally:
        engine.dispose()


def _snapshot(engine, columns: dict[str, list[str]] | None = None) -> dict[str, list[dict]]:  # type: ignore[no-untyped-def]
    """Every row of every table but Alembic's, by primary key (of ``columns`` only, if given)."""
    meta = MetaData()
    meta.reflect(engine)
    out = {}
    with engine.connect() as conn:
        for name, table in meta.tables.items():
            if name == "alembic_version" or (columns is not None and name not in columns):
                continue
            keep = columns[name] if columns is not None else [c.name for c in table.c]
            rows = conn.execute(select(table).order_by(*table.primary_key.columns)).mappings()
            out[name] = [{k: row[k] for k in keep} for row in rows]
    return out


def _columns(snapshot: dict[str, list[dict]]) -> dict[str, list[str]]:
    return {name: list(rows[0]) for name, rows in snapshot.items() if rows}


def _foreign_keys_on(engine) -> bool:  # type: ignore[no-untyped-def]
    with engine.connect() as conn:
        return bool(conn.exec_driver_sql("PRAGMA foreign_keys").scalar())


def test_upgrading_a_0005_database_keeps_every_run_and_its_data(db_url: str) -> None:
    """0006 and 0009 rebuild ``experiments`` and ``runs`` on SQLite: every run of an experiment,
    its episode log, results, log and checkpoint are still there after the upgrade."""
    counts = _make_populated_database(db_url, "0005")
    engine = make_engine(db_url)
    try:
        before = _snapshot(engine)
        assert {n: len(rows) for n, rows in before.items()} == counts
        migrate.upgrade(engine)
        after = _snapshot(engine, _columns(before))
        assert {n: len(rows) for n, rows in after.items()} == counts
        assert after == before
        if engine.dialect.name == "sqlite":  # the pool's connections: foreign keys on again
            assert _foreign_keys_on(engine)
    finally:
        engine.dispose()


def _sqlite_sequence(engine) -> dict[str, int]:  # type: ignore[no-untyped-def]
    with engine.connect() as conn:
        rows = conn.execute(text("SELECT name, seq FROM sqlite_sequence")).all()
    return {name: seq for name, seq in rows}


def test_0009_keeps_every_row_and_id_and_hands_no_id_out_twice(db_url: str) -> None:
    """A populated 0008 database upgraded to head keeps every row of every table with its id;
    after that, deleting the newest run, experiment and token and creating new ones gives ids
    above every id stored before (SQLite: its ``sqlite_sequence`` seeded with the largest ids;
    PostgreSQL: the sequences, which never go back)."""
    counts = _make_populated_database(db_url, "0008")
    engine = make_engine(db_url)
    try:
        before = _snapshot(engine)
        migrate.upgrade(engine)
        after = _snapshot(engine, _columns(before))  # later revisions add columns
        assert {n: len(rows) for n, rows in after.items()} == counts
        assert after == before
        with engine.connect() as conn:
            assert migrate.current_revision(conn) == migrate.head_revision()
            ctx = MigrationContext.configure(conn, opts={"compare_type": True})
            assert compare_metadata(ctx, Base.metadata) == []
        highest = {name: max(ids) for name, ids in ROW_IDS.items()}
        with engine.begin() as conn:  # the newest of each, deleted (the run by its experiment)
            for name in ("experiments", "runs", "tokens"):
                conn.execute(text(f"DELETE FROM {name} WHERE id = :i"), {"i": highest[name]})
        with Session(engine) as s, s.begin():
            exp = Experiment(
                name="new", algorithms=["IM-PB"], seeds=[0], settings={}, created_at=NOW
            )
            s.add(exp)
            s.flush()
            run = Run(
                experiment_id=exp.id,
                algorithm="IM-PB",
                seed=0,
                iterations=40,
                settings={},
                status="queued",
                max_attempts=2,
                created_at=NOW,
                queued_at=NOW,
                package_version="0.1.0",
            )
            s.add(run)
            s.flush()
            new = {"experiments": exp.id, "runs": run.id}
        new["tokens"] = issue_token(Database(engine), "new")[1].id
        for name, new_id in new.items():
            assert new_id > highest[name], (name, new_id, highest[name])
        if engine.dialect.name == "sqlite":
            assert _foreign_keys_on(engine)
            assert _sqlite_sequence(engine) == new  # the largest id each table handed out
            with engine.connect() as conn:
                for name in ROW_IDS:
                    sql = conn.execute(
                        text("SELECT sql FROM sqlite_master WHERE name = :n"), {"n": name}
                    ).scalar_one()
                    assert "id INTEGER NOT NULL PRIMARY KEY AUTOINCREMENT" in sql, sql
    finally:
        engine.dispose()


def test_0009_downgrade_keeps_every_row_and_id(db_url: str) -> None:
    """Down to 0008 (SQLite: the tables rebuilt without AUTOINCREMENT, with the same care) and
    up again: every row is kept each way."""
    _make_populated_database(db_url, "0008")
    engine = make_engine(db_url)
    try:
        before = _snapshot(engine)
        migrate.upgrade(engine)
        _downgrade(engine, "0008")
        assert _snapshot(engine) == before
        if engine.dialect.name == "sqlite":
            assert _foreign_keys_on(engine)
            with engine.connect() as conn:
                for name in ROW_IDS:
                    sql = conn.execute(
                        text("SELECT sql FROM sqlite_master WHERE name = :n"), {"n": name}
                    ).scalar_one()
                    assert "AUTOINCREMENT" not in sql, sql
            assert set(_sqlite_sequence(engine)).isdisjoint(ROW_IDS)
        migrate.upgrade(engine)
        assert _snapshot(engine, _columns(before)) == before
    finally:
        engine.dispose()


def test_0009_refuses_to_rebuild_with_foreign_keys_on(tmp_path) -> None:
    """Run on a connection already in a transaction (where SQLite cannot turn foreign keys
    off, and dropping ``runs`` would delete every run's data), 0009 refuses, naming the way
    that works, and nothing changes."""
    db_url = f"sqlite:///{tmp_path / 'impb.sqlite3'}"
    _make_populated_database(db_url, "0008")
    engine = make_engine(db_url)
    try:
        before = _snapshot(engine)
        with engine.connect() as conn:
            conn.exec_driver_sql("SELECT 1")  # begins the transaction
            cfg = migrate.alembic_config()
            cfg.attributes["connection"] = conn
            with pytest.raises(RuntimeError, match="impb db upgrade"):
                command.upgrade(cfg, "head")
            conn.rollback()
        with engine.connect() as conn:
            assert migrate.current_revision(conn) == "0008"
        assert _snapshot(engine) == before
    finally:
        engine.dispose()


def test_0013_adds_the_state_table_beside_the_checkpoints_and_downgrades_to_0012(
    db_url: str,
) -> None:
    """0013 only adds ``run_state_chunks`` (a run's state in pieces, deleted with its run),
    leaving the other tables as they were; the downgrade drops it and nothing else."""
    engine = make_engine(db_url)
    try:
        migrate.upgrade(engine, "0012")
        with engine.begin() as conn:
            assert "run_state_chunks" not in inspect(conn).get_table_names()
            before = {t: _count(conn, t) for t in inspect(conn).get_table_names()}
        migrate.upgrade(engine)
        with engine.connect() as conn:
            tables = inspect(conn).get_table_names()
            assert "run_state_chunks" in tables
            columns = {c["name"] for c in inspect(conn).get_columns("run_state_chunks")}
            assert columns == {"run_id", "sha256", "seq", "data"}
            fks = inspect(conn).get_foreign_keys("run_state_chunks")
            assert [(f["referred_table"], f["options"].get("ondelete")) for f in fks] == [
                ("runs", "CASCADE")
            ]
            assert {t: _count(conn, t) for t in before} == before
        _downgrade(engine, "0012")
        with engine.connect() as conn:
            assert migrate.current_revision(conn) == "0012"
            assert set(inspect(conn).get_table_names()) == set(before)
    finally:
        engine.dispose()


def _count(conn: Any, table: str) -> int:
    return int(conn.execute(text(f'SELECT COUNT(*) FROM "{table}"')).scalar_one())
