"""``impb run`` and ``impb reproduce`` end to end at a tiny size, as real processes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.helpers.procs import STARTUP_S, wait_for
from worker.protocol import EpisodeBatch
from worker.runner import run
from worker.settings import RunSettings

IMPB = [sys.executable, "-m", "worker.cli"]
TINY = {"evaluation": {"analysis_goals": 2000}}


def impb(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*IMPB, *args], capture_output=True, text=True, timeout=timeout, check=False
    )


def test_run_writes_a_complete_result_directory(tmp_path: Path):
    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps(TINY))
    out = tmp_path / "r"
    res = impb(
        "run", "--algorithm", "IM-PB", "--seed", "3", "--iterations", "120",
        "--config", str(cfg), "--out", str(out),
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "complete" in res.stdout
    assert "it/s" in res.stderr  # the progress bar
    status = json.loads((out / "status.json").read_text())
    assert status["complete"] is True and status["iterations_done"] == 120
    settings = RunSettings.model_validate_json((out / "settings.json").read_text())
    assert settings.seed == 3 and settings.evaluation.analysis_goals == 2000
    log = EpisodeBatch.from_bytes((out / "episodes.npz").read_bytes())
    assert len(log) == 120 and list(log.iteration) == list(range(1, 121))
    curves = json.loads((out / "curves.json").read_text())
    assert curves["iterations"] == [0, 10, 25, 50, 100, 120]
    assert curves["global"][0] == 5.0
    csv_rows = (out / "curves.csv").read_text().splitlines()
    assert csv_rows[0].startswith("iteration,global,Omega0")
    assert len(csv_rows) == 1 + len(curves["iterations"])
    analysis = json.loads((out / "analysis.json").read_text())
    assert sum(analysis["spaces"]["Omega0"]["counts"]) == 2000
    # The same settings through the library give the same log and curves, bit for bit.
    batches: list[EpisodeBatch] = []
    again = run(settings, on_batch=batches.append)
    assert EpisodeBatch.concatenate(batches).digest() == log.digest()
    assert again.curves == curves


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["run", "--algorithm", "IM-PB", "--iterations", "ten", "--out", "x"], "--iterations"),
        (["run", "--algorithm", "NOPE", "--out", "x"], "--algorithm"),
        (
            ["run", "--algorithm", "IM-PB", "--config", "/nonexistent.json", "--out", "x"],
            "--config",
        ),
        (["reproduce", "--seeds", "-1", "--out", "x"], "--seeds"),
    ],
)
def test_bad_arguments_give_a_one_line_error(args, needle, tmp_path: Path):
    res = subprocess.run([*IMPB, *args], capture_output=True, text=True, cwd=tmp_path, check=False)
    assert res.returncode == 2
    assert needle in res.stderr
    assert "Traceback" not in res.stderr


def test_a_bad_setting_is_named(tmp_path: Path):
    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps({"learner": {"gamma": -1}}))
    res = impb("run", "--algorithm", "IM-PB", "--config", str(cfg), "--out", str(tmp_path / "o"))
    assert res.returncode == 2
    assert "learner.gamma" in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_ctrl_c_leaves_an_incomplete_directory(tmp_path: Path):
    out = tmp_path / "r"
    proc = subprocess.Popen(
        [*IMPB, "run", "--algorithm", "SAGG-RIAC", "--iterations", "200000", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # SIGINT once the run is iterating (its journal holds records), not while it imports.
    journal = out / "episodes.journal"
    wait_for(lambda: journal.exists() and journal.stat().st_size > 0, STARTUP_S, "records")
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=STARTUP_S)
    assert proc.returncode == 130, stderr
    assert "INCOMPLETE" in stdout
    status = json.loads((out / "status.json").read_text())
    assert status["complete"] is False and 0 < status["iterations_done"] < 200000
    log = EpisodeBatch.from_bytes((out / "episodes.npz").read_bytes())
    assert len(log) == status["iterations_done"]
    curves = json.loads((out / "curves.json").read_text())
    assert curves["iterations"][-1] == status["iterations_done"]


def test_reproduce_at_a_tiny_size(tmp_path: Path):
    out = tmp_path / "exp"
    res = impb(
        "reproduce", "--iterations", "100", "--seeds", "2", "--jobs", "2",
        "--analysis-goals", "1000", "--out", str(out),
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "| IM-PB |" in res.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == 8
    for algorithm in ("RandomPolicy", "SAGG-RIAC", "Random-PB", "IM-PB"):
        for seed in (0, 1):
            assert json.loads(
                (out / "runs" / f"{algorithm}-seed{seed}" / "status.json").read_text()
            )["complete"]
        finals = [
            json.loads((out / "runs" / f"{algorithm}-seed{s}" / "curves.json").read_text())[
                "global"
            ][-1]
            for s in (0, 1)
        ]
        got = summary["final"][algorithm]["global"]
        assert got["mean"] == pytest.approx(np.mean(finals))
        assert got["std"] == pytest.approx(np.std(finals, ddof=1))
    # Only IM-PB gets the analysis by default (the paper shows IM-PB's histograms).
    assert list(summary["analysis"]) == ["IM-PB"]
    assert sum(summary["analysis"]["IM-PB"]["Omega0"]["counts"]) == 2 * 1000
    assert (out / "summary.md").read_text().count("|") > 10
    for name in summary["figures"]:
        assert (out / name).stat().st_size > 500
    assert os.path.exists(out / "summary.csv")
    # The paper's five claims are checked (whether they hold at 100 iterations is beside the point).
    assert len(summary["claims"]) == 5
    assert all(isinstance(c["holds"], bool) and c["detail"] for c in summary["claims"][:4])
    paper, metric = summary["claims"][4]["readings"]  # both readings of claim 5
    assert (paper["gamma"], metric["gamma"]) == (1.0, 1.2) and paper["available"]
    assert "gamma=1:" in (out / "summary.md").read_text()
    assert "The paper's claims, checked" in (out / "summary.md").read_text()
    # Summarizing again runs nothing and gives the same table.
    again = impb(
        "reproduce", "--summary-only", "--seeds", "2", "--iterations", "100", "--out", str(out)
    )
    assert again.returncode == 0, again.stderr
    assert "[1/8]" not in again.stdout
    assert json.loads((out / "summary.json").read_text())["final"] == summary["final"]


def test_summary_only_on_an_export_with_a_deleted_run(tmp_path: Path):
    """An export (``impb export``: experiment.json and runs/) whose run was deleted on the
    server: ``--summary-only`` summarizes the runs it has over the seeds experiment.json
    records, names the one it lacks, and does not crash."""
    import shutil

    published = Path(__file__).resolve().parents[3] / "docs" / "results"
    out = tmp_path / "export"
    shutil.copytree(published / "runs", out / "runs")
    record = json.loads((published / "experiment.json").read_text())
    (out / "experiment.json").write_text(json.dumps({**record, "seeds": [1, 2, 3]}))
    shutil.rmtree(out / "runs" / "IM-PB-seed2")
    res = impb("reproduce", "--summary-only", "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    assert "IM-PB seed 2: no complete run" in res.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seeds"] == [1, 2, 3]
    assert summary["seeds_of"]["IM-PB"] == [1, 3]
    assert summary["seeds_of"]["SAGG-RIAC"] == [1, 2, 3]
    finals = [
        json.loads((out / "runs" / f"IM-PB-seed{s}" / "curves.json").read_text())["global"][-1]
        for s in (1, 3)
    ]
    assert summary["final"]["IM-PB"]["global"]["mean"] == pytest.approx(np.mean(finals))
    assert "left out: IM-PB seed 2" in (out / "summary.md").read_text()
    for seed in (1, 3):  # no run of an algorithm at all: said, no crash
        shutil.rmtree(out / "runs" / f"IM-PB-seed{seed}")
    res = impb("reproduce", "--summary-only", "--out", str(out))
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "no complete run of IM-PB" in res.stderr
