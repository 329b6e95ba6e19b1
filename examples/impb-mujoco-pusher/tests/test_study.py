"""The pusher study's page is what its kept runs say: ``impb reproduce --summary-only`` on the run
files under ``docs/results/pusher/runs/`` (written by ``impb export``) gives back the kept
``summary.csv`` and figures byte for byte, and ``docs/results-pusher.md`` holds the tables of
``python -m impb_pusher.study`` on those files verbatim."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from impb_pusher.study import ORDER, load, report

ROOT = Path(__file__).resolve().parents[3]
KEPT = ROOT / "docs" / "results" / "pusher"
PAGE = ROOT / "docs" / "results-pusher.md"
SEEDS = 5
FIGURES = ("curves_global.svg", "curves_spaces.svg", *(f"policy_sizes_{a}.svg" for a in ORDER))


def test_the_kept_runs_are_the_launch_file_s_small_files() -> None:
    launch = json.loads((KEPT / "launch.json").read_text())
    runs = load(KEPT)
    assert sorted((r.algorithm, r.seed) for r in runs) == sorted(
        (a, s) for a in launch["algorithms"] for s in launch["seeds"]
    )
    for run_dir in (KEPT / "runs").iterdir():
        kept = {p.name for p in run_dir.iterdir()}
        assert "episodes.npz" not in kept and {"settings.json", "curves.json"} <= kept, run_dir
    assert {r.curves["iterations"][-1] for r in runs} == {launch["settings"]["iterations"]}


def test_summary_only_on_the_kept_runs_gives_the_kept_summary_and_figures(tmp_path: Path) -> None:
    shutil.copytree(KEPT / "runs", tmp_path / "runs")
    subprocess.run(
        [sys.executable, "-m", "worker.cli", "reproduce", "--seeds", str(SEEDS)]
        + ["--algorithms", *ORDER, "--analyse", "all", "--summary-only", "--out", str(tmp_path)],
        cwd=ROOT,
        check=True,
        capture_output=True,
        timeout=600,
    )
    for name in ("summary.csv", *FIGURES):
        assert (tmp_path / name).read_bytes() == (KEPT / name).read_bytes(), name


def test_the_page_holds_the_study_s_tables_of_the_kept_runs() -> None:
    assert report(KEPT) in PAGE.read_text()


def test_a_directory_without_runs_is_refused_by_name(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="no runs/ directory"):
        report(tmp_path)
