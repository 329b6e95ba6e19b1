"""Checkpoint routes of the worker API (``server.stores.checkpoints``): the lease holder stores its
run's checkpoint, and the attempt that resumes the run fetches it and the kept log."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header, Request
from fastapi.responses import Response, StreamingResponse
from pydantic import BaseModel
from starlette.concurrency import run_in_threadpool

from server.api.deps import DbDep, LeaseUser
from server.errors import InvalidInput
from server.schemas.common import RunId
from server.stores import checkpoints
from worker.checkpoint import MAX_CHECKPOINT_BYTES

router = APIRouter(tags=["workers"])
LeaseHeader = Annotated[str, Header(min_length=1, max_length=64)]


class CheckpointStored(BaseModel):
    run_id: int
    iteration: int  # the run resumes from here if its attempt ends early


@router.put("/worker/runs/{run_id}/checkpoint", status_code=200)
async def put_checkpoint(
    run_id: RunId, request: Request, owner: LeaseUser, x_lease_id: LeaseHeader
) -> CheckpointStored:
    """Store the run's checkpoint (``worker.checkpoint`` format; its digest is verified)."""
    if int(request.headers.get("content-length") or 0) > MAX_CHECKPOINT_BYTES:
        raise InvalidInput(f"body: a checkpoint is at most {MAX_CHECKPOINT_BYTES} bytes")
    data = await request.body()
    iteration = await run_in_threadpool(
        checkpoints.store, request.app.state.db, run_id, x_lease_id, data, owner
    )
    return CheckpointStored(run_id=run_id, iteration=iteration)


@router.get("/worker/runs/{run_id}/checkpoint", response_class=Response)
def get_checkpoint(run_id: RunId, db: DbDep, owner: LeaseUser, x_lease_id: LeaseHeader) -> Response:
    """The checkpoint this attempt resumes from, as stored."""
    data = checkpoints.load(db, run_id, x_lease_id, owner)
    return Response(data, media_type="application/json")


@router.get("/worker/runs/{run_id}/checkpoint/log", response_class=StreamingResponse)
def get_kept_log(
    run_id: RunId, db: DbDep, owner: LeaseUser, x_lease_id: LeaseHeader
) -> StreamingResponse:
    """The stored batches this attempt keeps, each as an 8-byte length and the batch's bytes;
    ``X-Next-Seq`` is the sequence number of the attempt's next upload."""
    chunks, next_seq = checkpoints.kept_log(db, run_id, x_lease_id, owner)
    return StreamingResponse(
        chunks, media_type="application/octet-stream", headers={"X-Next-Seq": str(next_seq)}
    )


@router.post("/worker/runs/{run_id}/checkpoint/discard")
def discard_checkpoint(
    run_id: RunId, db: DbDep, owner: LeaseUser, x_lease_id: LeaseHeader
) -> CheckpointStored:
    """Discard the checkpoint (it could not be used): the next attempt starts over."""
    checkpoints.discard(db, run_id, x_lease_id, owner)
    return CheckpointStored(run_id=run_id, iteration=0)
