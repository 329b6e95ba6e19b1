"""``impb export``: a finished grid experiment of a live server written as result directories,
one per run with its shares read from its episode log, and the tables by cell."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.helpers.live_client import client, finish_next
from worker import Lab
from worker.cli.export import cell_slug, shares

ROOT = Path(__file__).resolve().parents[3]
SMALL = {"iterations": 30, "evaluation": {"early": [0, 10], "every": 10, "analysis_goals": 5}}


def test_shares_count_strategies_and_goal_spaces() -> None:
    log = {
        "iteration": np.arange(1, 5),
        "strategy": np.array([0, 1, 1, 2], dtype=np.int8),
        "goal_space": np.array([-1, 0, 2, 2], dtype=np.int8),
    }
    s = shares(log)
    assert s["strategy"] == {"random": 0.25, "policy": 0.5, "procedure": 0.25}
    assert s["goals"] == 3
    assert s["goal_space"]["Omega2"] == pytest.approx(2 / 3)
    assert s["goal_space"]["Omega1"] == 0.0


def test_cell_slug_is_a_file_name() -> None:
    assert cell_slug({"learner.local_noise": 0.01, "world.reset_angles": [0.1, 0.2]}) == (
        "local_noise=0.01,reset_angles=0.1+0.2"
    )


def test_export_writes_a_directory_per_finished_run_and_the_cells(
    live_server, admin_token, tmp_path
) -> None:
    with Lab(live_server.url, admin_token) as lab:
        exp = lab.launch(
            "export",
            ["SAGG-RIAC"],
            seeds=2,
            settings=SMALL,
            grid={"learner.local_noise": [0.02, 0.1]},
        )
        with client(live_server.url, admin_token) as api:
            for _ in range(3):
                finish_next(api)
    out = tmp_path / "exported"
    proc = subprocess.run(
        [sys.executable, "-m", "worker.cli", "export", str(exp.id), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={"IMPB_SERVER": live_server.url, "IMPB_TOKEN": admin_token, "PATH": "/usr/bin:/bin"},
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "exported 3 finished runs" in proc.stdout and "1 unfinished" in proc.stdout
    runs = sorted(p.name for p in (out / "runs").iterdir())
    assert len(runs) == 3 and all(r.startswith("SAGG-RIAC-local_noise=") for r in runs)
    one = out / "runs" / runs[0]
    assert {p.name for p in one.iterdir()} == {
        "settings.json",
        "status.json",
        "curves.json",
        "curves.csv",
        "analysis.json",
        "shares.json",
    }
    s = json.loads((one / "shares.json").read_text())
    assert s["iterations"] == 30 and sum(s["strategy"].values()) == pytest.approx(1.0)
    settings_ = json.loads((one / "settings.json").read_text())
    assert settings_["learner"]["local_noise"] in (0.02, 0.1)
    with (out / "cells.csv").open() as fh:
        assert len(list(csv.DictReader(fh))) == 2
    cells = sorted(p.name for p in (out / "cells").iterdir())
    assert cells == ["SAGG-RIAC-local_noise=0.02.csv", "SAGG-RIAC-local_noise=0.1.csv"]
    with (out / "cells" / cells[0]).open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:3] == ["iteration", "global_mean", "global_std"]
    assert [r[0] for r in rows[1:]] == ["0", "10", "20", "30"]
