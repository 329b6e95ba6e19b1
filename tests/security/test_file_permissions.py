"""The data directory and the SQLite database are private: 0700 and 0600 (with the ``-wal`` and
``-shm`` files), like the token file. Under the common umask 022, which left the database
world-readable (0644) before."""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator
from pathlib import Path

import pytest

from server.app import open_database
from server.settings import Settings
from server.stores.auth import create_token, ensure_first_token


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.fixture
def common_umask() -> Iterator[None]:
    old = os.umask(0o022)
    try:
        yield
    finally:
        os.umask(old)


def test_a_new_data_dir_and_database_are_private(tmp_path: Path, common_umask: None) -> None:
    settings = Settings(data_dir=tmp_path / "fresh" / "data")
    db = open_database(settings)  # creates the directory and the database, upgrades the schema
    try:
        ensure_first_token(db, settings.token_file)
        create_token(db, "another", "worker")  # a write: the WAL is in use
        data = settings.data_dir
        files = {p.name: _mode(p) for p in data.iterdir()}
        db_name = Path(settings.database_url.removeprefix("sqlite:///")).name
        assert {f"{db_name}-wal", f"{db_name}-shm", db_name, "token"} <= set(files), files
        assert _mode(data) == 0o700
        assert all(mode == 0o600 for mode in files.values()), files
    finally:
        db.engine.dispose()


def test_an_existing_database_keeps_its_mode(tmp_path: Path, common_umask: None) -> None:
    """Only what the service creates is made private; an owner's choice is left alone."""
    data = tmp_path / "data"
    data.mkdir(mode=0o750)
    settings = Settings(data_dir=data)
    db = open_database(settings)
    db.engine.dispose()
    path = Path(settings.database_url.removeprefix("sqlite:///"))
    path.chmod(0o640)
    db = open_database(settings)
    db.engine.dispose()
    assert _mode(path) == 0o640 and _mode(data) == 0o750
