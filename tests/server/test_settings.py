"""The server's settings (``server/settings.py``): every ``IMPB_*`` variable read by its name, an
empty one unset, the command line over the environment, values given in code free of the
environment, and a bad value refused in one line naming its variable, through the real ``impb``
in a subprocess."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Any

import pytest

from server.settings import DB_FILENAME, Settings, SettingsError, sqlite_url
from tests.helpers.worker_with import impb_command

# Each variable, a value other than its default, and the field it sets.
VARIABLES: dict[str, tuple[str, str, Any]] = {
    "IMPB_DATA_DIR": ("/srv/impb", "data_dir", Path("/srv/impb")),
    "IMPB_DATABASE_URL": ("postgresql+psycopg://db/impb", "database_url", None),
    "IMPB_LEASE_SECONDS": ("1.5", "lease_seconds", 1.5),
    "IMPB_MAX_ATTEMPTS": ("10", "max_attempts", 10),
    "IMPB_REAP_INTERVAL": ("0.2", "reap_interval", 0.2),
    "IMPB_MAX_RUNS_PER_WORKER": ("3", "max_runs_per_worker", 3),
    "IMPB_AUTO_UPGRADE": ("false", "auto_upgrade", False),
    "IMPB_MAX_BODY_BYTES": ("1000000", "max_body_bytes", 1_000_000),
    "IMPB_MAX_SMALL_BODY_BYTES": ("2048", "max_small_body_bytes", 2048),
    "IMPB_MAX_STATE_BYTES": ("4096", "max_state_bytes", 4096),
    "IMPB_LOGIN_CODE_SECONDS": ("60", "login_code_seconds", 60.0),
    "IMPB_LOGIN_SESSION_SECONDS": ("3600", "login_session_seconds", 3600.0),
    "IMPB_RUN_LOG_BYTES": ("4096", "run_log_bytes", 4096),
}


def test_every_field_has_its_variable() -> None:
    assert {Settings.variable(f) for f in Settings.model_fields} == set(VARIABLES)


@pytest.mark.parametrize("variable", VARIABLES)
def test_each_variable_sets_its_field(variable: str) -> None:
    text, field, value = VARIABLES[variable]
    got = getattr(Settings.from_env({variable: text}), field)
    assert got == (text if value is None else value)
    assert getattr(Settings(), field) != got


def test_the_database_url_defaults_to_the_data_directorys_sqlite_file(tmp_path: Path) -> None:
    assert Settings().database_url == sqlite_url(Path("data") / DB_FILENAME)
    env = {"IMPB_DATA_DIR": str(tmp_path)}
    assert Settings.from_env(env).database_url == sqlite_url(tmp_path / DB_FILENAME)
    given = Settings.from_env({**env, "IMPB_DATABASE_URL": "sqlite://"})
    assert given.database_url == "sqlite://" and given.token_file == tmp_path / "token"


def test_an_empty_variable_is_unset_and_the_command_line_wins(tmp_path: Path) -> None:
    env = {"IMPB_LEASE_SECONDS": "", "IMPB_MAX_ATTEMPTS": "7", "IMPB_DATA_DIR": "/nowhere"}
    s = Settings.from_env(env, data_dir=tmp_path, max_attempts=None)
    assert (s.lease_seconds, s.max_attempts, s.data_dir) == (60.0, 7, tmp_path)
    assert s.database_url == sqlite_url(tmp_path / DB_FILENAME)


def test_settings_given_in_code_read_no_environment(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A test or tool building ``Settings(data_dir=...)`` keeps to that directory even where the
    lab's ``IMPB_DATABASE_URL`` is exported; ``from_env`` is what reads it."""
    monkeypatch.setenv("IMPB_DATABASE_URL", "postgresql+psycopg://lab-db/impb")
    monkeypatch.setenv("IMPB_LEASE_SECONDS", "5")
    s = Settings(data_dir=tmp_path)
    assert s.database_url == sqlite_url(tmp_path / DB_FILENAME) and s.lease_seconds == 60.0
    read = Settings.from_env(data_dir=tmp_path)
    assert read.database_url == "postgresql+psycopg://lab-db/impb" and read.lease_seconds == 5.0


def test_a_bad_value_names_its_variable_or_field_without_echoing_it() -> None:
    with pytest.raises(SettingsError) as caught:
        Settings.from_env({"IMPB_LEASE_SECONDS": "s3cret", "IMPB_MAX_ATTEMPTS": "0"})
    message = str(caught.value)
    assert message.startswith("IMPB_LEASE_SECONDS: Input should be a valid number")
    assert "; IMPB_MAX_ATTEMPTS: Input should be greater than or equal to 1" in message
    assert "s3cret" not in message and "\n" not in message
    with pytest.raises(SettingsError, match=r"^run_log_bytes: Input should be greater"):
        Settings.from_env({"IMPB_RUN_LOG_BYTES": "1"}, run_log_bytes=1)
    with pytest.raises(SettingsError, match=r"^lease_secondz: Extra inputs are not permitted"):
        Settings.from_env({}, lease_secondz=5)


@pytest.mark.parametrize(
    ("variable", "value", "message"),
    [
        ("IMPB_LEASE_SECONDS", "abc", "Input should be a valid number"),
        ("IMPB_MAX_ATTEMPTS", "0", "Input should be greater than or equal to 1"),
        ("IMPB_MAX_BODY_BYTES", "1.5", "Input should be a valid integer"),
    ],
)
def test_impb_serve_refuses_a_bad_variable_in_one_line_naming_it(
    tmp_path: Path, variable: str, value: str, message: str
) -> None:
    """Before anything is opened: the data directory is not created, no port is bound."""
    clean = {k: v for k, v in os.environ.items() if not k.startswith("IMPB_")}
    data = tmp_path / "data"
    done = subprocess.run(
        [*impb_command(), "serve", "--data-dir", str(data), "--workers", "0", "--port", "0"],
        cwd=tmp_path,
        env={**clean, variable: value},
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    lines = done.stderr.splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert lines[0].startswith(f"impb serve: error: {variable}: {message}"), done.stderr
    assert done.stdout == "" and not data.exists()
