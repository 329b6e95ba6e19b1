"""A run's episode log: stored one uploaded batch per row, read back batch by batch.

A worker sends batch ``seq`` (0, 1, 2, ...) in order; a batch sent twice (the answer was lost,
the worker retried) is recognised by its sequence number and content digest and stored once.
Any other batch must hold the run's next iterations, with its world's widths and finite numbers
(``server.stores.protocol_checks.check_batch``): the stored log is always iterations 1..records.
Exports stream one batch at a time, so a 25,000-iteration log is never all in memory as JSON.
"""

from __future__ import annotations

import csv
import io
import itertools
from collections.abc import Iterator, Sequence

import numpy as np
from pydantic import ValidationError
from sqlalchemy import select

from server.db.models import EpisodeChunk, Run
from server.db.session import Database
from server.errors import Conflict, InvalidInput, NotFound
from server.stores.episode_ndjson import ndjson_bytes
from server.stores.protocol_checks import check_batch, read_batch, run_settings
from server.stores.queue import LeaseOwner, leased_run
from server.stores.runs import get_run
from worker.plugins import registry
from worker.plugins.declarations import RecordField, WorldShape
from worker.protocol import EXPLORATIONS, STRATEGIES, BatchLayout, EpisodeBatch, layout_of
from worker.settings import DEFAULT_WORLD, run_shape

OF_SHAPE = -1
"""``csv_lines``' and ``csv_header``'s default width: the shape's policy size."""


def store_chunk(
    db: Database,
    run_id: int,
    lease_id: str,
    seq: int,
    data: bytes,
    owner: LeaseOwner | None = None,
) -> tuple[bool, int]:
    """Store upload ``seq`` of a run; returns (stored, records so far); False: a duplicate.

    The body is parsed against the run's settings (``read_batch``: headers first) outside the
    write transaction, so the run's lock is held only to compare and store."""
    with db.transaction(write=False) as s:
        settings = run_settings(get_run(s, run_id).settings)
    batch = read_batch(data, settings)
    if len(batch) == 0:
        raise InvalidInput("body: episode batch: no records")
    digest = batch.digest()
    with db.transaction() as s:
        run = leased_run(s, run_id, lease_id, owner)
        existing = s.get(EpisodeChunk, (run_id, seq))
        if existing is not None:
            if existing.digest == digest:
                return False, run.records
            raise Conflict(f"seq: upload {seq} of run {run_id} was stored with other content")
        if seq != run.next_seq:
            raise Conflict(f"seq: expected upload {run.next_seq} of run {run_id}, got {seq}")
        check_batch(batch, settings, run.records)
        s.add(
            EpisodeChunk(
                run_id=run_id,
                seq=seq,
                first_iteration=int(batch.iteration[0]),
                count=len(batch),
                digest=digest,
                data=data,
            )
        )
        run.next_seq = seq + 1
        run.records = run.records + len(batch)
        return True, run.records


def chunk_seqs(db: Database, run_id: int) -> list[int]:
    with db.transaction(write=False) as s:
        if s.get(Run, run_id) is None:
            raise NotFound(f"run {run_id} not found")
        return list(
            s.scalars(
                select(EpisodeChunk.seq)
                .where(EpisodeChunk.run_id == run_id)
                .order_by(EpisodeChunk.seq)
            )
        )


def iter_batches(
    db: Database, run_id: int, seqs: list[int], layout: BatchLayout | None = None
) -> Iterator[EpisodeBatch]:
    """The run's batches in order, each read in its own short transaction and checked against
    the run's layout (``layout``; None: the run's own, ``run_layout``).

    A run re-queued while it is read (a new attempt deletes the old chunks) would give a log
    cut short or mixing two attempts: that raises ``Conflict`` instead (before the first byte of
    an export it is a 409; in mid-stream the response is aborted, never a silent short 200).
    """
    if layout is None:
        layout = run_layout(db, run_id)
    first = True
    attempt: str | None = None  # the lease of the attempt being read identifies it
    for seq in seqs:
        with db.transaction(write=False) as s:
            now = s.scalar(select(Run.lease_id).where(Run.id == run_id))
            data = s.scalar(
                select(EpisodeChunk.data).where(
                    EpisodeChunk.run_id == run_id, EpisodeChunk.seq == seq
                )
            )
        if first:
            attempt, first = now, False
        if data is None or now != attempt:
            raise Conflict(f"run {run_id} was re-queued while its log was read: read it again")
        yield EpisodeBatch.from_bytes(bytes(data), layout)


def load_log(db: Database, run_id: int) -> EpisodeBatch:
    """The run's whole log as one batch (of its layout's widths when it has no records)."""
    layout = run_layout(db, run_id)
    seqs = chunk_seqs(db, run_id)
    return EpisodeBatch.concatenate(list(iter_batches(db, run_id, seqs, layout)), layout)


def run_layout(db: Database, run_id: int) -> BatchLayout | None:
    """The run's batch layout (``worker.protocol.layout_of``: its world's widths, its learner's
    record fields); None for stored settings that ``RunSettings`` refuses, whose batches are
    then read as they describe themselves (they were checked when stored)."""
    with db.transaction(write=False) as s:
        stored = get_run(s, run_id).settings
    try:
        return layout_of(run_settings(stored))
    except ValidationError:
        return None


def run_shape_of(db: Database, run_id: int) -> WorldShape | None:
    """The run's world's shape (``run_shape``); None for stored settings ``RunSettings``
    refuses."""
    with db.transaction(write=False) as s:
        stored = get_run(s, run_id).settings
    try:
        return run_shape(run_settings(stored))
    except ValidationError:
        return None


def ndjson_lines(batches: Iterator[EpisodeBatch]) -> Iterator[bytes]:
    """One JSON object a record (``EpisodeRecord.to_json``), one bytes chunk a batch.

    Byte for byte what ``json.dumps(record.to_json())`` gives for each record, a batch at a
    time (``server.stores.episode_ndjson``, which says how). A NaN in a policy would have been a
    bare ``NaN``, which is not JSON; it is ``null`` here, as an unreached outcome is.
    """
    for batch in batches:
        if len(batch) == 0:
            continue
        yield ndjson_bytes(batch)


def policy_width(db: Database, run_id: int) -> int | None:
    """Parameters of one primitive in the run's world: the width of its log's policies; None
    for stored settings that ``RunSettings`` refuses (``csv_lines`` then reads the width off
    the log itself)."""
    shape = run_shape_of(db, run_id)
    return None if shape is None else shape.policy.size


def default_shape() -> WorldShape:
    """The default world's shape at its default settings (a log whose run names none)."""
    world = registry.world(DEFAULT_WORLD)
    return world.shape(world.settings())


def csv_export(db: Database, run_id: int, batches: Iterator[EpisodeBatch]) -> Iterator[bytes]:
    """The run's CSV: its world's columns and its learner's record fields' (``csv_lines``)."""
    shape, layout = run_shape_of(db, run_id), run_layout(db, run_id)
    if shape is None or layout is None:
        return csv_lines(batches, None)
    return csv_lines(batches, shape.policy.size, shape=shape, record_fields=layout.record_fields)


def field_columns(rf: RecordField) -> list[str]:
    """A record field's CSV columns: its name, and each component's index in its ``tail``."""
    if not rf.tail:
        return [rf.name]
    return [rf.name + "".join(f".{k}" for k in ix) for ix in np.ndindex(*rf.tail)]


def csv_header(
    width: int = OF_SHAPE,
    *,
    shape: WorldShape | None = None,
    record_fields: Sequence[RecordField] = (),
) -> list[str]:
    """The columns: ``width`` of them for a primitive's parameters (the run's world's; by
    default its ``shape``'s, the default world's when None), its goals padded to the shape's
    widest space, its spaces' components, then the learner's record fields (``field_columns``)."""
    shape = default_shape() if shape is None else shape
    width = shape.policy.size if width == OF_SHAPE else width
    cols = ["iteration", "strategy", "mode", "goal_space"]
    cols += [f"goal_{i}" for i in range(shape.goal_width)]
    cols += ["exploration", "proc_space_a", "proc_space_b", "size", "primitive"]
    cols += [f"p{i}" for i in range(width)]
    cols += [f"{s.name}.{c}" for s in shape.spaces for c in s.components]
    for rf in record_fields:
        cols += field_columns(rf)
    return cols


def csv_lines(
    batches: Iterator[EpisodeBatch],
    width: int | None = OF_SHAPE,
    *,
    shape: WorldShape | None = None,
    record_fields: Sequence[RecordField] = (),
) -> Iterator[bytes]:
    """One CSV row per primitive (a record of size n gives n rows); empty cells are NaN/none.

    ``width`` is the run's policy width (``policy_width``; by default its ``shape``'s; None: the
    first batch's), the header's ``p0..`` columns; ``shape`` the run's world's (None: the
    default world's), ``record_fields`` its learner's, their columns after the core ones (a
    record's values on each of its primitives' rows). A batch of another width, or with other
    record fields, is refused rather than written under a header it does not fit."""
    shape = default_shape() if shape is None else shape
    if width == OF_SHAPE:
        width = shape.policy.size
    if width is None:
        first = next(batches, None)
        width = shape.policy.size if first is None else int(first.policies.shape[1])
        if first is not None:
            batches = itertools.chain([first], batches)
    names = [rf.name for rf in record_fields]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(csv_header(width, shape=shape, record_fields=record_fields))
    yield buf.getvalue().encode()
    for batch in batches:
        if batch.policies.shape[1] != width:
            raise Conflict(
                f"policies: a stored batch has {batch.policies.shape[1]} parameters a primitive, "
                f"the run's world {width}"
            )
        if list(batch.extra) != names:
            raise Conflict(
                f"fields: a stored batch has record fields {list(batch.extra)}, the run's "
                f"learner {names}"
            )
        buf.seek(0)
        buf.truncate()
        off = batch.offsets
        tails = [_cells(batch.extra[n]) for n in names]
        for i in range(len(batch)):
            head = [
                int(batch.iteration[i]),
                STRATEGIES[batch.strategy[i]],
                _code(batch.mode[i]),
                _code(batch.goal_space[i]),
                *(_num(v) for v in batch.goal[i]),
                EXPLORATIONS[batch.exploration[i]] if batch.exploration[i] >= 0 else "",
                _code(batch.proc_spaces[i, 0]),
                _code(batch.proc_spaces[i, 1]),
                int(batch.sizes[i]),
            ]
            for k in range(off[i], off[i + 1]):
                writer.writerow(
                    [
                        *head,
                        k - off[i],
                        *(repr(float(v)) for v in batch.policies[k]),
                        *(_num(v) for v in batch.outcomes[k]),
                        *(c for cells in tails for c in cells[i]),
                    ]
                )
        yield buf.getvalue().encode()


def _cells(column: np.ndarray) -> list[list[str]]:
    """A record field's cells a record: numbers as ``_num`` writes them, integers plain."""
    flat = column.reshape(column.shape[0], -1)
    if flat.dtype.kind == "f":
        return [[_num(v) for v in row] for row in flat]
    return [[str(int(v)) for v in row] for row in flat]


def _code(v: np.integer) -> str:
    return "" if v < 0 else str(int(v))


def _num(v: float) -> str:
    return "" if np.isnan(v) else repr(float(v))
