"""The checkpoint format and the runner's resume, in process: a checkpoint round-trips through
its bytes and verifies; any altered byte of its body, another version or another format is
refused; a resume from another run's log (or settings, or a log too short) is refused before
the run goes on; and a resume from every checkpoint of a run gives the uninterrupted run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from worker import runner
from worker.checkpoint import (
    FORMAT_VERSION,
    Checkpoint,
    CheckpointError,
    CheckpointMismatch,
    Resume,
)
from worker.protocol import EpisodeBatch
from worker.settings import RunSettings

SETTINGS = RunSettings(
    algorithm="IM-PB",
    seed=9,
    iterations=90,
    evaluation={"early": [0, 10], "every": 20, "analysis_goals": 500},
)


def run_with_checkpoints(settings: RunSettings = SETTINGS, every: int = 30):
    batches: list[EpisodeBatch] = []
    cps: list[Checkpoint] = []
    out = runner.run(
        settings, on_batch=batches.append, checkpoint_every=every, on_checkpoint=cps.append
    )
    return out, EpisodeBatch.concatenate(batches), cps


def test_a_checkpoint_round_trips_and_is_small() -> None:
    _, _, cps = run_with_checkpoints()
    assert [cp.iteration for cp in cps] == [30, 60]
    for cp in cps:
        data = cp.to_bytes()
        assert Checkpoint.from_bytes(data) == cp and len(data) < 4096
        doc = json.loads(data)
        assert doc["format"] == "impb-checkpoint" and doc["version"] == FORMAT_VERSION
        assert isinstance(doc["body"]["rng"]["state"]["state"], str)  # 128-bit, kept exact


def test_any_change_to_a_checkpoint_is_refused() -> None:
    _, _, cps = run_with_checkpoints()
    data = cps[0].to_bytes()
    with pytest.raises(CheckpointError, match="digest"):
        Checkpoint.from_bytes(data.replace(b'"iteration":30', b'"iteration":31'))
    doc = json.loads(data)
    for key, value, match in [("version", 2, "version 2"), ("format", "x", "not an impb")]:
        with pytest.raises(CheckpointError, match=match):
            Checkpoint.from_bytes(json.dumps({**doc, key: value}).encode())
    with pytest.raises(CheckpointError, match="not JSON"):
        Checkpoint.from_bytes(data[:-3])


def test_resuming_from_each_checkpoint_gives_the_uninterrupted_run() -> None:
    want, log, cps = run_with_checkpoints()
    records = log.records()
    for cp in cps:
        batches: list[EpisodeBatch] = []
        out = runner.run(SETTINGS, on_batch=batches.append, resume=Resume(cp, records))
        resumed = EpisodeBatch.concatenate(batches)
        assert int(resumed.iteration[0]) == cp.iteration + 1
        whole = EpisodeBatch.concatenate([EpisodeBatch.from_records(records[: cp.iteration]),
                                          resumed])  # fmt: skip
        assert whole.digest() == log.digest()
        assert (out.curves, out.analysis, out.regions) == (want.curves, want.analysis, want.regions)


def test_a_resume_from_another_runs_log_or_settings_is_refused() -> None:
    _, log, cps = run_with_checkpoints()
    other = SETTINGS.model_copy(update={"seed": 10})
    _, other_log, _ = run_with_checkpoints(other)
    with pytest.raises(CheckpointMismatch, match="not what this run planned"):
        runner.run(SETTINGS, resume=Resume(cps[0], other_log.records()))
    with pytest.raises(CheckpointMismatch, match="other settings"):
        runner.run(other, resume=Resume(cps[0], log.records()))
    with pytest.raises(CheckpointMismatch, match="10 records"):
        runner.run(SETTINGS, resume=Resume(cps[0], log.records()[:10]))
    # The same plans but another outcome: the log hash tells.
    records = log.records()
    r = records[5]
    outcomes = r.outcomes.copy()
    k = np.flatnonzero(np.isfinite(outcomes.ravel()))[0]
    outcomes.ravel()[k] += 1e-9
    records[5] = type(r)(**{**r.__dict__, "outcomes": outcomes})
    with pytest.raises(CheckpointMismatch):
        runner.run(SETTINGS, resume=Resume(cps[0], records))
