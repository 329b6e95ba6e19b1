"""A local run's episode log on disk while it runs, so that a killed ``impb run`` can resume.

An append-only file of episode batches, each as an 8-byte little-endian length followed by the
batch's bytes (``EpisodeBatch.to_bytes``). ``sync`` makes what was appended durable (fsync): it
is called before a checkpoint is written, so a checkpoint never covers records the disk may have
lost. A process killed mid-append leaves a torn last entry; ``read`` stops at it, and ``cut``
drops everything after the records a checkpoint covers before the run appends again.
"""

from __future__ import annotations

import os
from pathlib import Path

from worker.protocol import EpisodeBatch, EpisodeRecord

HEADER = 8


class Journal:
    def __init__(self, path: Path) -> None:
        self.path = path
        self._fh = path.open("ab")

    def append(self, batch: EpisodeBatch) -> None:
        if len(batch):
            data = batch.to_bytes()
            self._fh.write(frame(data))

    def sync(self) -> None:
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()


def frame(data: bytes) -> bytes:
    """One entry: the length, then the batch's bytes (the server streams kept logs so too)."""
    return len(data).to_bytes(HEADER, "little") + data


def parse_entries(data: bytes) -> list[EpisodeBatch]:
    """Every entry of a whole stream; raises ``ValueError`` at a torn or malformed one."""
    out = [batch for _, batch in _entries(data)]
    consumed = _entries(data)[-1][0] if out else 0
    if consumed != len(data):
        raise ValueError(f"kept log: {len(data) - consumed} trailing bytes are not a batch")
    return out


def read_entries(path: Path) -> list[tuple[int, EpisodeBatch]]:
    """Whole batches in order, each with the byte offset just after it; stops at a torn one."""
    return _entries(path.read_bytes()) if path.exists() else []


def _entries(data: bytes) -> list[tuple[int, EpisodeBatch]]:
    out: list[tuple[int, EpisodeBatch]] = []
    pos = 0
    while pos + HEADER <= len(data):
        n = int.from_bytes(data[pos : pos + HEADER], "little")
        end = pos + HEADER + n
        if end > len(data):
            break
        try:
            batch = EpisodeBatch.from_bytes(data[pos + HEADER : end])
        except ValueError:
            break
        out.append((end, batch))
        pos = end
    return out


def cut(path: Path, iterations: int) -> list[EpisodeRecord]:
    """Keep the journal's first ``iterations`` records (whole batches: a checkpoint ends one)
    and return them; raises ``ValueError`` when the journal holds fewer."""
    return [record for batch in cut_batches(path, iterations) for record in batch.records()]


def cut_batches(path: Path, iterations: int) -> list[EpisodeBatch]:
    """``cut``, returning the kept records as the batches they were appended in."""
    batches: list[EpisodeBatch] = []
    n = keep = 0
    for end, batch in read_entries(path):
        if n >= iterations:
            break
        batches.append(batch)
        n += len(batch)
        keep = end
    if n != iterations:
        raise ValueError(f"journal: {n} records where the checkpoint needs {iterations}")
    with path.open("r+b") as fh:
        fh.truncate(keep)
        fh.flush()
        os.fsync(fh.fileno())
    return batches
