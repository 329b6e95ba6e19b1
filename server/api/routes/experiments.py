"""Experiments: a sweep (algorithms x seeds), its runs' status, aggregated curves, histograms."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Response

from server import aggregate
from server import runs as store
from server.api.deps import AdminToken, AnyToken, DbDep, SettingsDep
from server.schemas.common import MAX_INT, ExperimentId, Page
from server.schemas.experiments import (
    ExperimentCreate,
    ExperimentCurves,
    ExperimentHistograms,
    ExperimentPublic,
)
from server.schemas.runs import RunPublic

router = APIRouter(prefix="/experiments", tags=["experiments"])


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
            "status_counts": {"queued": len(runs)},
            "runs": [RunPublic.of(r) for r in runs],
        }
    )


@router.get("")
def list_experiments(
    db: DbDep,
    _: AnyToken,
    offset: Annotated[int, Query(ge=0, le=MAX_INT)] = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> Page[ExperimentPublic]:
    rows, total, counts = store.list_experiments(db, offset, limit)
    items = [
        ExperimentPublic.model_validate(e).model_copy(update={"status_counts": counts[e.id]})
        for e in rows
    ]
    return Page[ExperimentPublic](items=items, total=total, offset=offset, limit=limit)


@router.get("/{experiment_id}")
def get_experiment(experiment_id: ExperimentId, db: DbDep, _: AnyToken) -> ExperimentPublic:
    with db.transaction(write=False) as s:
        exp = store.get_experiment(s, experiment_id)
        counts = store.status_counts(s, [experiment_id])[experiment_id]
        return ExperimentPublic.model_validate(exp).model_copy(update={"status_counts": counts})


@router.get("/{experiment_id}/curves", response_model=ExperimentCurves)
def get_curves(experiment_id: ExperimentId, db: DbDep, _: AnyToken) -> Response:
    """Mean and std per algorithm, per space and global, on the common evaluation schedule."""
    return Response(
        aggregate.experiment_curves_json(db, experiment_id), media_type="application/json"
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
