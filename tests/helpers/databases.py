"""Which databases the database tests run on: SQLite always, PostgreSQL when
``$IMPB_TEST_POSTGRES_URL`` names one (the fixtures are in ``tests/fixtures/databases.py``)."""

from __future__ import annotations

PG_ENV = "IMPB_TEST_POSTGRES_URL"
BACKENDS = ["sqlite", "postgresql"]
