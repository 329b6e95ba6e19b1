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
            self._fh.write(len(data).to_bytes(HEADER, "little") + data)

    def sync(self) -> None:
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()


def read_entries(path: Path) -> list[tuple[int, EpisodeBatch]]:
    """Whole batches in order, each with the byte offset just after it; stops at a torn one."""
    out: list[tuple[int, EpisodeBatch]] = []
    if not path.exists():
        return out
    data = path.read_bytes()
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
    records: list[EpisodeRecord] = []
    keep = 0
    for end, batch in read_entries(path):
        if len(records) >= iterations:
            break
        records.extend(batch.records())
        keep = end
    if len(records) != iterations:
        raise ValueError(f"journal: {len(records)} records where the checkpoint needs {iterations}")
    with path.open("r+b") as fh:
        fh.truncate(keep)
        fh.flush()
        os.fsync(fh.fileno())
    return records
