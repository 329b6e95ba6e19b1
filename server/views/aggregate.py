"""An experiment's curves and policy-size histograms, aggregated per algorithm.

Only finished runs (those with results) count. Curves are compared on the evaluation points that
every such run has (a sweep shares its schedule, so this is the schedule), and summarised by the
mean and the sample standard deviation over runs (ddof=1; 0 for a single run).
"""

from __future__ import annotations

import csv
import io
import json
import time
import warnings
from collections import defaultdict
from dataclasses import dataclass
from typing import Any

import numpy as np
from sqlalchemy import event, func, select
from sqlalchemy.orm import ORMExecuteState, Session

from server.db.cache import CacheUse
from server.db.models import Experiment, Run, RunResult
from server.db.session import Database
from server.schemas.experiments import (
    AlgorithmCurves,
    AlgorithmHistograms,
    ExperimentCurves,
    ExperimentHistograms,
    MeanStd,
    SizeHistogram,
    SkippedResult,
)
from server.stores.protocol_checks import stored_problem
from server.stores.run_status import RunStatus
from server.stores.runs import get_experiment
from server.views.world_spaces import column_names, experiment_spaces
from worker.numerics.sample_std import sample_std


def _results(
    db: Database, experiment_id: int, column: Any, check: str
) -> tuple[list[tuple[int, str, int, Any]], list[SkippedResult]]:
    """The finished runs' ``column`` (``check`` names it: curves or analysis), and the runs
    left out because what they stored fails the completion's checks (``stored_problem``)."""
    with db.transaction(write=False) as s:
        get_experiment(s, experiment_id)
        rows = s.execute(
            select(Run.id, Run.algorithm, Run.seed, column, Run.settings)
            .join(RunResult, RunResult.run_id == Run.id)
            # Only finished runs: a running run's curves so far are stored as its curves too.
            .where(Run.experiment_id == experiment_id, Run.status == RunStatus.SUCCEEDED)
            .order_by(Run.id)
        ).all()
    kept: list[tuple[int, str, int, Any]] = []
    skipped: list[SkippedResult] = []
    for run_id, algorithm, seed, value, settings in rows:
        why = stored_problem(settings, check=(check,), **{check: value})
        if why is None:
            kept.append((run_id, algorithm, seed, value))
        else:
            skipped.append(SkippedResult(run_id=run_id, reason=why))
    return kept, skipped


def common_points(curves: list[dict[str, Any]]) -> list[int]:
    """The evaluation points every curve has (runs of one group share their schedule)."""
    if not curves:
        return []
    common = set(curves[0].get("iterations", []))
    for c in curves[1:]:
        common &= set(c.get("iterations", []))
    return sorted(common)


def series_on(curve: dict[str, Any], key: str | None, points: list[int]) -> np.ndarray:
    """One curve (a space's, or global for ``key`` None) at ``points`` (from ``common_points``),
    NaN where it has no value."""
    values = curve.get("global", []) if key is None else curve.get("spaces", {}).get(key, [])
    its = curve.get("iterations", [])
    if its == points and len(values) == len(points):  # the usual case: the shared schedule
        return np.array([np.nan if v is None else v for v in values], dtype=float)
    index = {it: i for i, it in enumerate(its)}
    out = np.full(len(points), np.nan)
    for j, p in enumerate(points):
        i = index[p]
        if i < len(values) and values[i] is not None:
            out[j] = values[i]
    return out


def _mean_std(matrix: np.ndarray) -> MeanStd:
    """Mean and sample standard deviation (``ddof=1``) over runs, per column, as everywhere in
    the project (``impb reproduce``'s table and figures); 0 where one run has a value."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns give NaN, sent as null
        mean = np.nanmean(matrix, axis=0)
        lo = np.nanmin(matrix, axis=0)
        hi = np.nanmax(matrix, axis=0)
    std = sample_std(matrix)
    count = np.sum(~np.isnan(matrix), axis=0)
    return MeanStd(
        mean=_list(mean),
        std=_list(std),
        min=_list(lo),
        max=_list(hi),
        count=[int(n) for n in count],
    )


def _list(a: np.ndarray) -> list[float | None]:
    return [None if np.isnan(v) else float(v) for v in a]


@dataclass(frozen=True)
class Signature:
    """What an experiment's derived answers depend on, read in one aggregate query.

    ``results`` changes whenever a run of the experiment gains or loses its results (a run's
    results are final once it succeeded: only a failed or cancelled run is re-queued): the
    curves and histograms read nothing else. ``runs`` (count and sum of ids per status) and
    ``grid`` change with any run's status and with the grid: the by-cell views and the claims
    count runs per cell as well. One query per poll, the experiment's existence included (a
    row per status, none for an unknown id): the dashboard polls while workers upload, and each
    query is a few database calls, each of which can wait for the interpreter lock behind an
    upload.
    """

    results: tuple[int, int, int | None]  # runs with results: count, sum of ids, largest id
    runs: tuple[tuple[str, int, int], ...]  # per status: runs, sum of their ids
    grid: str  # the experiment's grid, as canonical JSON


def signature(db: Database, experiment_id: int) -> Signature:
    """The experiment's ``Signature``; ``NotFound`` for an unknown id."""
    with db.transaction(write=False) as s:
        rows = s.execute(
            select(
                Run.status,
                func.count(Run.id),
                func.coalesce(func.sum(Run.id), 0),
                func.count(RunResult.run_id),
                func.coalesce(func.sum(RunResult.run_id), 0),
                func.max(RunResult.run_id),
                Experiment.grid,
            )
            .select_from(Experiment)
            .outerjoin(Run, Run.experiment_id == Experiment.id)
            .outerjoin(RunResult, RunResult.run_id == Run.id)
            .where(Experiment.id == experiment_id)
            .group_by(Experiment.id, Run.status)
        ).all()
        if not rows:
            get_experiment(s, experiment_id)  # NotFound, with the service's one message
    largest = [r[5] for r in rows if r[5] is not None]
    return Signature(
        results=(
            sum(int(r[3]) for r in rows),
            sum(int(r[4]) for r in rows),
            max(largest) if largest else None,
        ),
        runs=tuple(sorted((r[0], int(r[1]), int(r[2])) for r in rows if r[0] is not None)),
        grid=json.dumps(rows[0][6], sort_keys=True),
    )


FRESH_SECONDS = 1.0  # an answer checked against the database this recently is served as is
_TOUCHED = "impb_results_touched"  # Session.info flag: this transaction changed results
_epochs: dict[str, object] = {}  # database URL -> a token replaced by every commit that did


@dataclass(frozen=True)
class _Entry:
    results: tuple[int, int, int | None]  # the signature's ``results`` when it was read
    data: bytes
    epoch: object  # the token when the signature was read
    checked: float  # time.monotonic() when it was read


# Each experiment's serialized curves, by experiment id, with what they were computed from.
CURVES: CacheUse[int, _Entry] = CacheUse("experiment curves", max_size=256)


@event.listens_for(Session, "after_flush")
def _flushed(session: Session, _context: Any) -> None:
    """Objects: a run result added, changed or deleted, a run or an experiment deleted."""
    results = any(isinstance(o, RunResult) for o in (*session.new, *session.dirty))
    if results or any(isinstance(o, RunResult | Run | Experiment) for o in session.deleted):
        session.info[_TOUCHED] = True


@event.listens_for(Session, "do_orm_execute")
def _executed(state: ORMExecuteState) -> None:
    """Bulk statements: any on run results, a delete of runs or experiments."""
    if not (state.is_update or state.is_delete):
        return
    name = getattr(getattr(state.statement, "table", None), "name", None)
    deleted = (Run.__tablename__, Experiment.__tablename__)
    if name == RunResult.__tablename__ or (state.is_delete and name in deleted):
        state.session.info[_TOUCHED] = True


@event.listens_for(Session, "after_commit")
def _committed(session: Session) -> None:
    if session.info.pop(_TOUCHED, False):
        bind = session.get_bind()
        _epochs[str(bind.engine.url)] = object()


@event.listens_for(Session, "after_rollback")
def _rolled_back(session: Session) -> None:
    session.info.pop(_TOUCHED, None)


def fresh_curves_json(db: Database, experiment_id: int) -> bytes | None:
    """The cached answer if no commit of this process changed results since it was checked
    and it was checked against the database less than ``FRESH_SECONDS`` ago; else None.

    No query and no thread: the dashboards' polls while workers upload mostly end here. A
    completion in this process is seen at once (its commit replaces the epoch); one made by
    another server process on the same database (``uvicorn --workers N``) within
    ``FRESH_SECONDS``, when the check runs again.
    """
    hit = db.cache_of(CURVES).get(experiment_id)
    if hit is None or hit.epoch is not _epochs.get(str(db.engine.url)):
        return None
    return hit.data if time.monotonic() - hit.checked < FRESH_SECONDS else None


def experiment_curves_json(db: Database, experiment_id: int) -> bytes:
    """``experiment_curves`` serialized, cached until a run of the experiment finishes.

    The dashboard polls this while workers upload; recomputing and re-serializing 20 runs'
    curves on every poll is most of its cost, and they only change when a run completes.
    """
    epoch = _epochs.setdefault(str(db.engine.url), object())  # before the reads: see above
    checked = time.monotonic()
    results = signature(db, experiment_id).results
    cache = db.cache_of(CURVES)
    hit = cache.get(experiment_id)
    if hit is not None and hit.results == results:
        data = hit.data
    else:
        data = experiment_curves(db, experiment_id).model_dump_json(by_alias=True).encode()
    cache.put(experiment_id, _Entry(results, data, epoch, checked))
    return data


def experiment_curves(db: Database, experiment_id: int) -> ExperimentCurves:
    rows, skipped = _results(db, experiment_id, RunResult.curves, "curves")
    points = common_points([r[3] for r in rows])
    groups: dict[str, list[tuple[int, dict[str, Any]]]] = defaultdict(list)
    for run_id, algorithm, _seed, curves in rows:
        groups[algorithm].append((run_id, curves))
    out: dict[str, AlgorithmCurves] = {}
    for algorithm, members in groups.items():
        names = sorted({k for _, c in members for k in c.get("spaces", {})})
        spaces = {
            name: _mean_std(np.array([series_on(c, name, points) for _, c in members]))
            for name in names
        }
        glob = _mean_std(np.array([series_on(c, None, points) for _, c in members]))
        out[algorithm] = AlgorithmCurves(
            runs=len(members), run_ids=[i for i, _ in members], spaces=spaces, global_=glob
        )
    return ExperimentCurves(
        experiment_id=experiment_id, iterations=points, algorithms=out, skipped=skipped
    )


def experiment_histograms(db: Database, experiment_id: int) -> ExperimentHistograms:
    rows, skipped = _results(db, experiment_id, RunResult.analysis, "analysis")
    groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for _run_id, algorithm, _seed, analysis in rows:
        groups[algorithm].append(analysis or {})
    out: dict[str, AlgorithmHistograms] = {}
    for algorithm, analyses in groups.items():
        per_space: dict[str, dict[int, int]] = defaultdict(lambda: defaultdict(int))
        for a in analyses:
            for name, h in a.get("spaces", {}).items():
                for size, count in zip(h.get("sizes", []), h.get("counts", []), strict=False):
                    per_space[name][int(size)] += int(count)
        spaces = {}
        for name, counts in sorted(per_space.items()):
            sizes = list(range(1, max(counts) + 1)) if counts else []
            summed = [counts.get(k, 0) for k in sizes]
            total = sum(summed) or 1
            spaces[name] = SizeHistogram(
                sizes=sizes,
                counts=summed,
                mean=[c / len(analyses) for c in summed],
                fraction=[c / total for c in summed],
            )
        out[algorithm] = AlgorithmHistograms(runs=len(analyses), spaces=spaces)
    return ExperimentHistograms(experiment_id=experiment_id, algorithms=out, skipped=skipped)


def curves_csv(db: Database, experiment_id: int) -> str:
    """Every finished run's curves, one row per (run, evaluation point); a run whose stored
    curves fail their checks is left out (the JSON view lists it under ``skipped``)."""
    rows, _skipped = _results(db, experiment_id, RunResult.curves, "curves")
    names = sorted({k for r in rows for k in r[3].get("spaces", {})})
    header = column_names(experiment_spaces(db, experiment_id))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        ["run_id", "algorithm", "seed", "iteration", *[header.get(n, n) for n in names], "global"]
    )
    for run_id, algorithm, seed, curves in rows:
        its = curves.get("iterations", [])
        series = [curves.get("spaces", {}).get(n, []) for n in names] + [curves.get("global", [])]
        for i, it in enumerate(its):
            vals = [s[i] if i < len(s) and s[i] is not None else "" for s in series]
            w.writerow([run_id, algorithm, seed, it, *vals])
    return buf.getvalue()
