"""Runs: create, list and filter, details, results, cancel, re-queue, episode-log export."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, Query, Request, Response
from fastapi.responses import StreamingResponse
from pydantic import Field

from server.api.deps import AdminToken, AnyToken, DbDep, SettingsDep
from server.errors import Conflict, InvalidInput
from server.http.strict_query import reject_unknown_query
from server.schemas.common import MAX_INT, Page, RunId
from server.schemas.runs import (
    CurvesPublic,
    RunCreate,
    RunDetail,
    RunPublic,
    RunUpdate,
)
from server.stores import episodes, failures, labels, queue, run_columns, run_query, run_waiting
from server.stores import runs as store
from server.stores.failures import NOT_REQUEUEABLE
from server.stores.protocol_checks import stored_problem
from server.stores.run_status import RunStatus
from worker.settings import Algorithm
from worker.settings_types import Integer

Seed = Annotated[Integer, Field(ge=0, le=2**32 - 1)]

router = APIRouter(prefix="/runs", tags=["runs"], dependencies=[Depends(reject_unknown_query)])


@router.post("", status_code=201)
def create_run(body: RunCreate, db: DbDep, settings: SettingsDep, _: AdminToken) -> RunDetail:
    run = store.create_run(
        db, body.settings, body.experiment_id, body.max_attempts or settings.max_attempts
    )
    return RunDetail.of(run)


@router.get("")
def list_runs(
    request: Request,
    db: DbDep,
    settings: SettingsDep,
    _: AnyToken,
    experiment_id: Annotated[Integer | None, Query(ge=1, le=MAX_INT)] = None,
    algorithm: Algorithm | None = None,
    status: RunStatus | None = None,
    seed: Annotated[list[Seed] | None, Query(description="one or more seeds")] = None,
    iterations: Annotated[Integer | None, Query(ge=1, le=1_000_000)] = None,
    tag: Annotated[str | None, Query(min_length=1, max_length=64)] = None,
    q: Annotated[str | None, Query(max_length=200, description="in names, tags, notes")] = None,
    sort: Annotated[
        str,
        Query(max_length=100, description="a column or setting path; a leading - sorts down"),
    ] = "id",
    offset: Annotated[Integer, Query(ge=0, le=MAX_INT)] = 0,
    limit: Annotated[Integer, Query(ge=1, le=1000)] = 100,
    columns: Annotated[
        str | None,
        Query(
            max_length=2000,
            description="setting paths, comma-separated (learner.gamma,world.grab_radius): "
            "each run's values of them, in its `columns`",
        ),
    ] = None,
) -> Page[RunPublic]:
    """Runs, filtered, searched, sorted and paged; the total counts every match. Any setting
    filters by its dotted path (``?learner.gamma=1.2&world.grab_radius=0.15``), a list setting
    by the whole list (``?world.reset_angles=[0,0.5,0]``); any setting but a list sorts; other
    unknown parameters answer 422; ``columns`` adds chosen settings' values to each run
    (docs/grids.md, "The run list")."""
    shown = run_columns.column_paths(columns)
    repeated = sorted(
        {
            k
            for k, _ in request.query_params.multi_items()
            if "." in k and len(request.query_params.getlist(k)) > 1
        }
    )
    if repeated:
        raise InvalidInput(
            f"{repeated[0]}: given more than once; a setting takes one value "
            "(a list setting the whole list, like world.reset_angles=[0,0.5,0])"
        )
    query = run_query.RunQuery(
        experiment_id=experiment_id,
        algorithm=algorithm,
        status=status,
        seeds=seed or [],
        iterations=iterations,
        tag=tag,
        q=q,
        sort=sort,
        settings={k: v for k, v in request.query_params.items() if "." in k},
    )
    rows, total = store.list_runs(db, query, offset, limit)
    waiting = run_waiting.reasons(db, rows, settings.lease_seconds)
    items = [RunPublic.of(r, waiting[r.id], shown) for r in rows]
    return Page[RunPublic](items=items, total=total, offset=offset, limit=limit)


list_runs.accepts_setting_paths = True  # type: ignore[attr-defined]


@router.patch("/{run_id}")
def update_run(run_id: RunId, body: RunUpdate, db: DbDep, _: AdminToken) -> RunPublic:
    """Rename, tag or annotate a run."""
    return RunPublic.of(labels.update_run(db, run_id, body))


@router.delete("/{run_id}", status_code=204, response_class=Response)
def delete_run(run_id: RunId, db: DbDep, _: AdminToken) -> Response:
    """Delete a run with its episode log and results; a running run answers 409 (cancel it
    first)."""
    labels.delete_run(db, run_id)
    return Response(status_code=204)


@router.get("/{run_id}")
def get_run(run_id: RunId, db: DbDep, settings: SettingsDep, _: AnyToken) -> RunDetail:
    """The run with its settings; a queued one that no connected worker can take says why
    (``waiting_reason``)."""
    run = store.read_run(db, run_id)
    return RunDetail.of(run, run_waiting.reasons(db, [run], settings.lease_seconds)[run.id])


def _checked_result(db: Any, run_id: int, part: str) -> tuple[Any, str | None]:
    """The run's stored ``part`` of its results, and why it fails the completion's checks
    (None if it passes): a result stored before them is answered as skipped, never a 500."""
    settings = store.read_run(db, run_id).settings
    value = getattr(store.get_result(db, run_id), part)
    return value, stored_problem(settings, check=(part,), **{part: value})


@router.get("/{run_id}/curves", response_model_exclude_unset=True)
def get_curves(run_id: RunId, db: DbDep, _: AnyToken) -> CurvesPublic:
    """A finished run's curves; a running one's so far (its worker's last heartbeat's).
    Stored curves that fail the completion's checks are answered empty, ``skipped`` saying why."""
    live = store.read_run(db, run_id).live_curves
    if live is not None:
        return CurvesPublic.model_validate(live)
    curves, why = _checked_result(db, run_id, "curves")
    if why is not None:
        return CurvesPublic(iterations=[], spaces={}, global_=[], skipped=why)
    return CurvesPublic.model_validate(curves)


@router.get("/{run_id}/analysis")
def get_analysis(run_id: RunId, db: DbDep, _: AnyToken) -> dict[str, Any]:
    """The run's policy-size analysis; ``{"skipped": reason}`` for a stored one that fails the
    completion's checks."""
    analysis, why = _checked_result(db, run_id, "analysis")
    return {"skipped": why} if why is not None else analysis


@router.get("/{run_id}/regions")
def get_regions(run_id: RunId, db: DbDep, _: AnyToken) -> dict[str, Any]:
    """The run's interest regions per space; ``{"skipped": reason}`` for stored ones that fail
    the completion's checks."""
    regions, why = _checked_result(db, run_id, "regions")
    return {"skipped": why} if why is not None else regions


@router.post("/{run_id}/cancel")
def cancel_run(run_id: RunId, db: DbDep, _: AdminToken) -> RunPublic:
    return RunPublic.of(queue.cancel(db, run_id))


@router.post("/{run_id}/requeue")
def requeue_run(run_id: RunId, db: DbDep, _: AdminToken) -> RunPublic:
    """A failed or cancelled run, queued again; not one that failed on its settings (409): a
    run is deterministic, so it would fail the same way."""
    run = store.read_run(db, run_id)
    if run.failure_kind in NOT_REQUEUEABLE:
        raise Conflict(
            f"run {run_id} failed on its settings ({failures.summary(run.error)}): "
            "re-queueing it would fail again; launch a run with corrected settings"
        )
    return RunPublic.of(queue.requeue(db, run_id))


MEDIA = {"ndjson": "application/x-ndjson", "csv": "text/csv", "npz": "application/octet-stream"}


@router.get(
    "/{run_id}/episodes",
    response_class=Response,
    responses={200: {"content": {m: {} for m in MEDIA.values()}}},
)
def export_episodes(
    run_id: RunId,
    db: DbDep,
    _: AnyToken,
    format: Literal["ndjson", "csv", "npz"] = "ndjson",
) -> Response:
    """The whole episode log: NDJSON (one record a line) or CSV (one primitive a row), streamed;
    or the ``EpisodeBatch`` ``.npz`` of all records."""
    seqs = episodes.chunk_seqs(db, run_id)
    name = f"run-{run_id}-episodes.{format}"
    run = store.read_run(db, run_id)
    headers = {
        "Content-Disposition": f'attachment; filename="{name}"',
        # What made the log: a file kept without its run still names its world and learner.
        "X-Impb-World": f"{run.world} {run.world_version}",
        "X-Impb-Learner": f"{run.algorithm} {run.learner_version}",
    }
    if format == "npz":
        data = episodes.load_log(db, run_id).to_bytes()
        return Response(data, media_type=MEDIA["npz"], headers=headers)
    batches = episodes.iter_batches(db, run_id, seqs)
    if format == "ndjson":
        lines = episodes.ndjson_lines(batches)
    else:
        lines = episodes.csv_export(db, run_id, batches)
    return StreamingResponse(lines, media_type=MEDIA[format], headers=headers)
