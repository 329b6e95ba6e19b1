"""The worker API: claim a run, heartbeat, upload episode batches, complete, fail, release.

Any valid token may call these (a worker-scope token is made for compute nodes); the list of
workers seen is here too.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header, Path, Request
from fastapi.exceptions import RequestValidationError
from starlette.concurrency import run_in_threadpool

from server.api.deps import AnyToken, DbDep, LeaseUser, SettingsDep
from server.errors import InvalidFields, ProtocolMismatch
from server.schemas.common import MAX_INT, RunId
from server.schemas.runs import RunPublic
from server.schemas.workers import (
    Assignment,
    ClaimRequest,
    ClaimResponse,
    CompleteRequest,
    FailRequest,
    HeartbeatRequest,
    HeartbeatResponse,
    ReleaseRequest,
    UploadResponse,
    WorkerPublic,
)
from server.stores import episodes, queue
from worker.plugins import registry
from worker.protocol import PROTOCOL_VERSION
from worker.settings_types import Integer

router = APIRouter(tags=["workers"])


@router.post("/worker/claim")
def claim(
    body: ClaimRequest, db: DbDep, settings: SettingsDep, principal: AnyToken
) -> ClaimResponse:
    """The oldest queued run for this worker, or none; refused (409) to a worker of another
    protocol version (``protocol_mismatch``) or one holding its bound of runs (``worker_busy``)."""
    if body.protocol != PROTOCOL_VERSION:
        said = (
            "none (a worker from before protocol versions)"
            if body.protocol is None
            else (str(body.protocol))
        )
        raise ProtocolMismatch(
            f"protocol: this server speaks worker protocol {PROTOCOL_VERSION}, the worker "
            f"{said}: install the server's impb-lab version on the worker"
        )
    got = queue.claim(
        db,
        body.worker,
        settings.lease_seconds,
        body.host,
        body.version,
        max_runs=settings.max_runs_per_worker,
        token_id=principal.token_id,
        plugins=registry.installed() if body.plugins is None else body.plugins.model_dump(),
        cpu=body.cpu,
    )
    if got is None:
        return ClaimResponse(assignment=None)
    return ClaimResponse(assignment=Assignment(**got.__dict__))


@router.post("/worker/runs/{run_id}/heartbeat")
def heartbeat(
    run_id: RunId, body: HeartbeatRequest, db: DbDep, settings: SettingsDep, owner: LeaseUser
) -> HeartbeatResponse:
    cancelled, status, expires = queue.heartbeat(
        db,
        run_id,
        body.lease_id,
        settings.lease_seconds,
        iteration=body.iteration,
        rate=body.rate,
        errors=body.errors,
        global_error=body.global_error,
        curves=None if body.curves is None else body.curves.model_dump(by_alias=True),
        phase=body.phase,
        eta_seconds=body.eta_seconds,
        owner=owner,
    )
    return HeartbeatResponse(cancelled=cancelled, status=status, lease_expires_at=expires)


@router.put(
    "/worker/runs/{run_id}/episodes/{seq}",
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {
                "application/octet-stream": {"schema": {"type": "string", "format": "binary"}}
            },
        }
    },
)
async def upload(
    run_id: RunId,
    seq: Annotated[Integer, Path(ge=0, le=MAX_INT)],
    request: Request,
    owner: LeaseUser,
    x_lease_id: Annotated[str, Header(min_length=1, max_length=64)],
) -> UploadResponse:
    """Batch ``seq`` of the run's episode log (``EpisodeBatch.to_bytes``); re-sending it is safe.

    A body over ``max_body_bytes`` is refused with 413 before it is read
    (``server.http.limits``)."""
    data = await request.body()
    stored, records = await run_in_threadpool(
        episodes.store_chunk, request.app.state.db, run_id, x_lease_id, seq, data, owner
    )
    return UploadResponse(seq=seq, stored=stored, records=records)


@router.post("/worker/runs/{run_id}/complete")
def complete(run_id: RunId, body: CompleteRequest, db: DbDep, owner: LeaseUser) -> RunPublic:
    """The run succeeded. Its analysis and regions are checked against its settings
    (``protocol_checks.check_analysis``, ``check_regions``): a 422 names the field, under
    ``body`` as a schema's error would."""
    try:
        run = queue.complete(
            db,
            run_id,
            body.lease_id,
            curves=body.curves.model_dump(by_alias=True),
            analysis=body.analysis,
            regions=body.regions,
            iterations_done=body.iterations_done,
            seconds=body.seconds,
            version=body.version,
            platform=None if body.platform is None else body.platform.model_dump(),
            owner=owner,
        )
    except InvalidFields as exc:
        raise RequestValidationError(
            [{**e, "loc": ["body", *e["loc"]]} for e in exc.errors]
        ) from None
    return RunPublic.of(run)


@router.post("/worker/runs/{run_id}/fail")
def fail(run_id: RunId, body: FailRequest, db: DbDep, owner: LeaseUser) -> RunPublic:
    return RunPublic.of(queue.fail(db, run_id, body.lease_id, body.error, body.kind, owner))


@router.post("/worker/runs/{run_id}/release")
def release(run_id: RunId, body: ReleaseRequest, db: DbDep, owner: LeaseUser) -> RunPublic:
    """A worker stopping (Ctrl-C, end of its Slurm slot) gives its run back to the queue."""
    return RunPublic.of(queue.release(db, run_id, body.lease_id, owner))


@router.get("/workers")
def list_workers(db: DbDep, _: AnyToken) -> list[WorkerPublic]:
    return [WorkerPublic.model_validate(w) for w in queue.list_workers(db)]
