"""``impb run`` killed by a real SIGKILL at three fixed iterations and resumed with ``--resume``
ends with exactly the files of an uninterrupted run, for every algorithm; a checkpoint that
does not verify means starting over, said in the run's log."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from worker.checkpoint import Checkpoint, CheckpointError
from worker.learners.declarations import ALGORITHMS

ROOT = Path(__file__).resolve().parents[3]
TINY = {"evaluation": {"analysis_goals": 2000, "every": 25}}
ITERATIONS = 120
EVERY = 20
KILLS = (33, 71, 98)  # resumed from the checkpoints at 20, 60 and 80
EXACT = ("--checkpoint-cost-factor", "0")  # a checkpoint at every --checkpoint-every
RESULT_FILES = ("episodes.npz", "curves.json", "curves.csv", "analysis.json", "regions.json")


def impb(*args: str, kill_at: int | str | None = None) -> subprocess.CompletedProcess[str]:
    head = (
        ["-m", "worker.cli"] if kill_at is None else ["-m", "tests.helpers.kill_at", str(kill_at)]
    )
    return subprocess.run(
        [sys.executable, *head, *args], capture_output=True, text=True, cwd=ROOT, timeout=300
    )


def start_args(algorithm: str, cfg: Path, out: Path, every: int) -> list[str]:
    return [
        "run", "--algorithm", algorithm, "--seed", "4", "--iterations", str(ITERATIONS),
        "--config", str(cfg), "--out", str(out), "--checkpoint-every", str(every), *EXACT,
    ]  # fmt: skip


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_killed_three_times_and_resumed_is_the_uninterrupted_run(algorithm: str, tmp_path: Path):
    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps(TINY))
    ref, out = tmp_path / "ref", tmp_path / "out"
    assert impb(*start_args(algorithm, cfg, ref, 0)).returncode == 0

    killed = impb(*start_args(algorithm, cfg, out, EVERY), kill_at=KILLS[0])
    assert killed.returncode == -9, killed.stderr
    for at in KILLS[1:]:
        killed = impb(
            "run", "--resume", str(out), "--checkpoint-every", str(EVERY), *EXACT, kill_at=at
        )
        assert killed.returncode == -9, killed.stderr
    done = impb("run", "--resume", str(out), "--checkpoint-every", str(EVERY), *EXACT)
    assert done.returncode == 0, done.stderr

    for name in RESULT_FILES:
        assert (out / name).read_bytes() == (ref / name).read_bytes(), name
    log = (out / "run.log").read_text().splitlines()
    assert [line.split(" ", 1)[1] for line in log] == [
        line
        for k in (20, 60, 80)
        for line in (
            f"resuming from the checkpoint at iteration {k}",
            f"resumed at iteration {k} by restoring its state",
        )
    ]
    assert not (out / "checkpoint.json").exists() and not (out / "episodes.journal").exists()
    assert json.loads((out / "status.json").read_text())["complete"] is True


@pytest.mark.parametrize("damage", ["digest", "version"])
def test_a_checkpoint_that_does_not_verify_means_starting_over(damage: str, tmp_path: Path):
    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps(TINY))
    ref, out = tmp_path / "ref", tmp_path / "out"
    assert impb(*start_args("IM-PB", cfg, ref, 0)).returncode == 0
    assert impb(*start_args("IM-PB", cfg, out, EVERY), kill_at=50).returncode == -9
    path = out / "checkpoint.json"
    doc = json.loads(path.read_bytes())
    if damage == "digest":
        doc["body"]["iteration"] = 20 if doc["body"]["iteration"] != 20 else 40
    else:
        doc["version"] = 99
    path.write_text(json.dumps(doc))
    with pytest.raises(CheckpointError):
        Checkpoint.from_bytes(path.read_bytes())

    done = impb("run", "--resume", str(out), "--checkpoint-every", str(EVERY))
    assert done.returncode == 0, done.stderr
    assert "starting over from iteration 1" in (out / "run.log").read_text()
    assert "starting over" in done.stderr
    for name in RESULT_FILES:
        assert (out / name).read_bytes() == (ref / name).read_bytes(), name


def test_resume_of_a_complete_run_is_refused(tmp_path: Path):
    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps(TINY))
    out = tmp_path / "out"
    assert impb(*start_args("RandomPolicy", cfg, out, EVERY)).returncode == 0
    res = impb("run", "--resume", str(out))
    assert res.returncode == 2 and "already complete" in res.stderr


@pytest.mark.parametrize("sig", ["INT", "TERM"])
def test_ctrl_c_or_sigterm_checkpoints_where_the_run_stops(sig: str, tmp_path: Path):
    """Ctrl-C (SIGINT) or SIGTERM: the run stops after the iteration in progress (51) and
    checkpoints there, between the periodic checkpoints; --resume continues from it."""
    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps(TINY))
    ref, out = tmp_path / "ref", tmp_path / "out"
    assert impb(*start_args("SAGG-RIAC", cfg, ref, 0)).returncode == 0
    stopped = impb(*start_args("SAGG-RIAC", cfg, out, 40), kill_at=f"50:{sig}")
    assert stopped.returncode == 130, stopped.stderr
    assert json.loads((out / "status.json").read_text())["complete"] is False
    assert f"to continue it: impb run --resume {out}" in stopped.stdout
    assert Checkpoint.from_bytes((out / "checkpoint.json").read_bytes()).iteration == 51
    done = impb("run", "--resume", str(out))
    assert done.returncode == 0, done.stderr
    assert "resuming from the checkpoint at iteration 51" in (out / "run.log").read_text()
    for name in RESULT_FILES:
        assert (out / name).read_bytes() == (ref / name).read_bytes(), name
