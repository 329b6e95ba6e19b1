"""The lab's shared fixtures for this plugin's live tests (a real server over a test database, a
served lab and headless Chromium): the lab's ``tests/conftest.py`` and ``tests/webui/conftest.py``
register them for its own tree only, so they are imported here."""

from tests.fixtures.databases import admin_token, db, db_url, pg_database, settings
from tests.fixtures.live_server import live_server
from tests.webui.conftest import browser, page, server

__all__ = [
    "admin_token",
    "browser",
    "db",
    "db_url",
    "live_server",
    "page",
    "pg_database",
    "server",
    "settings",
]
