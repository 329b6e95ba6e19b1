"""The server's settings: one validated object, built from the environment and the command line.

Each setting is a field of ``Settings``, documented there once; its variable is ``IMPB_`` and
the field's name in capitals (pydantic-settings reads them), and docs/configuration.md holds
the table generated from the model (``./dev docs``). ``Settings.from_env``
builds them at start, never at import, so tests (and ``impb serve --data-dir``) can point the
server anywhere; a bad value is a ``SettingsError`` naming its variable.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import Field, ValidationError, ValidationInfo, field_validator
from pydantic_settings import (
    BaseSettings,
    EnvSettingsSource,
    PydanticBaseSettingsSource,
    SettingsConfigDict,
)
from pydantic_settings.sources.utils import parse_env_vars

from worker.errors import CliError

DB_FILENAME = "impb.sqlite3"
TOKEN_FILENAME = "token"
MAX_BODY_BYTES = 64 * 1024 * 1024
MAX_STATE_BYTES = 4 * 1024**3
LOGIN_CODE_SECONDS = 600.0  # a login link's one-time code: 10 minutes
LOGIN_SESSION_SECONDS = 30 * 24 * 3600.0  # the dashboard session it opens: 30 days


@dataclass(frozen=True)
class RestartPolicy:
    """How often ``impb serve`` replaces a dead local worker before giving up on it."""

    max_restarts: int = 5
    window_seconds: float = 600.0


MAX_SMALL_BODY_BYTES = 1024 * 1024


class SettingsError(CliError):
    """Settings that do not validate, each error naming the variable that gave the value (or
    the field, for a value given in code). A ``CliError``, so ``impb`` prints it as one line."""

    def __init__(self, errors: list[str]) -> None:
        super().__init__("; ".join(errors))
        self.errors = errors


class Settings(BaseSettings):
    """Where the data lives and how the queue behaves.

    Built with values, ``Settings(...)`` reads no environment (a test or tool building settings
    for a directory of its own never picks up an ``IMPB_DATABASE_URL`` exported for the lab's
    server); ``from_env`` adds the ``IMPB_*`` variables.
    """

    model_config = SettingsConfigDict(
        env_prefix="IMPB_", frozen=True, extra="forbid", env_ignore_empty=True
    )

    data_dir: Path = Field(
        Path("data"),
        description="where the server keeps its SQLite database (`impb.sqlite3`) and the "
        "first admin token's file (`token`), relative to the working directory; `--data-dir` "
        "overrides it",
    )
    database_url: str = Field(
        "",
        description="SQLAlchemy URL of the database, e.g. `postgresql+psycopg://user:password@"
        "host:5432/impb` for a lab's shared server; empty: the SQLite file `impb.sqlite3` in "
        "the data directory; `--database-url` overrides it",
    )
    lease_seconds: float = Field(
        60.0,
        gt=0,
        description="seconds a claimed run's lease lasts, renewed by the worker's heartbeats: a "
        "run whose lease ends is queued again (or fails, past its attempts); `impb serve "
        "--lease-seconds` overrides it",
    )
    max_attempts: int = Field(
        3,
        ge=1,
        le=100,
        description="claims before an expiring run fails, for runs and experiments created "
        "without their own `max_attempts` (raise it where jobs are killed without notice)",
    )
    reap_interval: float = Field(5.0, gt=0, description="seconds between lease-expiry sweeps")
    max_runs_per_worker: int = Field(
        1,
        ge=1,
        le=1000,
        description="runs one worker name may hold at once (a claim over it gets 409)",
    )
    auto_upgrade: bool = Field(
        True,
        description="upgrade the database schema to this version's at start (false: an older "
        "schema is refused); `impb serve` follows its `--no-upgrade` instead, `impb token "
        "login` never upgrades",
    )
    max_body_bytes: int = Field(
        MAX_BODY_BYTES,
        gt=0,
        description="largest body of the episode upload and the completion report (413 "
        "above); an episode batch of 500 records is about 0.5 MB, a run's complete report a "
        "few MB",
    )
    max_state_bytes: int = Field(
        MAX_STATE_BYTES,
        gt=0,
        description="largest run state a worker may upload with its checkpoint (413 above); a "
        "state is under 1 KB an iteration (~19 MB at 25,000 iterations, ~750 MB at "
        "1,000,000), stored in the database in 1 MiB pieces as it arrives",
    )
    max_small_body_bytes: int = Field(
        MAX_SMALL_BODY_BYTES,
        gt=0,
        description="largest body of every other request (413 above): JSON settings, "
        "heartbeats, commands (server.http.limits lists the routes that take max_body_bytes)",
    )

    login_code_seconds: float = Field(
        LOGIN_CODE_SECONDS,
        gt=0,
        le=7 * 24 * 3600,
        description="how long the one-time code of a login link (`impb serve`, `impb token "
        "login`) can be exchanged for a dashboard session",
    )
    login_session_seconds: float = Field(
        LOGIN_SESSION_SECONDS,
        gt=0,
        le=10 * 366 * 24 * 3600,
        description="lifetime of the session token a login code opens",
    )
    run_log_bytes: int = Field(
        256 * 1024,
        ge=1024,
        le=64 * 1024 * 1024,
        description="bytes of a run's worker log kept (its tail: where a failure is)",
    )

    @field_validator("database_url")
    @classmethod
    def _default_url(cls, url: str, info: ValidationInfo) -> str:
        """Empty means the SQLite file in the data directory (validated before this field)."""
        if url or "data_dir" not in info.data:
            return url
        return sqlite_url(info.data["data_dir"] / DB_FILENAME)

    @classmethod
    def settings_customise_sources(
        cls,
        settings_cls: type[BaseSettings],
        init_settings: PydanticBaseSettingsSource,
        env_settings: PydanticBaseSettingsSource,
        dotenv_settings: PydanticBaseSettingsSource,
        file_secret_settings: PydanticBaseSettingsSource,
    ) -> tuple[PydanticBaseSettingsSource, ...]:
        """The values given, only: ``from_env`` reads the environment."""
        return (init_settings,)

    @property
    def is_sqlite(self) -> bool:
        return self.database_url.startswith("sqlite")

    @property
    def token_file(self) -> Path:
        return self.data_dir / TOKEN_FILENAME

    @classmethod
    def variable(cls, field: str) -> str:
        """The environment variable of ``field``."""
        return f"{cls.model_config.get('env_prefix', '')}{field.upper()}"

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None, **overrides: Any) -> Settings:
        """Settings from ``IMPB_*`` variables (``os.environ`` unless ``env``; an empty one is
        unset), then ``overrides`` (None values are ignored). Raises ``SettingsError``."""
        read = _Variables(cls, os.environ if env is None else env)()
        given = {k: v for k, v in overrides.items() if v is not None}
        try:
            return cls(**{**read, **given})
        except ValidationError as exc:
            raise SettingsError(_named(exc, read.keys() - given.keys())) from None


class _Variables(EnvSettingsSource):
    """The settings' variables in ``environ``, by pydantic-settings' rules (the prefix, case,
    empty values) but from the mapping given rather than ``os.environ`` alone."""

    def __init__(self, settings_cls: type[BaseSettings], environ: Mapping[str, str]) -> None:
        self.environ = environ
        super().__init__(settings_cls)

    def _load_env_vars(self) -> Mapping[str, str | None]:
        return parse_env_vars(
            self.environ, self.case_sensitive, self.env_ignore_empty, self.env_parse_none_str
        )


def _named(exc: ValidationError, from_variables: Iterable[str]) -> list[str]:
    """``NAME: message`` per error, NAME the variable a value came from (else the field). The
    value itself is left out: a database URL holds a password."""
    variables = set(from_variables)
    out = []
    for e in exc.errors():
        field = str(e["loc"][0]) if e["loc"] else ""
        name = Settings.variable(field) if field in variables else field or "settings"
        out.append(f"{name}: {e['msg']}")
    return out


def sqlite_url(path: Path) -> str:
    return f"sqlite:///{Path(path).resolve()}"
