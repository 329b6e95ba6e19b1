"""The server's settings: one validated object, built from the environment and the command line.

Built by ``Settings.from_env`` at start, never at import, so tests (and ``impb serve --data-dir``)
can point the server anywhere.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

DB_FILENAME = "impb.sqlite3"
TOKEN_FILENAME = "token"
MAX_BODY_BYTES = 64 * 1024 * 1024
LOGIN_CODE_SECONDS = 600.0  # a login link's one-time code: 10 minutes
LOGIN_SESSION_SECONDS = 30 * 24 * 3600.0  # the dashboard session it opens: 30 days


@dataclass(frozen=True)
class RestartPolicy:
    """How often ``impb serve`` replaces a dead local worker before giving up on it."""

    max_restarts: int = 5
    window_seconds: float = 600.0


MAX_SMALL_BODY_BYTES = 1024 * 1024


class Settings(BaseModel):
    """Where the data lives and how the queue behaves."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    data_dir: Path = Path("data")
    database_url: str = ""  # empty: the SQLite file in data_dir
    lease_seconds: float = Field(60.0, gt=0, description="a claimed run's lease")
    max_attempts: int = Field(3, ge=1, le=100, description="claims before an expiring run fails")
    reap_interval: float = Field(5.0, gt=0, description="seconds between lease-expiry sweeps")
    max_runs_per_worker: int = Field(
        1,
        ge=1,
        le=1000,
        description="runs one worker name may hold at once (a claim over it gets 409)",
    )
    auto_upgrade: bool = Field(True, description="upgrade the schema at start")
    max_body_bytes: int = Field(
        MAX_BODY_BYTES,
        gt=0,
        description="largest request body accepted (413 above); an episode batch of 500 "
        "records is about 0.5 MB, a run's complete report a few MB",
    )
    max_small_body_bytes: int = Field(
        MAX_SMALL_BODY_BYTES,
        gt=0,
        description="largest body of every other request (413 above): JSON settings, "
        "heartbeats, commands (server.limits lists the routes that take max_body_bytes)",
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

    @model_validator(mode="after")
    def _default_url(self) -> Settings:
        if not self.database_url:
            object.__setattr__(self, "database_url", sqlite_url(self.data_dir / DB_FILENAME))
        return self

    @property
    def is_sqlite(self) -> bool:
        return self.database_url.startswith("sqlite")

    @property
    def token_file(self) -> Path:
        return self.data_dir / TOKEN_FILENAME

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None, **overrides: Any) -> Settings:
        """Settings from ``IMPB_*`` variables, then ``overrides`` (None values are ignored)."""
        env = os.environ if env is None else env
        values: dict[str, Any] = {}
        names = {
            "IMPB_DATA_DIR": "data_dir",
            "IMPB_DATABASE_URL": "database_url",
            "IMPB_LEASE_SECONDS": "lease_seconds",
            "IMPB_MAX_ATTEMPTS": "max_attempts",
            "IMPB_REAP_INTERVAL": "reap_interval",
            "IMPB_MAX_BODY_BYTES": "max_body_bytes",
            "IMPB_MAX_RUNS_PER_WORKER": "max_runs_per_worker",
            "IMPB_LOGIN_CODE_SECONDS": "login_code_seconds",
            "IMPB_LOGIN_SESSION_SECONDS": "login_session_seconds",
            "IMPB_RUN_LOG_BYTES": "run_log_bytes",
            "IMPB_MAX_SMALL_BODY_BYTES": "max_small_body_bytes",
        }
        for var, field in names.items():
            if env.get(var):
                values[field] = env[var]
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls.model_validate(values)


def sqlite_url(path: Path) -> str:
    return f"sqlite:///{Path(path).resolve()}"
