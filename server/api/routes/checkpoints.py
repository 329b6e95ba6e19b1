"""Checkpoint routes of the worker API (``server.stores.checkpoints``, ``.run_states``): the lease
holder stores its run's state and checkpoint, and the attempt that resumes the run fetches them
and the kept log."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header, Request
from fastapi.responses import Response, StreamingResponse
from pydantic import BaseModel
from starlette.concurrency import run_in_threadpool

from server.api.deps import DbDep, LeaseUser
from server.errors import InvalidInput
from server.schemas.common import RunId
from server.stores import checkpoints, run_states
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


class StateStored(BaseModel):
    run_id: int
    sha256: str
    bytes: int


@router.put("/worker/runs/{run_id}/checkpoint/state", status_code=200)
async def put_state(
    run_id: RunId,
    request: Request,
    owner: LeaseUser,
    x_lease_id: LeaseHeader,
    x_state_sha256: Annotated[str, Header(min_length=64, max_length=64)],
) -> StateStored:
    """Store the run's state (``worker.state_container``) as it arrives, before the checkpoint
    that names it; its digest (the body's last 32 bytes) must verify and be ``X-State-Sha256``.
    The body needs a ``Content-Length`` (at most ``max_state_bytes``)."""
    size = int(request.headers.get("content-length") or 0)
    if size <= 0:
        raise InvalidInput("body: a state upload needs its Content-Length")
    db = request.app.state.db
    upload = await run_in_threadpool(
        run_states.Upload, db, run_id, x_lease_id, x_state_sha256, size, owner
    )
    piece = bytearray()
    try:
        async for data in request.stream():
            piece += data
            if len(piece) >= run_states.CHUNK_BYTES:
                await run_in_threadpool(upload.add, bytes(piece))
                piece.clear()
        await run_in_threadpool(upload.add, bytes(piece))
        stored = await run_in_threadpool(upload.finish)
    except BaseException:
        await run_in_threadpool(upload.abort)
        raise
    return StateStored(run_id=run_id, sha256=x_state_sha256, bytes=stored)


@router.get("/worker/runs/{run_id}/checkpoint/state", response_class=StreamingResponse)
def get_state(
    run_id: RunId, db: DbDep, owner: LeaseUser, x_lease_id: LeaseHeader
) -> StreamingResponse:
    """The state the checkpoint this attempt resumes from names, streamed as stored (404 when
    it names none or it is not stored)."""
    chunks, size = run_states.load(db, run_id, x_lease_id, owner)
    return StreamingResponse(
        chunks, media_type="application/octet-stream", headers={"Content-Length": str(size)}
    )
