"""Migrations: upgrade from empty, the models equal the migrated schema, old schemas refused."""

from __future__ import annotations

import threading

import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import inspect

from server.app import open_database
from server.db import migrate
from server.db.engine import make_engine
from server.db.models import Base
from server.errors import SchemaOutOfDate
from server.settings import Settings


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
