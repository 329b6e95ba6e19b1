"""``impb run``'s checkpoints on disk and ``impb run --resume DIR``.

While a local run executes, its directory holds ``settings.json`` (written first), the episode
log so far (``episodes.journal``, see ``worker.journal``), its last checkpoint
(``checkpoint.json``, written atomically after the journal is synced), the run's state that
checkpoint names (``state.bin``, ``worker.state_container``, written atomically before it) and
``run.log``, a line per event (checkpoint used, state restored or why the log is replayed
instead, refused, starting over). A run stopped with Ctrl-C, SIGTERM or killed
outright resumes from its last checkpoint: the journal is cut back to it, the state restored
(the records replayed instead when the state is missing or does not verify) and the run
continues, ending with the same files, bit for bit, as an uninterrupted run. A checkpoint that
does not verify, or from another format version, or that the log does not lead back to, means
starting over from iteration 1 (said in ``run.log`` and on stderr). Once the run is complete
the journal, checkpoint and state are removed (``episodes.npz`` holds the log).
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from worker.checkpoint import CHECKPOINT_COST_FACTOR, Checkpoint, CheckpointError, Resume
from worker.errors import CliError
from worker.experiment.results import read_settings
from worker.journal import Journal, cut_batches
from worker.protocol import EpisodeBatch, layout_of, settings_json
from worker.settings import RunSettings
from worker.state_container import Encoded

JOURNAL = "episodes.journal"
CHECKPOINT = "checkpoint.json"
STATE = "state.bin"
RUN_LOG = "run.log"


def write_atomic(path: Path, data: bytes | Encoded) -> None:
    """Write to a temporary file, fsync, rename: ``path`` is the old file or the new, whole."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    with tmp.open("wb") as fh:
        if isinstance(data, Encoded):
            data.write(fh)
        else:
            fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    tmp.replace(path)


class _RunLogHandler(logging.Handler):
    """The runner's word on how it resumed (restored, or replaying and why), into ``run.log``."""

    def __init__(self, run: LocalRun) -> None:
        super().__init__(logging.INFO)
        self.run = run

    def emit(self, record: logging.LogRecord) -> None:
        self.run.log(record.getMessage())


@dataclass
class LocalRun:
    directory: Path
    settings: RunSettings
    resume: Resume | None = None

    @classmethod
    def create(cls, directory: Path, settings: RunSettings) -> LocalRun:
        (directory / JOURNAL).unlink(missing_ok=True)
        (directory / CHECKPOINT).unlink(missing_ok=True)
        (directory / STATE).unlink(missing_ok=True)
        (directory / "status.json").unlink(missing_ok=True)
        write_atomic(directory / "settings.json", settings_json(settings).encode())
        return cls(directory, settings)

    @classmethod
    def reopen(cls, directory: Path) -> LocalRun:
        """The run of ``directory``, with its checkpoint if one verifies (else from scratch)."""
        try:
            settings = read_settings(directory)  # one from before learner.progress: memory
        except (OSError, ValueError, ValidationError) as exc:
            raise CliError(f"--resume {directory}: no readable settings.json ({exc})") from None
        status = directory / "status.json"
        if status.exists() and json.loads(status.read_text()).get("complete"):
            raise CliError(f"--resume {directory}: the run is already complete")
        run = cls(directory, settings)
        path = directory / CHECKPOINT
        if not path.exists():
            run.log("no checkpoint: starting over from iteration 1")
            return run
        try:
            cp = Checkpoint.from_bytes(path.read_bytes())
            kept = cut_batches(directory / JOURNAL, cp.iteration)
        except (CheckpointError, ValueError) as exc:
            run.log(f"checkpoint refused ({exc}): starting over from iteration 1")
            return run
        run.log(f"resuming from the checkpoint at iteration {cp.iteration}")
        state = directory / STATE
        data = state.read_bytes() if cp.state_sha256 is not None and state.exists() else None
        run.resume = Resume.of_batches(cp, kept, data)  # the runner verifies the state, or replays
        return run

    def log(self, message: str) -> None:
        stamp = time.strftime("%Y-%m-%dT%H:%M:%S")
        with (self.directory / RUN_LOG).open("a") as fh:
            fh.write(f"{stamp} {message}\n")
        print(f"impb run: {message}", file=sys.stderr)

    def execute(
        self,
        *,
        checkpoint_every: int,
        on_progress: Callable[[Any], None] | None = None,
        should_stop: Callable[[], bool] | None = None,
        analysis_workers: int = 1,
        checkpoint_cost_factor: float = CHECKPOINT_COST_FACTOR,
    ) -> tuple[Any, EpisodeBatch]:
        """Run (or resume) to the end or until stopped; returns the output and the whole log."""
        from worker.runner import run

        args = (checkpoint_every, on_progress, should_stop, analysis_workers, run)
        try:
            return self._execute(*args, checkpoint_cost_factor)
        except CheckpointError as exc:
            if self.resume is None:
                raise
            self.log(f"checkpoint refused ({exc}): starting over from iteration 1")
            self.resume = None
            return self._execute(*args, checkpoint_cost_factor)

    def _execute(
        self,
        checkpoint_every: int,
        on_progress: Callable[[Any], None] | None,
        should_stop: Callable[[], bool] | None,
        analysis_workers: int,
        run: Callable[..., Any],
        checkpoint_cost_factor: float,
    ) -> tuple[Any, EpisodeBatch]:
        journal_path = self.directory / JOURNAL
        kept: tuple[EpisodeBatch, ...] = ()
        if self.resume is None:
            journal_path.unlink(missing_ok=True)
            (self.directory / CHECKPOINT).unlink(missing_ok=True)
            (self.directory / STATE).unlink(missing_ok=True)
        else:
            assert self.resume.batches is not None
            kept = self.resume.batches
        layout = layout_of(self.settings)
        batches = list(kept)
        journal = Journal(journal_path)

        def on_batch(batch: EpisodeBatch) -> None:
            batches.append(batch)
            journal.append(batch)

        def on_checkpoint(cp: Checkpoint) -> None:
            journal.sync()  # the records a checkpoint covers are on disk before it is
            if cp.state is not None:  # and its state: a checkpoint never names a lost one
                write_atomic(self.directory / STATE, cp.state)
            write_atomic(self.directory / CHECKPOINT, cp.to_bytes())

        handler = _RunLogHandler(self)
        runner_log = logging.getLogger("worker.runner")
        runner_log.addHandler(handler)
        if runner_log.getEffectiveLevel() > logging.INFO:
            runner_log.setLevel(logging.INFO)
        try:
            output = run(
                self.settings,
                on_batch=on_batch,
                on_progress=on_progress,
                should_stop=should_stop,
                analysis_workers=analysis_workers,
                checkpoint_every=checkpoint_every,
                on_checkpoint=on_checkpoint,
                resume=None
                if self.resume is None
                else Resume.of_batches(self.resume.checkpoint, kept, self.resume.state),
                checkpoint_cost_factor=checkpoint_cost_factor,
            )
        finally:
            runner_log.removeHandler(handler)
            journal.close()
        return output, EpisodeBatch.concatenate(batches, layout)

    def finish(self) -> None:
        (self.directory / JOURNAL).unlink(missing_ok=True)
        (self.directory / CHECKPOINT).unlink(missing_ok=True)
        (self.directory / STATE).unlink(missing_ok=True)
