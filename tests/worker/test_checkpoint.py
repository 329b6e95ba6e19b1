"""The checkpoint format and the runner's resume, in process: a checkpoint round-trips through
its bytes and verifies; any altered byte of its body, another version or another format is
refused; a resume from another run's log (or settings, or a log too short) is refused before
the run goes on; and a resume from every checkpoint of a run gives the uninterrupted run."""

from __future__ import annotations

import itertools
import json
import logging

import numpy as np
import pytest

from tests.helpers.checkpointed_run import checkpointed_run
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
    out, batches, cps = checkpointed_run(settings, every)
    return out, EpisodeBatch.concatenate(batches), cps


def test_a_checkpoint_round_trips_and_is_small() -> None:
    _, _, cps = run_with_checkpoints()
    assert [cp.iteration for cp in cps] == [30, 60]
    for cp in cps:
        data = cp.to_bytes()
        assert Checkpoint.from_bytes(data) == cp and len(data) < 4096
        assert cp.state is not None and (cp.state_sha256, cp.state_bytes) == (
            cp.state.sha256,
            cp.state.size,
        )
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


@pytest.mark.parametrize("with_state", [False, True])
def test_resuming_from_each_checkpoint_gives_the_uninterrupted_run(
    with_state: bool, caplog: pytest.LogCaptureFixture
) -> None:
    """By replaying its log, and by restoring its state (said in the runner's log)."""
    want, log, cps = run_with_checkpoints()
    records = log.records()
    for cp in cps:
        batches: list[EpisodeBatch] = []
        state = cp.state.to_bytes() if with_state else None
        caplog.clear()
        with caplog.at_level(logging.INFO, logger="worker.runner"):
            out = runner.run(SETTINGS, on_batch=batches.append, resume=Resume(cp, records, state))
        restored = f"resumed at iteration {cp.iteration} by restoring its state"
        assert (restored in caplog.messages) is with_state, caplog.messages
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


def test_the_periodic_schedule_waits_for_forty_times_the_last_checkpoints_cost(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A checkpoint that takes 1 s (on this clock) while 10 iterations take 5 s: the next
    periodic one no sooner than 40 s after it: at every 8th or 9th multiple of 10 only."""
    now = [0.0]
    saving = [False]

    def tick() -> float:
        now[0] += 1.0 if saving[0] else 0.0
        return now[0]

    monkeypatch.setattr(runner, "clock", tick)
    cps: list[Checkpoint] = []

    def on_batch(_batch: EpisodeBatch) -> None:
        saving[0] = True  # a checkpoint flushes first: its cost starts with it

    def stop() -> bool:  # polled before each iteration
        saving[0] = False
        now[0] += 0.5  # an iteration
        return False

    settings = SETTINGS.model_copy(update={"iterations": 200})
    runner.run(
        settings,
        on_batch=on_batch,
        checkpoint_every=10,
        on_checkpoint=cps.append,
        should_stop=stop,
        batch_size=1000,
        checkpoint_cost_factor=40,
    )
    its = [cp.iteration for cp in cps]
    assert its[0] == 10 and all(b - a >= 80 for a, b in itertools.pairwise(its)), its
    assert all(b - a <= 90 for a, b in itertools.pairwise(its)), its


def test_a_state_that_is_corrupt_absent_or_not_the_checkpoints_means_replaying(
    caplog: pytest.LogCaptureFixture,
) -> None:
    want, log, cps = run_with_checkpoints()
    records = log.records()
    cp = cps[1]
    good = cp.state.to_bytes()
    flipped = bytearray(good)
    flipped[len(good) // 2] ^= 1
    other = cps[0].state.to_bytes()
    for state, why in [
        (None, "none was found"),
        (bytes(flipped), "digest does not verify"),
        (good[:-1], "bytes where the checkpoint names"),
        (other, "bytes where the checkpoint names"),
    ]:
        batches: list[EpisodeBatch] = []
        caplog.clear()
        with caplog.at_level(logging.INFO, logger="worker.runner"):
            out = runner.run(SETTINGS, on_batch=batches.append, resume=Resume(cp, records, state))
        assert any(why in m and "replaying the log to iteration 60" in m for m in caplog.messages)
        whole = EpisodeBatch.concatenate(
            [EpisodeBatch.from_records(records[: cp.iteration]), *batches]
        )
        assert whole.digest() == log.digest() and out.curves == want.curves


def test_a_restored_state_with_another_kept_log_is_refused() -> None:
    """The state restores, but the kept log is not the one checkpointed: the place is not
    proven, and the resume is refused as a replay's would be."""
    _, log, cps = run_with_checkpoints()
    records = log.records()
    r = records[5]
    outcomes = r.outcomes.copy()
    k = np.flatnonzero(np.isfinite(outcomes.ravel()))[0]
    outcomes.ravel()[k] += 1e-9
    records[5] = type(r)(**{**r.__dict__, "outcomes": outcomes})
    cp = cps[0]
    with pytest.raises(CheckpointMismatch, match="not the checkpointed one"):
        runner.run(SETTINGS, resume=Resume(cp, records, cp.state.to_bytes()))
