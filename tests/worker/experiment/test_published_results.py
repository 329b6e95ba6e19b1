"""The published results are what the kept runs say: ``impb reproduce --summary-only`` on the
run files under ``docs/results/runs/`` (the paper's experiment as the service ran it, written by
``impb export``) gives back ``docs/results/summary.csv`` byte for byte, and the same summary
table and figures (both readings of the policy sizes).

The runs themselves are CPU-independent (docs/determinism.md), so ``impb reproduce --iterations
25000 --seeds 5`` on any of our machines remakes these run files; this test checks the other half:
that the published summary is computed from them and nothing else.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
PUBLISHED = ROOT / "docs" / "results"
FILES = ("summary.csv", "summary.md", "curves_global.svg", "curves_spaces.svg")


def test_summary_only_on_the_kept_runs_gives_the_published_summary(tmp_path: Path) -> None:
    runs = sorted(p.name for p in (PUBLISHED / "runs").iterdir())
    assert len(runs) == 20  # 4 algorithms x 5 seeds
    for name in runs:
        kept = {p.name for p in (PUBLISHED / "runs" / name).iterdir()}
        assert "episodes.npz" not in kept and {"settings.json", "curves.json"} <= kept, name
    shutil.copytree(PUBLISHED / "runs", tmp_path / "runs")
    subprocess.run(
        [sys.executable, "-m", "worker.cli", "reproduce", "--iterations", "25000"]
        + ["--seeds", "5", "--summary-only", "--out", str(tmp_path)],
        cwd=ROOT,
        check=True,
        capture_output=True,
        timeout=600,
    )
    for name in FILES:
        assert (tmp_path / name).read_bytes() == (PUBLISHED / name).read_bytes(), name
    for figure in ("policy_sizes_IM-PB.svg", "policy_sizes_IM-PB_gamma1.svg"):
        assert (tmp_path / figure).read_bytes() == (PUBLISHED / figure).read_bytes(), figure
