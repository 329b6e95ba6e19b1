"""A run's checkpoint: where the run got to, in an explicit, versioned, digest-verified format
(JSON), with the run's state beside it (``worker.run_state``, a binary container:
``worker.state_container``), never a pickle of live objects.

A resumed run gets its learner back by *restoring* that state: its episodic and procedural
memory with their nearest-neighbour indexes (the levels rebuilt from their schedule), its
interest model and trees, its generator and iteration (``Learner.state()``,
``worker.learners.learner_state``), and the evaluator's folded distances. The state is
megabytes (470-750 bytes an iteration), restored in a fraction of a second where replaying the log
cost as long as the run took to get there. Replaying stays the fallback: for a learner without
``state()``/``restore()`` (a plugin's may have none), or a state that is missing, does not
verify or is not the one the checkpoint names (logged, and the log is replayed: the run is never
lost). Replay (``Learner.replay``) makes the same plans again, hence the same random draws,
queries and index rebuilds, with the recorded outcomes instead of an execution of the world.

The checkpoint says where the run got to and lets the resume prove it got back to exactly the
same place, whichever way:

- ``iteration``: the number of leading records of the log the checkpoint covers;
- ``rng``: the learner's ``numpy`` bit generator state after that iteration (PCG64: its 128-bit
  ``state`` and ``inc`` as decimal strings, so any JSON reader keeps them exact);
- ``log_sha256``: a running SHA-256 over those records' outcomes (``LogHash``; their policies
  and choices need no hash: a replay makes each plan again and compares it with the record,
  and a restored state is the one the run had when it wrote them);
- ``curves``: the evaluations up to that iteration (a restored run takes them from here; a
  replay folds the evaluation again at the same schedule points and must find them);
- ``settings_sha256``: which run it belongs to;
- ``state`` (absent for a learner without one): ``{"sha256", "bytes"}`` of the run's state
  container, so that a state that is not this checkpoint's is refused.

After a restore the learner's generator state must equal the checkpoint's and the kept log's
hash the checkpoint's ``log_sha256`` (the records the server or the journal kept); after a
replay the generator, the hash and the recomputed curves, bit for bit; or the resume is refused
(``CheckpointMismatch``) and the run starts over. The file is ``{"format", "version", "sha256",
"body"}`` where ``sha256`` is the digest of the body's canonical JSON (sorted keys, no spaces);
a file that does not parse, is of another format version or whose digest does not verify raises
``CheckpointError``. The ``state`` field is optional within version 1: a checkpoint written
before it resumes by replay, and a worker that does not know it ignores it and replays.

Cost: a checkpoint with its state costs a few milliseconds per megabyte to take, encode and
write or upload, so the periodic ones come no sooner than ``CHECKPOINT_COST_FACTOR`` times the
last one's cost after it (``worker.runner``): checkpointing stays under 1/51 of a run however
large the state grows. A stop (SIGTERM, Ctrl-C) always checkpoints where it stops.

The server imports this module (it verifies uploaded checkpoints), so it holds no learner code.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from worker.protocol import EpisodeBatch, EpisodeRecord, settings_json
from worker.settings import RunSettings

FORMAT = "impb-checkpoint"
FORMAT_VERSION = 1
DEFAULT_CHECKPOINT_EVERY = 2500
"""Iterations between checkpoints: a checkpoint costs one upload (or fsync) of a few kilobytes
plus a flush of the pending records; docs/service.md ("Checkpoints") gives the measured overhead."""
CHECKPOINT_COST_FACTOR = 50.0
"""A periodic checkpoint comes no sooner than this many times the last one's cost (its state
taken, written or uploaded) after it: checkpointing then costs under 1/51 of a run."""
MAX_CHECKPOINT_BYTES = 1 << 20  # a checkpoint is a few kB; anything near this is not one


class CheckpointError(ValueError):
    """Not a checkpoint this worker can use: malformed, another version, or a bad digest."""


class CheckpointMismatch(CheckpointError):  # noqa: N818 - a kind of CheckpointError
    """A verified checkpoint that the replayed log does not lead back to (or another run's)."""


def canonical(data: Any) -> bytes:
    """The canonical JSON bytes that the digest covers."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()


def settings_digest(settings: RunSettings) -> str:
    return hashlib.sha256(settings_json(settings).encode()).hexdigest()


def rng_state_to_json(state: Mapping[str, Any]) -> dict[str, Any]:
    """A ``bit_generator.state`` with its big integers as decimal strings."""
    if state.get("bit_generator") != "PCG64":
        raise CheckpointError(f"rng: only PCG64 is supported, not {state.get('bit_generator')}")
    inner = state["state"]
    return {
        "bit_generator": "PCG64",
        "state": {"state": str(int(inner["state"])), "inc": str(int(inner["inc"]))},
        "has_uint32": int(state["has_uint32"]),
        "uinteger": int(state["uinteger"]),
    }


def rng_state_from_json(data: Mapping[str, Any]) -> dict[str, Any]:
    """The ``bit_generator.state`` that ``rng_state_to_json`` wrote (its integers again)."""
    inner = data["state"]
    return {
        "bit_generator": data["bit_generator"],
        "state": {"state": int(inner["state"]), "inc": int(inner["inc"])},
        "has_uint32": int(data["has_uint32"]),
        "uinteger": int(data["uinteger"]),
    }


class LogHash:
    """A running SHA-256 over the records' outcomes (float64, row-major), in order: fed a batch
    at a time while running and a record at a time while replaying, the same byte stream."""

    def __init__(self) -> None:
        self._h = hashlib.sha256()

    def add(self, outcomes: np.ndarray) -> None:
        self._h.update(np.ascontiguousarray(outcomes, dtype=np.float64).data)  # its bytes

    def hexdigest(self) -> str:
        return self._h.hexdigest()


@dataclass(frozen=True)
class Checkpoint:
    """Where a run got to; see the module docstring for each field.

    ``state``: the run's state container itself (``worker.state_container.Encoded``), handed
    to ``on_checkpoint`` beside the checkpoint and never part of its JSON, which names it by
    ``state_sha256`` and ``state_bytes`` (both ``None``: a checkpoint without a state)."""

    settings_sha256: str
    iteration: int
    rng: dict[str, Any]
    log_sha256: str
    curves: dict[str, Any]
    state_sha256: str | None = None
    state_bytes: int | None = None
    state: Any = field(default=None, compare=False, repr=False)

    def body(self) -> dict[str, Any]:
        body: dict[str, Any] = {
            "settings_sha256": self.settings_sha256,
            "iteration": self.iteration,
            "rng": self.rng,
            "log_sha256": self.log_sha256,
            "curves": self.curves,
        }
        if self.state_sha256 is not None:
            body["state"] = {"sha256": self.state_sha256, "bytes": self.state_bytes}
        return body

    def to_bytes(self) -> bytes:
        body = self.body()
        digest = hashlib.sha256(canonical(body)).hexdigest()
        return canonical(
            {"format": FORMAT, "version": FORMAT_VERSION, "sha256": digest, "body": body}
        )

    @classmethod
    def from_bytes(cls, data: bytes) -> Checkpoint:
        """Parse and verify; raises ``CheckpointError`` saying why it cannot be used."""
        if len(data) > MAX_CHECKPOINT_BYTES:
            raise CheckpointError(f"checkpoint: {len(data)} bytes, more than any checkpoint")
        try:
            doc = json.loads(data)
        except (ValueError, UnicodeDecodeError) as exc:
            raise CheckpointError(f"checkpoint: not JSON ({exc})") from None
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            raise CheckpointError("checkpoint: not an impb checkpoint")
        if doc.get("version") != FORMAT_VERSION:
            raise CheckpointError(
                f"checkpoint: format version {doc.get('version')!r}, "
                f"this worker reads version {FORMAT_VERSION}"
            )
        body = doc.get("body")
        try:
            digest = hashlib.sha256(canonical(body)).hexdigest()
        except (TypeError, ValueError):
            raise CheckpointError("checkpoint: body is not canonical JSON") from None
        if not isinstance(body, dict) or doc.get("sha256") != digest:
            raise CheckpointError("checkpoint: digest does not verify (corrupted or altered)")
        iteration = body.get("iteration")
        if type(iteration) is not int:  # a count: 5.9, "5" or true is refused, never truncated
            raise CheckpointError(f"checkpoint: iteration {iteration!r:.40} is not an integer")
        try:
            state = body.get("state")
            sha, size = (None, None) if state is None else (state["sha256"], state["bytes"])
            if state is not None and not (
                isinstance(sha, str) and len(sha) == 64 and type(size) is int and size > 0
            ):
                raise ValueError(f"state {state!r:.80}")
            cp = cls(
                settings_sha256=str(body["settings_sha256"]),
                iteration=iteration,
                rng=dict(body["rng"]),
                log_sha256=str(body["log_sha256"]),
                curves=dict(body["curves"]),
                state_sha256=sha,
                state_bytes=size,
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise CheckpointError(f"checkpoint: field missing or malformed ({exc})") from None
        if cp.iteration < 1:
            raise CheckpointError(f"checkpoint: iteration {cp.iteration} is not positive")
        return cp


@dataclass(frozen=True)
class Resume:
    """What a resumed run starts from: a verified checkpoint and the stored log up to it
    (at least ``checkpoint.iteration`` records, in order; later ones are ignored), and the
    run's state container the checkpoint names, when it was had (``None``: the log is replayed).

    ``batches``: the same log as the batches it was stored in (``of_batches``), when the caller
    has them: a restore then hashes their outcomes without making a record of each (a 25,000
    record log is ~0.4 s of records, more than the restore itself); ``records`` are then made
    from them only if the log is replayed."""

    checkpoint: Checkpoint
    records: Iterable[EpisodeRecord]
    state: bytes | memoryview | None = None
    batches: tuple[EpisodeBatch, ...] | None = None

    @classmethod
    def of_batches(
        cls,
        checkpoint: Checkpoint,
        batches: Iterable[EpisodeBatch],
        state: bytes | memoryview | None = None,
    ) -> Resume:
        kept = tuple(batches)
        records = (record for batch in kept for record in batch.records())  # made when read
        return cls(checkpoint, records, state, kept)


def verify_resume(
    cp: Checkpoint, rng: np.random.Generator, log_hash: LogHash, curves: dict[str, Any]
) -> None:
    """After replaying ``cp.iteration`` records: the run must be back where the checkpoint says."""
    if rng_state_to_json(rng.bit_generator.state) != cp.rng:
        raise CheckpointMismatch(
            f"checkpoint at iteration {cp.iteration}: the replayed log does not lead to the "
            "checkpoint's generator state"
        )
    if log_hash.hexdigest() != cp.log_sha256:
        raise CheckpointMismatch(
            f"checkpoint at iteration {cp.iteration}: the stored log is not the checkpointed one"
        )
    if curves != cp.curves:
        raise CheckpointMismatch(
            f"checkpoint at iteration {cp.iteration}: the replayed evaluation differs"
        )
