"""``from worker import Lab`` and ``impb sweep`` against a live server (SQLite and PostgreSQL),
and ``impb sweep --out`` with no server."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from bench.synthetic import records
from tests.helpers.live_client import client, finish_next
from worker import Lab
from worker.protocol import STRATEGIES, EpisodeBatch
from worker.remote import lab as lab_module
from worker.remote.lab import LabError
from worker.settings import RunSettings

ROOT = Path(__file__).resolve().parents[3]
SMALL = {"iterations": 30, "evaluation": {"early": [0, 10], "every": 10, "analysis_goals": 5}}


def test_lab_launch_summary_runs_curves_episodes(live_server, admin_token) -> None:
    pd = pytest.importorskip("pandas")
    with Lab(live_server.url, admin_token) as lab:
        exp = lab.launch(
            "notebook",
            ["SAGG-RIAC", "RandomPolicy"],
            seeds=2,
            settings=SMALL,
            grid={"learner.local_noise": [0.02, 0.1]},
            tags=["nb"],
        )
        with client(live_server.url, admin_token) as api:
            done = [finish_next(api)["run_id"] for _ in range(6)]
        assert exp.wait(poll=0.1, quiet=True)["done"] == 6
        s = exp.summary()
        assert isinstance(s, pd.DataFrame) and len(s) == 3
        assert list(s.columns[:4]) == ["algorithm", "learner.local_noise", "runs", "done"]
        assert s["error_global_mean"].notna().all() and (s["done"] == 2).all()
        runs = lab.runs(experiment_id=exp.id, learner__local_noise=0.1)
        assert isinstance(runs, pd.DataFrame) and len(runs) == 2
        assert set(runs["algorithm"]) == {"SAGG-RIAC"}
        assert (lab.runs(seed=[1], experiment_id=exp.id)["seed"] == 1).all()
        # A list setting filters as the whole list.
        whole = lab.runs(experiment_id=exp.id, world__reset_angles=[0, 0, 0])
        assert len(whole) == len(lab.runs(experiment_id=exp.id))
        assert len(lab.runs(experiment_id=exp.id, world__reset_angles=(0, 0, 1))) == 0
        curves = lab.curves(experiment=exp.id)
        assert list(curves.columns[:3]) == ["run_id", "algorithm", "seed"]
        assert set(curves["space"]) == {*(f"Omega{i}" for i in range(6)), "global"}
        one = curves[(curves.run_id == done[0]) & (curves.space == "global")]
        assert one["iteration"].tolist() == [0, 10, 20, 30]
        ep = lab.episodes(done[0])
        run = lab.run(done[0])
        want = EpisodeBatch.from_records(
            records(RunSettings.model_validate(run["settings"]), 0, 30)
        )
        assert np.array_equal(ep["policies"], want.policies)
        assert np.array_equal(ep["iteration"], want.iteration)
        assert exp.extend(seeds=[2]) and exp.cancel() == 3
        with pytest.raises(LabError, match=r"learner\.nope"):
            lab.runs(learner__nope=1)
        with pytest.raises(LabError, match="404"):
            lab.experiment(99999)


def test_lab_without_pandas_returns_lists_and_says_how(live_server, admin_token, monkeypatch):
    monkeypatch.setattr(lab_module, "_pandas", lambda: None)
    monkeypatch.setattr(lab_module, "_warned", False)
    with Lab(live_server.url, admin_token) as lab:
        lab.launch("plain", ["RandomPolicy"], seeds=[4], settings=SMALL)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rows = lab.runs()
        assert isinstance(rows, list) and rows[0]["seed"] == 4
        assert any("pip install -e '.[notebook]'" in str(w.message) for w in caught)


def test_lab_reads_the_environment(monkeypatch, live_server, admin_token) -> None:
    monkeypatch.delenv("IMPB_SERVER", raising=False)
    with pytest.raises(LabError, match="IMPB_SERVER"):
        Lab()
    monkeypatch.setenv("IMPB_SERVER", live_server.url)
    monkeypatch.setenv("IMPB_TOKEN", admin_token)
    with Lab() as lab:
        assert lab.experiments() is not None


def _impb(*args: str, env: dict | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "worker.cli", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=300,
    )


def test_sweep_command_on_a_server(tmp_path, live_server, admin_token) -> None:
    f = tmp_path / "grid.json"
    f.write_text(
        json.dumps(
            {
                "name": "cli",
                "algorithms": ["IM-PB", "RandomPolicy"],
                "seeds": 2,
                "settings": SMALL,
                "grid": {"learner.cost_procedure": [1, 2]},
            }
        )
    )
    r = _impb("sweep", str(f), "--server", live_server.url, "--token", admin_token)
    assert r.returncode == 0, r.stderr
    assert "6 runs queued" in r.stdout and "/experiments/" in r.stdout
    # --follow prints progress until every run of the new experiment has ended.
    follow = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "worker.cli.main",
            "sweep",
            str(f),
            "--server",
            live_server.url,
            "--token",
            admin_token,
            "--follow",
            "--poll",
            "0.2",
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    with client(live_server.url, admin_token) as api:
        while api.get("/api/runs", params={"status": "queued"}).json()["total"] < 12:
            assert follow.poll() is None, follow.communicate()
        for _ in range(12):
            finish_next(api)
    out, err = follow.communicate(timeout=120)
    assert follow.returncode == 0, err
    assert out.strip().splitlines()[-1] == "6/6 runs done"
    # --extend: the file's seeds and values added to an experiment, only missing runs queued.
    eid = int(out.split("experiment ")[1].split(":")[0])
    f.write_text(json.dumps({"seeds": [0, 1, 2], "grid": {"learner.cost_procedure": [2, 3]}}))
    r = _impb(
        "sweep", str(f), "--server", live_server.url, "--token", admin_token, "--extend", str(eid)
    )
    assert r.returncode == 0, r.stderr
    # IM-PB: 3 values x 3 seeds = 9 (4 there); RandomPolicy: 3 seeds (2 there).
    assert f"experiment {eid}: 6 runs added" in r.stdout
    f.write_text(json.dumps({"algorithms": ["IM-PB"], "grid": {"learner.gamma": [-1]}}))
    r = _impb("sweep", str(f), "--server", live_server.url, "--token", admin_token)
    assert r.returncode == 2 and "grid.learner.gamma[0]" in r.stderr
    assert "Traceback" not in r.stderr


def test_sweep_command_here(tmp_path) -> None:
    f = tmp_path / "grid.json"
    body = {
        "name": "here",
        "algorithms": ["RandomPolicy", "Random-PB"],
        "seeds": [0, 1],
        "settings": {**SMALL, "evaluation": {**SMALL["evaluation"], "analysis_goals": 0}},
        "grid": {"learner.p_random_procedure": [0.2, 0.8]},
    }
    f.write_text(json.dumps(body))
    out = tmp_path / "out"
    r = _impb("sweep", str(f), "--out", str(out), "--jobs", "2")
    assert r.returncode == 0, r.stderr
    assert "sweep: 6 runs (0 already done)" in r.stdout
    rows = list(csv.DictReader((out / "cells.csv").open()))
    assert [(x["algorithm"], x["learner.p_random_procedure"]) for x in rows] == [
        ("RandomPolicy", "(not read)"),
        ("Random-PB", "0.2"),
        ("Random-PB", "0.8"),
    ]
    # Run again with one more seed: only the new runs are run.
    f.write_text(json.dumps({**body, "seeds": [0, 1, 2]}))
    r = _impb("sweep", str(f), "--out", str(out), "--jobs", "2")
    assert r.returncode == 0 and "9 runs (6 already done)" in r.stdout
    assert all(x["runs"] == "3" for x in csv.DictReader((out / "cells.csv").open()))


def test_lab_launches_one_at_a_time_and_an_extension_keeps_the_design(
    tmp_path, live_server, admin_token
) -> None:
    with Lab(live_server.url, admin_token) as lab:
        exp = lab.launch(
            "oat",
            ["Random-PB"],
            seeds=1,
            settings=SMALL,
            grid={"learner.p_random_procedure": [0.2, 0.5, 0.8], "iterations": [30, 20]},
            design="one-at-a-time",
        )
        info = exp.info()
        assert info["design"] == "one-at-a-time"
        assert exp.progress()["runs"] == 4  # the base, 2 more p_random_procedure, 1 iterations
    f = tmp_path / "more.json"
    f.write_text(json.dumps({"seeds": [1], "design": "grid"}))
    args = ("sweep", str(f), "--server", live_server.url, "--token", admin_token)
    r = _impb(*args, "--extend", str(exp.id))
    assert r.returncode == 2 and "design" in r.stderr and "one-at-a-time" in r.stderr
    assert "Traceback" not in r.stderr
    f.write_text(json.dumps({"seeds": [1], "design": "one-at-a-time"}))
    r = _impb(*args, "--extend", str(exp.id))
    assert r.returncode == 0, r.stderr
    assert f"experiment {exp.id}: 4 runs added" in r.stdout


def test_sweep_command_here_one_at_a_time(tmp_path) -> None:
    f = tmp_path / "oat.json"
    body = {
        "name": "oat",
        "algorithms": ["RandomPolicy", "Random-PB"],
        "seeds": [0],
        "settings": {**SMALL, "evaluation": {**SMALL["evaluation"], "analysis_goals": 0}},
        "grid": {"learner.p_random_procedure": [0.2, 0.5, 0.8], "iterations": [30, 20]},
        "design": "one-at-a-time",
    }
    f.write_text(json.dumps({**body, "design": "latin-square"}))
    out = tmp_path / "out"
    r = _impb("sweep", str(f), "--out", str(out))
    assert r.returncode == 2 and "design: 'latin-square' is not a design" in r.stderr
    assert "Traceback" not in r.stderr
    f.write_text(json.dumps(body))
    r = _impb("sweep", str(f), "--out", str(out), "--jobs", "2")
    assert r.returncode == 0, r.stderr
    # RandomPolicy reads iterations only: the base and iterations=20; Random-PB both paths:
    # the base, p_random_procedure 0.5 and 0.8, iterations 20 (6 cells in the product).
    assert "sweep: 6 runs (0 already done)" in r.stdout
    rows = list(csv.DictReader((out / "cells.csv").open()))
    assert [(x["algorithm"], x["learner.p_random_procedure"], x["iterations"]) for x in rows] == [
        ("RandomPolicy", "(not read)", "30"),
        ("RandomPolicy", "(not read)", "20"),
        ("Random-PB", "0.2", "30"),
        ("Random-PB", "0.5", "30"),
        ("Random-PB", "0.8", "30"),
        ("Random-PB", "0.2", "20"),
    ]
    assert json.loads((out / "sweep.json").read_text())["design"] == "one-at-a-time"


def test_one_naming_scheme_all_settings_and_labelled_codes(live_server, admin_token) -> None:
    """The runs, the table by cell and the curves name a setting and an error alike; every
    setting on request; spaces and strategies labelled; and the DataFrames plot."""
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")  # no display: the figure is drawn, not shown
    with Lab(live_server.url, admin_token) as lab:
        exp = lab.launch(
            "names", ["SAGG-RIAC"], seeds=1, settings=SMALL, grid={"learner.gamma": [1.2, 1.5]}
        )
        with client(live_server.url, admin_token) as api:
            done = [finish_next(api)["run_id"] for _ in range(2)]
        exp.wait(poll=0.1, quiet=True)
        summary, runs, curves = exp.summary(), exp.runs(), exp.curves()
        for table in (summary, runs, curves):
            assert "learner.gamma" in table.columns
            assert not [c for c in table.columns if c.startswith("cell.")]
        assert {"error_global_mean", "error_Omega0_mean", "error_Omega0_std"} <= set(summary)
        assert {"error_global", "error_Omega0"} <= set(runs.columns)
        assert "global_error" not in runs.columns and "global_mean" not in summary.columns
        assert "learner.local_noise" not in runs.columns  # only the cell's, unless asked
        every = exp.runs(all_settings=True)
        stored = lab.run(done[0])["settings"]
        row = every[every.id == done[0]].iloc[0]
        assert row["learner.local_noise"] == stored["learner"]["local_noise"]
        assert row["iterations"] == 30 and list(row["world.reset_angles"]) == [0, 0, 0]
        labels = dict(zip(curves.space, curves.space_label, strict=True))
        assert labels["Omega0"] == "arm tip" and labels["Omega1"] == "pen"
        assert labels["global"] == "global"
        log = lab.episodes(done[0])
        assert set(log["strategy_label"]) <= set(STRATEGIES)
        assert [STRATEGIES[k] for k in log["strategy"]] == log["strategy_label"].tolist()
        goals = log["goal_space"] >= 0
        spaces = lab.space_labels()
        want = [spaces[f"Omega{k}"] for k in log["goal_space"][goals]]
        assert log["goal_space_label"][goals].tolist() == want
        assert (log["goal_space_label"][~goals] == "").all()
        ax = (
            curves[curves.space == "global"]
            .pivot_table(index="iteration", columns="run_id", values="error")
            .plot()
        )
        assert len(ax.get_lines()) == 2


def test_every_method_and_the_install_line_are_in_docs_grids() -> None:
    """docs/grids.md names every public method of ``Lab`` and ``Experiment``, and the install
    line from a checkout; no page says the package is on an index."""
    from worker.remote.lab import Experiment

    text = (ROOT / "docs" / "grids.md").read_text()
    for cls, prefix in ((Lab, "lab."), (Experiment, ".")):
        for name in [n for n in vars(cls) if not n.startswith("_")]:
            assert f"{prefix}{name}(" in text, f"{cls.__name__}.{name} undocumented"
    assert "pip install -e '.[notebook]'" in text
    for page in (
        ROOT / "README.md",
        ROOT / "docs" / "grids.md",
        ROOT / "docs" / "notebook_example.py",
    ):
        assert "impb-lab[notebook]" not in page.read_text(), page
    extra = (ROOT / "pyproject.toml").read_text().split("notebook = [", 1)[1].split("]", 1)[0]
    assert "pandas" in extra and "matplotlib" in extra
