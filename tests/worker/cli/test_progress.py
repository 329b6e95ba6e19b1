"""``impb run``'s bar: an ETA once the rate is known, and a resumed run's replay said as such
(not a bar sitting at 0): the runner's real heartbeats of a resumed run, rendered."""

from __future__ import annotations

import io

from worker import runner
from worker.checkpoint import Checkpoint, Resume
from worker.cli.progress import ProgressBar
from worker.protocol import EpisodeBatch
from worker.runner import Progress
from worker.settings import RunSettings

SETTINGS = RunSettings(
    algorithm="SAGG-RIAC",
    seed=2,
    iterations=80,
    evaluation={"early": [0, 10], "every": 20, "analysis_goals": 0},
)


def test_the_bar_shows_the_eta_and_says_when_it_warms_up() -> None:
    bar = ProgressBar("IM-PB seed 0", stream=io.StringIO())
    line = bar.render(Progress(iteration=250, iterations=1000, rate=50.0, errors=None,
                               global_error=0.5))  # fmt: skip
    assert "50 it/s, about 15s left" in line and "250/1000" in line
    cold = bar.render(Progress(iteration=0, iterations=1000, rate=0.0, errors=None,
                               global_error=None))  # fmt: skip
    assert "warming up" in cold and "left" not in cold


def test_a_resumed_run_reports_its_replay() -> None:
    batches: list[EpisodeBatch] = []
    cps: list[Checkpoint] = []
    runner.run(SETTINGS, on_batch=batches.append, checkpoint_every=60, on_checkpoint=cps.append)
    records = EpisodeBatch.concatenate(batches).records()
    beats: list[Progress] = []
    runner.run(SETTINGS, on_progress=beats.append, batch_size=25, resume=Resume(cps[0], records))
    replaying = [p for p in beats if p.phase == "replaying"]
    assert [p.iteration for p in replaying] == [25, 50]  # every batch, below the checkpoint (60)
    assert all(p.rate == 0.0 for p in replaying)  # the replay is not in the rate
    stream = io.StringIO()
    bar = ProgressBar("SAGG-RIAC seed 2", stream=stream, interval=0.0)
    for p in beats:
        bar(p)
    lines = stream.getvalue().splitlines()
    assert any("25/80" in line and "replaying" in line for line in lines)
    assert lines[-1].startswith("SAGG-RIAC seed 2 [") and "80/80" in lines[-1]
