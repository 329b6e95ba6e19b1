"""Creating, finding and listing runs and experiments (the queue's transitions are in ``queue``)."""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from server.db.models import Experiment, Run, RunResult
from server.db.session import Database, utcnow
from server.errors import InvalidInput, NotFound
from server.schemas.experiments import MAX_SWEEP, ExperimentCreate
from worker.protocol import PACKAGE_VERSION, RunSettings


def _new_run(settings: RunSettings, experiment_id: int | None, max_attempts: int) -> Run:
    now = utcnow()
    return Run(
        experiment_id=experiment_id,
        algorithm=settings.algorithm,
        seed=settings.seed,
        iterations=settings.iterations,
        settings=settings.model_dump(mode="json"),
        status="queued",
        attempts=0,
        max_attempts=max_attempts,
        created_at=now,
        queued_at=now,
        iteration=0,
        records=0,
        next_seq=0,
        package_version=PACKAGE_VERSION,
    )


def create_run(
    db: Database, settings: RunSettings, experiment_id: int | None, max_attempts: int
) -> Run:
    with db.transaction() as s:
        if experiment_id is not None and s.get(Experiment, experiment_id) is None:
            raise NotFound(f"experiment {experiment_id} not found")
        run = _new_run(settings, experiment_id, max_attempts)
        s.add(run)
        s.flush()
        return run


def create_experiment(
    db: Database, body: ExperimentCreate, max_attempts: int
) -> tuple[Experiment, list[Run]]:
    """An experiment and its runs, algorithm-major (all seeds of the first algorithm first)."""
    if body.size() > MAX_SWEEP:
        raise InvalidInput(f"algorithms x seeds: {body.size()} runs, at most {MAX_SWEEP}")
    shared = body.settings.model_dump(mode="json")
    with db.transaction() as s:
        exp = Experiment(
            name=body.name,
            description=body.description,
            algorithms=list(body.algorithms),
            seeds=list(body.seeds),
            settings=shared,
            created_at=utcnow(),
        )
        s.add(exp)
        s.flush()
        runs = []
        for algorithm in body.algorithms:
            for seed in body.seeds:
                settings = RunSettings(algorithm=algorithm, seed=seed, **body.settings.__dict__)
                runs.append(_new_run(settings, exp.id, body.max_attempts or max_attempts))
        s.add_all(runs)
        s.flush()
        return exp, runs


def get_run(s: Session, run_id: int) -> Run:
    run = s.get(Run, run_id)
    if run is None:
        raise NotFound(f"run {run_id} not found")
    return run


def get_experiment(s: Session, experiment_id: int) -> Experiment:
    exp = s.get(Experiment, experiment_id)
    if exp is None:
        raise NotFound(f"experiment {experiment_id} not found")
    return exp


def status_counts(s: Session, experiment_ids: Sequence[int]) -> dict[int, dict[str, int]]:
    out: dict[int, dict[str, int]] = {i: {} for i in experiment_ids}
    if not experiment_ids:
        return out
    rows = s.execute(
        select(Run.experiment_id, Run.status, func.count())
        .where(Run.experiment_id.in_(experiment_ids))
        .group_by(Run.experiment_id, Run.status)
    )
    for exp_id, status, n in rows:
        out[exp_id][status] = n
    return out


def list_runs(
    db: Database,
    *,
    experiment_id: int | None,
    algorithm: str | None,
    status: str | None,
    offset: int,
    limit: int,
) -> tuple[list[Run], int]:
    conditions = []
    if experiment_id is not None:
        conditions.append(Run.experiment_id == experiment_id)
    if algorithm is not None:
        conditions.append(Run.algorithm == algorithm)
    if status is not None:
        conditions.append(Run.status == status)
    with db.transaction(write=False) as s:
        total = s.scalar(select(func.count()).select_from(Run).where(*conditions)) or 0
        rows = s.scalars(
            select(Run).where(*conditions).order_by(Run.id).offset(offset).limit(limit)
        )
        return list(rows), total


def list_experiments(db: Database, offset: int, limit: int) -> tuple[list[Experiment], int, dict]:
    with db.transaction(write=False) as s:
        total = s.scalar(select(func.count()).select_from(Experiment)) or 0
        rows = list(
            s.scalars(select(Experiment).order_by(Experiment.id).offset(offset).limit(limit))
        )
        counts = status_counts(s, [e.id for e in rows])
        return rows, total, counts


def get_result(db: Database, run_id: int) -> RunResult:
    with db.transaction(write=False) as s:
        run = get_run(s, run_id)
        result = s.get(RunResult, run_id)
        if result is None:
            raise NotFound(f"run {run_id} has no results yet (status {run.status})")
        return result
