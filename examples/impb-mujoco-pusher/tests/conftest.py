"""The lab's shared fixtures for this plugin's live tests (a real server over a test database):
``tests/conftest.py`` of the lab registers them for its own tree only, so they are imported here."""

from tests.fixtures.databases import admin_token, db, db_url, pg_database, settings
from tests.fixtures.live_server import live_server

__all__ = ["admin_token", "db", "db_url", "live_server", "pg_database", "settings"]
