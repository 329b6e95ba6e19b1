"""The server tests' fixtures live in ``server_fixtures.py`` (test_agent uses them too)."""

from server_fixtures import (  # noqa: F401
    admin_token,
    db,
    db_url,
    live_server,
    pg_database,
    settings,
    worker_token,
)
