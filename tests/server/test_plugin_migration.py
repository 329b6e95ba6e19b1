"""Migration 0011: the runs and experiments stored before it name their world, learner and
versions (the arm and the run's algorithm, at 1.0), so they keep meaning what they ran; the
downgrade gives back 0010's tables with every row."""

from __future__ import annotations

from datetime import datetime

from alembic import command
from sqlalchemy import MetaData, inspect, select

from server.db import migrate
from server.db.engine import make_engine
from server.db.session import Database
from server.stores import queue
from server.stores import runs as store
from worker.settings import RunSettings

NOW = datetime(2026, 1, 2, 3, 4, 5)
RUNS = (("IM-PB", 1, "queued"), ("SAGG-RIAC", 1, "succeeded"), ("RandomPolicy", None, "queued"))


def _make_0010_database(db_url: str) -> dict[str, int]:
    """A database at 0010 holding two experiments and three runs (one of no experiment),
    written with 0010's columns only; returns the ids by algorithm."""
    engine = make_engine(db_url)
    try:
        migrate.upgrade(engine, "0010")
        meta = MetaData()
        meta.reflect(engine)
        experiments, runs = meta.tables["experiments"], meta.tables["runs"]
        ids: dict[str, int] = {}
        with engine.begin() as conn:
            for name, algorithms in (("a", ["IM-PB", "SAGG-RIAC"]), ("b", [])):
                ids[f"exp-{name}"] = conn.execute(
                    experiments.insert()
                    .values(
                        name=name,
                        description="",
                        algorithms=algorithms,
                        seeds=[0],
                        settings={},
                        created_at=NOW,
                    )
                    .returning(experiments.c.id)
                ).scalar_one()
            for algorithm, exp, status in RUNS:
                settings = RunSettings(algorithm=algorithm, iterations=5).model_dump(mode="json")
                ids[algorithm] = conn.execute(
                    runs.insert()
                    .values(
                        experiment_id=None if exp is None else ids["exp-a"],
                        algorithm=algorithm,
                        seed=0,
                        iterations=5,
                        settings=settings,
                        status=status,
                        attempts=0,
                        max_attempts=2,
                        created_at=NOW,
                        queued_at=NOW,
                        iteration=0,
                        records=0,
                        next_seq=0,
                        package_version="0.1.0",
                    )
                    .returning(runs.c.id)
                ).scalar_one()
        return ids
    finally:
        engine.dispose()


def test_0011_names_the_world_learner_and_versions_of_every_stored_run(db_url: str) -> None:
    ids = _make_0010_database(db_url)
    engine = make_engine(db_url)
    try:
        migrate.upgrade(engine)
        db = Database(engine)
        for algorithm, _, status in RUNS:
            run = store.read_run(db, ids[algorithm])
            assert (run.algorithm, run.status) == (algorithm, status)
            assert (run.world, run.world_version, run.learner_version) == ("arm", "1.0", "1.0")
            assert (run.cpu, run.resume_note) == (None, None)
        exp, _ = store.read_experiment(db, ids["exp-a"])
        assert exp.plugins == {
            "worlds": {"arm": "1.0"},
            "learners": {"IM-PB": "1.0", "SAGG-RIAC": "1.0"},
        }
        exp, _ = store.read_experiment(db, ids["exp-b"])
        assert exp.plugins == {"worlds": {"arm": "1.0"}, "learners": {}}
        # They run only on a worker with the arm and their learner at 1.0.
        newer = {"worlds": {"arm": "2.0"}, "learners": {"IM-PB": "1.0", "RandomPolicy": "1.0"}}
        assert queue.claim(db, "newer", 60, plugins=newer) is None
        old = {"worlds": {"arm": "1.0"}, "learners": {"RandomPolicy": "1.0"}}
        got = queue.claim(db, "old", 60, plugins=old)
        assert got is not None and got.run_id == ids["RandomPolicy"]

        with engine.connect() as conn:
            columns = {c["name"] for c in inspect(conn).get_columns("runs")}
        assert {"world", "world_version", "learner_version", "cpu", "resume_note"} <= columns
        _downgrade(engine, "0010")
        with engine.connect() as conn:
            assert migrate.current_revision(conn) == "0010"
            insp = inspect(conn)
            assert "world" not in {c["name"] for c in insp.get_columns("runs")}
            assert "plugins" not in {c["name"] for c in insp.get_columns("experiments")}
            assert "plugins" not in {c["name"] for c in insp.get_columns("workers")}
            meta = MetaData()
            meta.reflect(conn)
            stored = conn.execute(
                select(meta.tables["runs"].c.algorithm).order_by(meta.tables["runs"].c.id)
            ).scalars()
            assert list(stored) == [a for a, _, _ in RUNS]
    finally:
        engine.dispose()


def _downgrade(engine, revision: str) -> None:  # type: ignore[no-untyped-def]
    """As ``tests/server/test_migrations.py`` downgrades: over a connection, then committed."""
    with engine.connect() as conn:
        cfg = migrate.alembic_config()
        cfg.attributes["connection"] = conn
        command.downgrade(cfg, revision)
        conn.commit()


def test_0012_names_every_stored_experiment_a_grid_and_downgrades_while_all_are(
    db_url: str,
) -> None:
    """Experiments stored before designs read as product grids (and extend as ones); the
    downgrade refuses while a one-at-a-time experiment is stored, then gives back 0011's table."""
    from server.db.models import Experiment
    from server.schemas.experiments import ExperimentCreate, ExperimentExtend

    ids = _make_0010_database(db_url)
    engine = make_engine(db_url)
    try:
        migrate.upgrade(engine, "0011")
        migrate.upgrade(engine)
        db = Database(engine)
        exp, _ = store.read_experiment(db, ids["exp-a"])
        assert exp.design == "grid"
        _, added = store.extend_experiment(db, ids["exp-a"], ExperimentExtend(seeds=[1]), 2)
        assert sorted(r.algorithm for r in added) == ["IM-PB", "SAGG-RIAC"]
        body = ExperimentCreate(
            name="oat",
            algorithms=["IM-PB"],
            seeds=[0],
            settings={"iterations": 5},
            grid={"learner.cost_procedure": [1, 2, 3], "learner.gamma": [1.2, 1.5]},
            design="one-at-a-time",
        )
        oat, runs = store.create_experiment(db, body, 2)
        assert len(runs) == 4
        try:
            _downgrade(engine, "0011")
        except RuntimeError as exc:
            assert f"experiment {oat.id}" in str(exc)
        else:
            raise AssertionError("downgraded with a one-at-a-time experiment stored")
        with engine.connect() as conn:  # the refused step leaves 0012's schema (or the head's)
            assert migrate.current_revision(conn) in ("0012", migrate.head_revision())
        with db.transaction() as s:
            s.delete(s.get(Experiment, oat.id))
        _downgrade(engine, "0011")
        with engine.connect() as conn:
            assert migrate.current_revision(conn) == "0011"
            assert "design" not in {c["name"] for c in inspect(conn).get_columns("experiments")}
            meta = MetaData()
            meta.reflect(conn)
            names = conn.execute(select(meta.tables["experiments"].c.name)).scalars()
            assert sorted(names) == ["a", "b"]
    finally:
        engine.dispose()
