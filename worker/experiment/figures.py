"""The experiment's figures, from the run directories that ``impb reproduce`` wrote."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from worker.evaluation.claims import IM_PB, PAPER_GAMMA
from worker.evaluation.figures import (
    curve_panels,
    write_learning_curves,
    write_policy_size_histograms,
)
from worker.experiment.results import read_run, run_dir


def write_experiment_figures(
    out: Path,
    summary: dict[str, Any],
    algorithms: Sequence[str],
    seeds: Mapping[str, Sequence[int]],
) -> list[str]:
    """Global and per-space learning curves (mean, std band) and the pooled size histograms
    (with their per-run spread; at gamma = 1 too when the claims have that reading).

    Returns the file names written, relative to ``out``.
    """
    runs = {a: [read_run(run_dir(out, a, s))["curves"] for s in seeds[a]] for a in algorithms}
    names = list(next(iter(runs.values()))[0]["spaces"])
    written = []
    write_learning_curves(out / "curves_global.svg", curve_panels(runs, ["global"]), log_x=True)
    written.append("curves_global.svg")
    write_learning_curves(
        out / "curves_spaces.svg", curve_panels(runs, names), log_x=True, columns=3
    )
    written.append("curves_spaces.svg")
    for algorithm, hist in summary.get("analysis", {}).items():
        one = read_run(run_dir(out, algorithm, seeds[algorithm][0]))["analysis"] or {}
        pooled = {
            "gamma": one.get("gamma"),
            "goals": len(seeds[algorithm]) * int(one.get("goals", 0)),  # histograms pool the seeds
            "spaces": hist,
        }
        name = f"policy_sizes_{algorithm}.svg"
        write_policy_size_histograms(out / name, pooled)
        written.append(name)
    written.extend(_paper_reading(out, summary, seeds.get(IM_PB, [])))
    return written


def _paper_reading(out: Path, summary: dict[str, Any], seeds: Sequence[int]) -> list[str]:
    """IM-PB's histograms at gamma = 1 (claim 5's first reading), when its runs have them."""
    five = next((c for c in summary.get("claims", []) if c["claim"] == 5), None)
    readings = (five or {}).get("readings", [])
    for r in readings if len(readings) > 1 else []:  # one reading: the runs' gamma is 1
        if r["gamma"] == PAPER_GAMMA and r["available"]:
            one = read_run(run_dir(out, IM_PB, seeds[0]))["analysis"] or {}
            pooled = {"gamma": r["gamma"], "goals": len(seeds) * int(one.get("goals", 0))}
            name = f"policy_sizes_{IM_PB}_gamma1.svg"
            write_policy_size_histograms(out / name, {**pooled, "spaces": r["spaces"]})
            return [name]
    return []
