"""The one-at-a-time study's report on hand-made exported runs whose numbers are known: the
final errors, the claims per IM-PB cell against the matching cells (claim 2's two readings with
their p), IM-PB's shares and policy sizes, and the paired effects with their confidence
intervals, checked by hand; and ``impb study`` choosing it by the design."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import stats

from tests.helpers.impb_study import impb_study
from worker.experiment.study import report, to_markdown
from worker.experiment.study_one_at_a_time import matching_cell

SPACES = [f"Omega{i}" for i in range(6)]
DEFAULTS = {"cost_procedure": 1.0, "local_noise": 0.05, "max_policy_size": 10}
# Each setting varied alone: cost_procedure read by IM-PB only, local_noise by IM-PB and
# SAGG-RIAC, max_policy_size by all four (the matching rule is over what each reads).
GRID = {
    "learner.cost_procedure": [0.5],
    "learner.local_noise": [0.01],
    "learner.max_policy_size": [12],
}
READS = {
    "IM-PB": ("cost_procedure", "local_noise", "max_policy_size"),
    "SAGG-RIAC": ("local_noise", "max_policy_size"),
    "Random-PB": ("max_policy_size",),
    "RandomPolicy": ("max_policy_size",),
}
JITTER = (-0.01, 0.0, 0.01)  # the cost cell's paired differences: 0.1 + these


def final_of(algorithm: str, change: dict[str, Any], seed: int) -> float:
    """The global final error by algorithm, the setting it changes (none: the default) and
    seed; each space's is this plus its index, IM-PB's Omega0 this plus 5 (it loses there)."""
    if algorithm == "IM-PB":
        base = 1.0 + seed / 10
        if "cost_procedure" in change:
            return base + 0.1 + JITTER[seed]
        if "local_noise" in change:
            return base - 0.2
        return base + (0.05 if "max_policy_size" in change else 0.0)
    if algorithm == "SAGG-RIAC":
        base = 2.0 + seed / 100
        return base + (0.5 if "local_noise" in change else 0.3 if change else 0.0)
    if algorithm == "Random-PB":
        return 1.5 - seed / 10 - (0.3 if change else 0.0)
    return 3.0


ANALYSIS = {
    "gamma": 1.2,
    "goals": 4,
    "spaces": {
        "Omega0": {"sizes": [1, 2, 3], "counts": [3, 1, 0]},
        "Omega1": {"sizes": [1, 2, 3], "counts": [0, 1, 3]},
        "Omega2": {"sizes": [1, 2, 3], "counts": [0, 2, 2]},
    },
}


def _run(out: Path, algorithm: str, change: dict[str, Any], seed: int) -> None:
    learner = {k: change.get(k, DEFAULTS[k]) for k in READS[algorithm]}
    d = out / "runs" / f"{algorithm}-{json.dumps(change, sort_keys=True)}-{seed}"
    d.mkdir(parents=True)
    final = final_of(algorithm, change, seed)
    ends = {
        s: final + k + (5 if algorithm == "IM-PB" and k == 0 else 0) for k, s in enumerate(SPACES)
    }
    files: dict[str, Any] = {
        "settings": {"algorithm": algorithm, "seed": seed, "iterations": 10, "learner": learner},
        "curves": {
            "iterations": [0, 10],
            "global": [5.0, final],
            "spaces": {s: [5.0, e] for s, e in ends.items()},
        },
        "shares": {
            "iterations": 10,
            "strategy": {
                "random": 0.0,
                "policy": 0.25 + seed / 100,
                "procedure": 0.75 - seed / 100,
            },
            "goals": 10,
            "goal_space": {s: (0.5 if s in ("Omega0", "Omega1") else 0.0) for s in SPACES},
        },
    }
    if algorithm == "IM-PB":
        files["analysis"] = ANALYSIS
    for name, data in files.items():
        (d / f"{name}.json").write_text(json.dumps(data))


def export(out: Path, *, design: str | None) -> Path:
    out.mkdir()
    info: dict[str, Any] = {"grid": GRID, "settings": {"learner": dict(DEFAULTS)}}
    if design is not None:
        info["design"] = design
    (out / "experiment.json").write_text(json.dumps(info))
    for algorithm, reads in READS.items():
        changes = [{}] + [
            {p.split(".")[1]: v[0]} for p, v in GRID.items() if p.split(".")[1] in reads
        ]
        for change in changes:
            for seed in range(3):
                _run(out, algorithm, change, seed)
    return out


@pytest.fixture
def exported(tmp_path: Path) -> Path:
    return export(tmp_path / "study", design="one-at-a-time")


def _by(rows: list[dict[str, Any]], *keys: str) -> dict[Any, dict[str, Any]]:
    return {tuple(r[k] for k in keys) if len(keys) > 1 else r[keys[0]]: r for r in rows}


def test_final_errors_per_algorithm_and_cell(exported: Path) -> None:
    rep = report(exported)
    assert rep["design"] == "one-at-a-time" and rep["runs"] == 3 * (4 + 3 + 2 + 2)
    rows = _by(rep["final"], "algorithm", "label")
    assert [label for a, label in rows if a == "IM-PB"] == [
        "default",
        "cost_procedure=0.5",
        "local_noise=0.01",
        "max_policy_size=12",
    ]
    assert rows[("IM-PB", "default")]["global"]["mean"] == pytest.approx(1.1)
    assert rows[("IM-PB", "default")]["global"]["std"] == pytest.approx(0.1)
    assert rows[("IM-PB", "default")]["Omega0"]["mean"] == pytest.approx(6.1)
    assert rows[("Random-PB", "max_policy_size=12")]["Omega2"]["mean"] == pytest.approx(3.1)


def test_each_impb_cell_is_compared_with_the_cells_that_agree_on_what_they_read(
    exported: Path,
) -> None:
    claims = _by(report(exported)["claims"], "label")
    assert claims["max_policy_size=12"]["compared"] == {
        "RandomPolicy": "max_policy_size=12",
        "SAGG-RIAC": "max_policy_size=12",
        "Random-PB": "max_policy_size=12",
    }
    assert claims["local_noise=0.01"]["compared"] == {
        "RandomPolicy": "default",
        "SAGG-RIAC": "local_noise=0.01",
        "Random-PB": "default",
    }
    assert set(claims["cost_procedure=0.5"]["compared"].values()) == {"default"}


def test_an_algorithm_without_the_matching_cell_is_compared_at_its_default() -> None:
    base = {"learner.local_noise": 0.05, "learner.max_policy_size": 10}
    sagg = [(("learner.local_noise", 0.05), ("learner.max_policy_size", 10))]
    impb = (("learner.local_noise", 0.01), ("learner.max_policy_size", 10))
    assert matching_cell(impb, sagg, base) == sagg[0]
    assert matching_cell(impb, [], base) is None


def test_claim2_both_readings_per_cell_with_their_p(exported: Path) -> None:
    claims = _by(report(exported)["claims"], "label")
    strict, without = claims["default"]["claim2"]["readings"]
    # IM-PB loses on Omega0 (its error there is 5 above) and beats all three elsewhere.
    assert (strict["holds"], strict["fails_on"]) == (False, ["Omega0"])
    assert (without["name"], without["holds"]) == ("without Omega0", True)
    impb = np.array([1.0, 1.1, 1.2]) + 1  # Omega1: the final plus 1
    pb = np.array([1.5, 1.4, 1.3]) + 1
    assert without["p"]["Omega1"]["Random-PB"] == pytest.approx(
        stats.ttest_ind(impb, pb, equal_var=False).pvalue
    )
    # At max_policy_size=12 the matching Random-PB cell (0.3 lower) is not beaten: both fail.
    strict, without = claims["max_policy_size=12"]["claim2"]["readings"]
    assert without["holds"] is False and without["fails_on"] == SPACES[1:]
    assert without["p"]["Omega3"]["Random-PB"] == pytest.approx(
        stats.ttest_ind(impb + 2.05, np.array([1.2, 1.1, 1.0]) + 3, equal_var=False).pvalue
    )
    verdicts = {c["claim"]: c["holds"] for c in claims["default"]["claims"]}
    assert verdicts[2] is False
    md = to_markdown(report(exported))
    assert "| IM-PB cell | compared with | 1: from | 2 strict | 2 without Omega0 |" in md
    row = next(line for line in md.splitlines() if line.startswith("| default |"))
    assert "| not: Omega0 RP:L " in row and "| holds |" in row


def test_impb_shares_and_mean_policy_size_per_cell(exported: Path) -> None:
    shares = _by(report(exported)["shares"], "label")
    assert len(shares) == 4
    default = shares["default"]
    assert default["strategy"]["procedure"]["mean"] == pytest.approx(0.74)
    assert default["goals"]["Omega1"]["mean"] == pytest.approx(0.5)
    # Omega0: sizes 1, 1, 1, 2 -> 1.25; Omega1: 2, 3, 3, 3 -> 2.75; Omega2: 2.5.
    sizes = {k: v["mean"] for k, v in default["policy_size"].items()}
    assert sizes == pytest.approx({"Omega0": 1.25, "Omega1": 2.75, "Omega2": 2.5})


def test_paired_effects_with_their_95_percent_intervals(exported: Path) -> None:
    effects = _by(report(exported)["effects"], "algorithm", "label")
    assert set(effects) == {
        ("IM-PB", "cost_procedure=0.5"),
        ("IM-PB", "local_noise=0.01"),
        ("IM-PB", "max_policy_size=12"),
        ("SAGG-RIAC", "local_noise=0.01"),
        ("SAGG-RIAC", "max_policy_size=12"),
        ("Random-PB", "max_policy_size=12"),
        ("RandomPolicy", "max_policy_size=12"),
    }
    cost = effects[("IM-PB", "cost_procedure=0.5")]["global"]
    # Differences 0.09, 0.10, 0.11: mean 0.1, std 0.01; t(0.975, 2 dof) = 4.303 (t table).
    half = 4.303 * 0.01 / np.sqrt(3)
    assert (cost["n"], cost["mean"], cost["std"]) == (3, pytest.approx(0.1), pytest.approx(0.01))
    assert cost["ci"] == pytest.approx([0.1 - half, 0.1 + half], abs=1e-4)
    noise = effects[("IM-PB", "local_noise=0.01")]["Omega4"]
    assert noise["mean"] == pytest.approx(-0.2) and noise["ci"] == pytest.approx([-0.2, -0.2])
    assert effects[("SAGG-RIAC", "local_noise=0.01")]["global"]["mean"] == pytest.approx(0.5)
    assert effects[("Random-PB", "max_policy_size=12")]["Omega5"]["mean"] == pytest.approx(-0.3)
    md = to_markdown(report(exported))
    assert (
        f"| IM-PB | cost_procedure=0.5 | 3 | +0.1000 [{0.1 - half:+.4f}, {0.1 + half:+.4f}] |" in md
    )


def test_without_a_declared_design_the_cells_shape_chooses_it(tmp_path: Path) -> None:
    declared = report(export(tmp_path / "declared", design="one-at-a-time"))
    read = report(export(tmp_path / "shape", design=None))
    assert read == declared


def test_a_design_that_is_neither_is_refused(tmp_path: Path) -> None:
    out = export(tmp_path / "study", design="one-at-a-time")
    info = json.loads((out / "experiment.json").read_text())
    (out / "experiment.json").write_text(json.dumps({**info, "design": "latin square"}))
    proc = impb_study(out)
    assert proc.returncode == 2 and "design 'latin square'" in proc.stderr


def test_impb_study_writes_the_one_at_a_time_report(exported: Path) -> None:
    proc = impb_study(exported)
    assert proc.returncode == 0, proc.stderr
    md = (exported / "study.md").read_text()
    assert md.startswith("# One-at-a-time study: 33 runs")
    assert json.loads((exported / "study.json").read_text())["design"] == "one-at-a-time"
