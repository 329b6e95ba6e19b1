"""The study's report on hand-made exported runs: tables, shares, paired main effects, figures,
and ``impb study`` writing them."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from tests.helpers.impb_study import impb_study
from worker.experiment.study import load, main_effects, report, to_markdown

ROOT = Path(__file__).resolve().parents[3]
SPACES = [f"Omega{i}" for i in range(6)]
GRID = {"learner.cost_procedure": [1.0, 0.5], "learner.local_noise": [0.05, 0.01]}


def _run(out: Path, algorithm: str, seed: int, learner: dict, final: float) -> None:
    d = out / "runs" / f"{algorithm}-{json.dumps(learner, sort_keys=True)}-{seed}"
    d.mkdir(parents=True)
    settings = {"algorithm": algorithm, "seed": seed, "iterations": 10, "learner": learner}
    curves = {
        "iterations": [0, 10],
        "global": [5.0, final],
        "spaces": {s: [5.0, final + k] for k, s in enumerate(SPACES)},
    }
    shares = {
        "iterations": 10,
        "strategy": {"random": 0.2, "policy": 0.5, "procedure": 0.3},
        "goals": 8,
        "goal_space": {s: (1.0 if s == "Omega1" else 0.0) for s in SPACES},
    }
    for name, data in (("settings", settings), ("curves", curves), ("shares", shares)):
        (d / f"{name}.json").write_text(json.dumps(data))


@pytest.fixture
def exported(tmp_path: Path) -> Path:
    """IM-PB at 4 cells x 3 seeds: final = 1 + 0.1 (cost 0.5) - 0.2 (noise 0.01) + seed/100;
    SAGG-RIAC at its 2 cells (it reads the noise, not the procedures' cost), the baselines once."""
    out = tmp_path / "study"
    out.mkdir()
    (out / "experiment.json").write_text(json.dumps({"grid": GRID}))
    for seed in range(3):
        for noise in GRID["learner.local_noise"]:
            for cost in GRID["learner.cost_procedure"]:
                learner = {"cost_procedure": cost, "local_noise": noise}
                base = 1.0 + (0.1 if cost == 0.5 else 0) - (0.2 if noise == 0.01 else 0)
                _run(out, "IM-PB", seed, learner, base + seed / 100)
            _run(out, "SAGG-RIAC", seed, {"local_noise": noise}, 2.0 + noise + seed / 100)
        _run(out, "RandomPolicy", seed, {}, 3.0)
        _run(out, "Random-PB", seed, {}, 1.5 - seed / 10)
    return out


def test_main_effects_are_the_paired_differences(exported: Path) -> None:
    runs = load(exported, list(GRID))
    effects = {e["factor"]: e for e in main_effects(runs, GRID)}
    cost = effects["learner.cost_procedure"]
    assert (cost["a"], cost["b"], cost["pairs"]) == (1.0, 0.5, 2)
    assert cost["error"]["global"]["mean"] == pytest.approx(0.1)
    assert cost["error"]["global"]["std"] == pytest.approx(0.0, abs=1e-12)
    noise = effects["learner.local_noise"]
    assert noise["error"]["Omega3"]["mean"] == pytest.approx(-0.2)
    # The margin's best other is Random-PB (mean 1.4) in every cell, so the margin moves as the
    # error does.
    assert noise["margin"]["global"]["mean"] == pytest.approx(-0.2)


def test_final_table_and_shares(exported: Path) -> None:
    rep = report(exported)
    assert rep["runs"] == 3 * (4 + 2 + 2)
    rows = {(r["algorithm"], r["label"]): r for r in rep["final"]}
    assert len(rows) == 8
    rpb = rows[("Random-PB", "(one cell)")]
    assert rpb["global"]["mean"] == pytest.approx(1.4) and rpb["global"]["std"] == pytest.approx(
        0.1
    )
    impb = rows[("IM-PB", "cost_procedure=1.0, local_noise=0.05")]
    assert impb["Omega2"]["mean"] == pytest.approx(3.01)
    assert len(rep["shares"]) == 4
    assert rep["shares"][0]["strategy"]["procedure"]["mean"] == pytest.approx(0.3)
    md = to_markdown(rep)
    assert "| IM-PB | cost_procedure=1.0, local_noise=0.05 | 3 | 1.010 ± 0.010" in md


def test_impb_study_writes_the_report_and_figures(exported: Path) -> None:
    proc = impb_study(exported)
    assert proc.returncode == 0, proc.stderr
    assert (exported / "study.md").read_text().startswith("# Sensitivity study: 24 runs")
    curves = (exported / "figures" / "study_curves.svg").read_text()
    assert curves.count('class="series"') == 4 * 4  # 4 IM-PB cells, 4 algorithms each
    heat = (exported / "figures" / "study_final_errors.svg").read_text()
    assert heat.count('class="cell"') == 8 * 7


def test_impb_study_refuses_a_directory_that_is_no_export(tmp_path: Path) -> None:
    proc = impb_study(tmp_path)
    assert proc.returncode == 2 and "not an exported experiment" in proc.stderr


@pytest.mark.parametrize("kept", ["study", "open", "open-confirm"])
def test_impb_study_gives_back_the_kept_study_md_byte_for_byte(tmp_path: Path, kept: str) -> None:
    """Each kept study's export gives back its study.md: the factorial sensitivity study, the
    one-at-a-time study of the open questions and its confirmation (the report chosen by the
    experiment's design)."""
    source = ROOT / "docs" / "results" / kept
    copy = tmp_path / "study"
    shutil.copytree(source, copy, ignore=shutil.ignore_patterns("study.md", "study.json"))
    proc = impb_study(copy)
    assert proc.returncode == 0, proc.stderr
    assert (copy / "study.md").read_bytes() == (source / "study.md").read_bytes()


def test_an_experiment_without_a_grid_gets_the_claims_report(tmp_path: Path) -> None:
    """A confirmation at chosen settings has one cell per algorithm: its report is the
    one-at-a-time one (claims per IM-PB cell, shares), titled so, with no effects table."""
    out = tmp_path / "confirm"
    out.mkdir()
    (out / "experiment.json").write_text(json.dumps({"design": "grid", "grid": {}}))
    for seed in range(3):
        for algorithm, final in (("RandomPolicy", 3.0), ("SAGG-RIAC", 2.0), ("Random-PB", 1.5)):
            _run(out, algorithm, seed, {}, final + seed / 100)
        _run(out, "IM-PB", seed, {}, 1.0 + seed / 100)
    proc = impb_study(out)
    assert proc.returncode == 0, proc.stderr
    md = (out / "study.md").read_text()
    assert md.startswith("# Study without a grid: 12 runs, one cell per algorithm")
    assert "## Claims per IM-PB cell" in md and "## Effects" not in md
    assert "| IM-PB | default | 3 | 1.010 ± 0.010" in md
