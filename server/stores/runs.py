"""Creating, finding and listing runs and experiments (the queue's transitions are in ``queue``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from sqlalchemy import ColumnElement, func, select
from sqlalchemy.orm import Session

from server.db.models import Experiment, Run, RunResult
from server.db.session import Database, utcnow
from server.errors import Conflict, InvalidInput, NotFound
from server.schemas.experiments import ExperimentCreate, ExperimentExtend
from server.stores import plugin_versions, run_query
from server.stores.plugin_versions import Installed
from server.stores.run_status import RunStatus
from worker import grid as grids
from worker.protocol import PACKAGE_VERSION
from worker.settings import DEFAULT_WORLD, RunSettings


def _new_run(
    settings: RunSettings,
    experiment_id: int | None,
    max_attempts: int,
    plugins: Installed,
    cell: dict[str, Any] | None = None,
) -> Run:
    """A queued run of ``settings``, recording its world and the versions ``plugins`` give its
    world and learner (its experiment's, or the registry's)."""
    now = utcnow()
    world_version, learner_version = plugin_versions.run_versions(
        plugins, settings.world_name, settings.algorithm
    )
    return Run(
        experiment_id=experiment_id,
        world=settings.world_name,
        world_version=world_version,
        learner_version=learner_version,
        cell=cell or {},
        tags=[],
        notes="",
        algorithm=settings.algorithm,
        seed=settings.seed,
        iterations=settings.iterations,
        settings=settings.model_dump(mode="json"),
        status=RunStatus.QUEUED,
        attempts=0,
        max_attempts=max_attempts,
        created_at=now,
        queued_at=now,
        iteration=0,
        records=0,
        next_seq=0,
        package_version=PACKAGE_VERSION,
    )


def _plan(
    base: dict[str, Any],
    grid: dict[str, list[Any]],
    algorithms: Sequence[str],
    seeds: list[int],
    design: str,
) -> list[grids.PlannedRun]:
    """The runs of a whole grid, validated before anything is written (422 naming the path)."""
    try:
        return grids.plan(base, grid, algorithms, seeds, grids.check_design(design))
    except grids.GridError as exc:
        raise InvalidInput(str(exc)) from None


def create_run(
    db: Database, settings: RunSettings, experiment_id: int | None, max_attempts: int
) -> Run:
    try:
        grids.cross_check(settings)
    except grids.GridError as exc:
        raise InvalidInput(f"settings.{exc}") from None
    with db.transaction() as s:
        if experiment_id is None:
            plugins = plugin_versions.started_with(settings.world_name, [settings.algorithm])
        else:
            exp = get_experiment(s, experiment_id)
            plugins = plugin_versions.extended(
                exp.plugins, settings.world_name, [settings.algorithm]
            )
            if plugins != exp.plugins:
                exp.plugins = plugins
        run = _new_run(settings, experiment_id, max_attempts, plugins)
        s.add(run)
        s.flush()
        return run


def create_experiment(
    db: Database, body: ExperimentCreate, max_attempts: int
) -> tuple[Experiment, list[Run]]:
    """An experiment and its runs, algorithm-major, then cell, then seed. The whole grid is
    validated first: nothing is written unless every run can be queued."""
    shared = body.settings.model_dump(mode="json")
    grid = _normalized(body.grid)
    planned = _plan(shared, grid, body.algorithms, body.seeds, body.design)
    plugins = plugin_versions.started_with(body.settings.world_name, body.algorithms)
    with db.transaction() as s:
        exp = Experiment(
            plugins=plugins,
            name=body.name,
            description=body.description,
            algorithms=list(body.algorithms),
            seeds=list(body.seeds),
            settings=shared,
            grid=grid,
            design=body.design,
            tags=list(body.tags),
            notes=body.notes,
            created_at=utcnow(),
        )
        s.add(exp)
        s.flush()
        attempts = body.max_attempts or max_attempts
        runs = [_new_run(p.settings, exp.id, attempts, plugins, p.cell) for p in planned]
        s.add_all(runs)
        s.flush()
        return exp, runs


def _normalized(grid: dict[str, list[Any]]) -> dict[str, list[Any]]:
    try:
        return grids.normalize(grid)
    except grids.GridError as exc:
        raise InvalidInput(str(exc)) from None


def extend_experiment(
    db: Database, experiment_id: int, body: ExperimentExtend, max_attempts: int
) -> tuple[Experiment, list[Run]]:
    """Queue the runs an extended grid (more seeds, values, algorithms) adds, in the
    experiment's own design; the runs already there are kept as they are. Validated as a
    whole, like a new experiment."""
    with db.transaction(write=False) as s:
        exp = get_experiment(s, experiment_id)
        old_grid, shared, design = dict(exp.grid or {}), dict(exp.settings), exp.design
        algorithms, seeds = list(exp.algorithms), list(exp.seeds)
    try:
        grid = grids.merge(old_grid, _normalized(body.grid))
    except grids.GridError as exc:
        raise InvalidInput(str(exc)) from None
    algorithms += [a for a in body.algorithms if a not in algorithms]
    seeds += [x for x in body.seeds if x not in seeds]
    planned = _plan(shared, grid, algorithms, seeds, design)
    with db.transaction() as s:
        exp = get_experiment(s, experiment_id)
        if (exp.grid or {}) != old_grid or list(exp.seeds) != seeds[: len(exp.seeds)]:
            raise Conflict(f"experiment {experiment_id} was extended meanwhile: try again")
        have = {
            (a, grids.cell_key(c or {}), seed)
            for a, c, seed in s.execute(
                select(Run.algorithm, Run.cell, Run.seed).where(Run.experiment_id == experiment_id)
            )
        }
        attempts = s.scalar(
            select(func.max(Run.max_attempts)).where(Run.experiment_id == experiment_id)
        )
        exp.grid, exp.algorithms, exp.seeds = grid, algorithms, seeds
        world = shared.get("world_name", DEFAULT_WORLD)
        plugins = plugin_versions.extended(exp.plugins, world, algorithms)
        if plugins != exp.plugins:
            exp.plugins = plugins
        new = [p for p in planned if p.key not in have]
        runs = [
            _new_run(p.settings, exp.id, attempts or max_attempts, plugins, p.cell) for p in new
        ]
        s.add_all(runs)
        s.flush()
        return exp, runs


def read_run(db: Database, run_id: int) -> Run:
    """The run's row, read in a transaction of its own (``NotFound`` if there is none)."""
    with db.transaction(write=False) as s:
        return get_run(s, run_id)


def run_exists(db: Database, run_id: int) -> bool:
    with db.transaction(write=False) as s:
        return s.get(Run, run_id) is not None


def experiment_exists(db: Database, experiment_id: int) -> bool:
    with db.transaction(write=False) as s:
        return s.get(Experiment, experiment_id) is not None


def read_experiment(db: Database, experiment_id: int) -> tuple[Experiment, dict[str, int]]:
    """The experiment's row and its runs' count per status, read in one transaction."""
    with db.transaction(write=False) as s:
        exp = get_experiment(s, experiment_id)
        return exp, status_counts(s, [experiment_id])[experiment_id]


def experiment_counts(db: Database, experiment_id: int) -> dict[str, int]:
    """The experiment's runs' count per status (an unknown id has none)."""
    with db.transaction(write=False) as s:
        return status_counts(s, [experiment_id])[experiment_id]


def list_runs(
    db: Database, query: run_query.RunQuery, offset: int, limit: int
) -> tuple[list[Run], int]:
    """One page of the runs ``query`` selects, and the total it matches."""
    with db.transaction(write=False) as s:
        return run_query.page(s, query, offset, limit)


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
        assert exp_id is not None  # the IN clause keeps only the given (non-NULL) ids
        out[exp_id][status] = n
    return out


def list_experiments(
    db: Database, offset: int, limit: int, *, q: str | None = None, tag: str | None = None
) -> tuple[list[Experiment], int, dict]:
    for name, text in (("q", q), ("tag", tag)):
        if text and "\x00" in text:
            raise InvalidInput(f"{name}: must not contain the NUL character")
    where: list[ColumnElement[bool]] = []
    dialect = db.engine.dialect.name
    if q:
        texts = [Experiment.name, Experiment.description, Experiment.notes]
        where.append(run_query.search(texts, Experiment.tags, dialect, q))
    if tag:
        where.append(run_query.tagged(Experiment.tags, dialect, tag))
    with db.transaction(write=False) as s:
        total = s.scalar(select(func.count()).select_from(Experiment).where(*where)) or 0
        rows = list(
            s.scalars(
                select(Experiment).where(*where).order_by(Experiment.id).offset(offset).limit(limit)
            )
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
