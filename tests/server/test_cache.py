"""Each use has its own bounded cache: filling or clearing one keeps every other's entries."""

from __future__ import annotations

import time

import pytest

from server.app import open_database
from server.db.cache import BoundedCache, CacheUse
from server.db.session import Database
from server.schemas.experiments import ExperimentCreate
from server.settings import Settings
from server.stores import auth, runs
from server.views import aggregate, cells
from webui import episodes
from worker.settings import RunSettings


def test_a_bounded_cache_drops_its_least_recently_used_entry_first() -> None:
    cache: BoundedCache[str, int] = BoundedCache(CacheUse("test", max_size=2))
    cache.put("a", 1)
    cache.put("b", 2)
    assert cache.get("a") == 1  # "b" is now the least recently used
    cache.put("c", 3)
    assert list(cache.keys()) == ["a", "c"] and cache.get("b") is None


def test_an_entry_past_its_deadline_is_never_answered() -> None:
    cache: BoundedCache[str, int] = BoundedCache(CacheUse("test", max_size=4))
    cache.put("gone", 1, until=time.monotonic() - 1)
    cache.put("kept", 2, until=None)
    assert cache.get("gone") is None and cache.get("kept") == 2
    assert cache.drop(lambda _key, value: value == 2) == 1 and len(cache) == 0


def test_a_use_refuses_a_size_or_age_that_bounds_nothing() -> None:
    with pytest.raises(ValueError, match="max_size"):
        CacheUse("test", max_size=0)
    with pytest.raises(ValueError, match="max_age"):
        CacheUse("test", max_size=1, max_age=0)


def test_filling_and_clearing_the_curves_and_cells_caches_keeps_the_tokens(db: Database) -> None:
    """More experiments polled than the curves and by-cell caches hold, then both cleared: the
    token checked before is still in the tokens cache, with its own deadline."""
    token = auth.create_token(db, "kept", "admin")
    auth.authenticate(db, token)
    digest = auth.hash_token(token)
    body = ExperimentCreate(name="e", algorithms=["IM-PB"], seeds=[0])
    ids = [
        runs.create_experiment(db, body, 1)[0].id
        for _ in range(max(aggregate.CURVES.max_size, cells.CELL_VIEWS.max_size) + 1)
    ]
    for experiment_id in ids:
        aggregate.experiment_curves_json(db, experiment_id)
        cells.table_json(db, experiment_id)
    assert len(db.cache_of(aggregate.CURVES)) == aggregate.CURVES.max_size
    assert len(db.cache_of(cells.CELL_VIEWS)) == cells.CELL_VIEWS.max_size
    assert digest in list(db.cache_of(auth.TOKENS).keys())
    db.cache_of(aggregate.CURVES).clear()
    db.cache_of(cells.CELL_VIEWS).clear()
    assert list(db.cache_of(auth.TOKENS).keys()) == [digest]
    assert db.cache_of(auth.TOKENS).deadline(digest) is not None


def test_the_dashboards_episode_logs_are_cached_per_database_not_per_process(
    db: Database, settings: Settings
) -> None:
    """Two apps in one process (two Databases) each keep their own parsed logs."""
    other = open_database(settings)
    try:
        run = runs.create_run(db, RunSettings(algorithm="IM-PB"), None, 1)
        episodes.load_log(db, run.id, 0)
        assert list(db.cache_of(episodes.LOGS).keys()) == [run.id]
        assert len(other.cache_of(episodes.LOGS)) == 0
        db.cache_of(episodes.LOGS).clear()
        assert len(db.cache_of(episodes.LOGS)) == 0
    finally:
        other.dispose()
