"""Experiments: a sweep (algorithms x seeds), its runs' status, aggregated curves, histograms."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query, Response
from starlette.concurrency import run_in_threadpool

from server.api.deps import AdminToken, AnyToken, DbDep, SettingsDep
from server.http.strict_query import reject_unknown_query
from server.schemas.claims import ExperimentClaims
from server.schemas.common import MAX_INT, ExperimentId, Page
from server.schemas.experiments import (
    ExperimentCreate,
    ExperimentCurves,
    ExperimentExtend,
    ExperimentHistograms,
    ExperimentProgress,
    ExperimentPublic,
    ExperimentUpdate,
)
from server.schemas.runs import RunPublic
from server.stores import experiment_state, labels
from server.stores import runs as store
from server.stores.run_status import RunStatus
from server.views import aggregate, cells
from server.views import claims as verdicts
from worker.settings_types import Integer

router = APIRouter(
    prefix="/experiments", tags=["experiments"], dependencies=[Depends(reject_unknown_query)]
)


class ExperimentCreated(ExperimentPublic):
    runs: list[RunPublic]


@router.post("", status_code=201)
def create_experiment(
    body: ExperimentCreate, db: DbDep, settings: SettingsDep, _: AdminToken
) -> ExperimentCreated:
    exp, runs = store.create_experiment(db, body, settings.max_attempts)
    return ExperimentCreated.model_validate(
        {
            **ExperimentPublic.model_validate(exp).model_dump(),
            "status_counts": {RunStatus.QUEUED: len(runs)},
            "runs": [RunPublic.of(r) for r in runs],
        }
    )


class ExperimentExtended(ExperimentPublic):
    added: list[RunPublic]


class ExperimentCancelled(ExperimentProgress):
    cancelled: int


@router.get("")
def list_experiments(
    db: DbDep,
    _: AnyToken,
    q: Annotated[str | None, Query(max_length=200, description="in names, tags, notes")] = None,
    tag: Annotated[str | None, Query(min_length=1, max_length=64)] = None,
    offset: Annotated[Integer, Query(ge=0, le=MAX_INT)] = 0,
    limit: Annotated[Integer, Query(ge=1, le=1000)] = 100,
) -> Page[ExperimentPublic]:
    rows, total, counts = store.list_experiments(db, offset, limit, q=q, tag=tag)
    items = [
        ExperimentPublic.model_validate(e).model_copy(update={"status_counts": counts[e.id]})
        for e in rows
    ]
    return Page[ExperimentPublic](items=items, total=total, offset=offset, limit=limit)


@router.get("/{experiment_id}")
def get_experiment(experiment_id: ExperimentId, db: DbDep, _: AnyToken) -> ExperimentPublic:
    exp, counts = store.read_experiment(db, experiment_id)
    return ExperimentPublic.model_validate(exp).model_copy(update={"status_counts": counts})


@router.patch("/{experiment_id}")
def update_experiment(
    experiment_id: ExperimentId, body: ExperimentUpdate, db: DbDep, _: AdminToken
) -> ExperimentPublic:
    """Rename, describe, tag or annotate an experiment."""
    exp = labels.update_experiment(db, experiment_id, body)
    counts = store.experiment_counts(db, experiment_id)
    return ExperimentPublic.model_validate(exp).model_copy(update={"status_counts": counts})


@router.delete("/{experiment_id}", status_code=204, response_class=Response)
def delete_experiment(experiment_id: ExperimentId, db: DbDep, _: AdminToken) -> Response:
    """Delete an experiment, its runs and their logs; 409 while a run is running."""
    labels.delete_experiment(db, experiment_id)
    return Response(status_code=204)


@router.post("/{experiment_id}/extend", status_code=201)
def extend_experiment(
    experiment_id: ExperimentId,
    body: ExperimentExtend,
    db: DbDep,
    settings: SettingsDep,
    _: AdminToken,
) -> ExperimentExtended:
    """More seeds, more values of the grid's paths, more algorithms: the runs the experiment
    lacks are queued (``added``), after the whole extended grid is validated."""
    exp, runs = store.extend_experiment(db, experiment_id, body, settings.max_attempts)
    counts = store.experiment_counts(db, experiment_id)
    return ExperimentExtended.model_validate(
        {
            **ExperimentPublic.model_validate(exp).model_dump(),
            "status_counts": counts,
            "added": [RunPublic.of(r) for r in runs],
        }
    )


@router.post("/{experiment_id}/cancel")
def cancel_experiment(experiment_id: ExperimentId, db: DbDep, _: AdminToken) -> ExperimentCancelled:
    """Cancel every queued or running run of the experiment."""
    n = experiment_state.cancel(db, experiment_id)
    got = experiment_state.progress(db, experiment_id)
    return ExperimentCancelled(**got.model_dump(), cancelled=n)


@router.get("/{experiment_id}/progress")
def get_progress(experiment_id: ExperimentId, db: DbDep, _: AnyToken) -> ExperimentProgress:
    """Runs done of all, iterations done, and the estimated time left."""
    return experiment_state.progress(db, experiment_id)


@router.get("/{experiment_id}/curves", response_model=ExperimentCurves)
async def get_curves(experiment_id: ExperimentId, db: DbDep, _: AnyToken) -> Response:
    """Mean and std per algorithm, per space and global, on the common evaluation schedule."""
    # Async: an answer fresh in the cache is sent without a query or a thread hop (under uploads
    # every hop and every database call waits for the interpreter lock); else one hop.
    data = aggregate.fresh_curves_json(db, experiment_id)
    if data is None:
        data = await run_in_threadpool(aggregate.experiment_curves_json, db, experiment_id)
    return Response(data, media_type="application/json")


@router.get(
    "/{experiment_id}/cells",
    responses={200: {"description": "the table by (algorithm, cell)"}},
)
def get_cells(experiment_id: ExperimentId, db: DbDep, _: AnyToken) -> Response:
    """One row per (algorithm, grid cell): its cell's values (only the grid paths the algorithm
    reads), runs and runs done, final errors per space and global (mean, std, n over finished
    runs); ``best`` names, for each column, the row(s) of least mean."""
    return Response(cells.table_json(db, experiment_id), media_type="application/json")


@router.get(
    "/{experiment_id}/cells.csv",
    response_class=Response,
    responses={200: {"content": {"text/csv": {}}}},
)
def export_cells(experiment_id: ExperimentId, db: DbDep, _: AnyToken) -> Response:
    """The table by cell as CSV (a factor an algorithm does not read says ``(not read)``)."""
    return Response(
        cells.table_csv(db, experiment_id),
        media_type="text/csv",
        headers={
            "Content-Disposition": f'attachment; filename="experiment-{experiment_id}-cells.csv"'
        },
    )


@router.get("/{experiment_id}/cell-curves")
def get_cell_curves(experiment_id: ExperimentId, db: DbDep, _: AnyToken) -> Response:
    """Curves per (algorithm, cell): mean and std over the cell's finished runs, on the
    iterations all of them have, global and per space."""
    return Response(cells.curves_json(db, experiment_id), media_type="application/json")


@router.get("/{experiment_id}/cell-histograms")
def get_cell_histograms(experiment_id: ExperimentId, db: DbDep, _: AnyToken) -> Response:
    """Policy-size histograms per (algorithm, cell) over the cell's finished runs (the same
    keys as ``/cells`` and ``/cell-curves``)."""
    return Response(cells.histograms_json(db, experiment_id), media_type="application/json")


@router.get("/{experiment_id}/claims", response_model=ExperimentClaims)
def get_claims(experiment_id: ExperimentId, db: DbDep, _: AnyToken) -> Response:
    """The paper's claims per IM-PB cell, each against SAGG-RIAC's matching cell and the
    baselines' (docs/model.md, "Reading the claims"): verdicts with their p, finished runs only.
    404 for an experiment whose world declares no claims (only the arm's experiments have any)."""
    return Response(
        verdicts.experiment_claims_json(db, experiment_id), media_type="application/json"
    )


@router.get("/{experiment_id}/histograms")
def get_histograms(experiment_id: ExperimentId, db: DbDep, _: AnyToken) -> ExperimentHistograms:
    return aggregate.experiment_histograms(db, experiment_id)


@router.get(
    "/{experiment_id}/curves.csv",
    response_class=Response,
    responses={200: {"content": {"text/csv": {}}}},
)
def export_curves(experiment_id: ExperimentId, db: DbDep, _: AnyToken) -> Response:
    """Every finished run's curves: one row per run and evaluation point."""
    return Response(
        aggregate.curves_csv(db, experiment_id),
        media_type="text/csv",
        headers={
            "Content-Disposition": f'attachment; filename="experiment-{experiment_id}-curves.csv"'
        },
    )
