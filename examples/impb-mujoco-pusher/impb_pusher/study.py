"""The pusher study's tables (docs/results-pusher.md), from an experiment written by ``impb
export``: ``python -m impb_pusher.study docs/results/pusher``.

``impb study`` reads the arm's six spaces and a grid's cells, and ``impb reproduce
--summary-only`` (which gives this study's ``summary.csv`` and figures) adds the arm paper's
five claims, which name the arm's spaces; neither says what this study asks. This module reads
the same kept files (``runs/*/curves.json``, ``analysis.json``, ``shares.json``) and prints, as
Markdown, what the results page shows: the final errors, how much each learner still gained over
the second half of its run, the chosen policy sizes per space, the shares of strategies and,
last, the Welch tests between every pair at the end. The page holds this output verbatim, and the
plugin's tests check that it still is what the kept files say.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np

from worker.evaluation.claims import pooled_histogram, welch
from worker.numerics.sample_std import sample_std

__all__ = ["ORDER", "Run", "load", "main", "report"]

ORDER = ("RandomPolicy", "Random-Goal", "SAGG-RIAC", "Random-PB", "IM-PB")
"""The learners as the tables list them: the plain ones first, the procedural ones last."""


@dataclass(frozen=True)
class Run:
    """One exported run's kept files, read."""

    algorithm: str
    seed: int
    curves: dict[str, Any]
    analysis: dict[str, Any] | None
    shares: dict[str, Any] | None


def load(directory: Path) -> list[Run]:
    """The runs under ``directory/runs``; a directory without them is refused by name."""
    runs_dir = directory / "runs"
    if not runs_dir.is_dir():
        raise SystemExit(f"{directory}: no runs/ directory (is it an impb export?)")
    runs = []
    for run_dir in sorted(runs_dir.iterdir()):
        settings = json.loads((run_dir / "settings.json").read_text())

        def optional(name: str, where: Path = run_dir) -> dict[str, Any] | None:
            path = where / name
            return json.loads(path.read_text()) if path.exists() else None

        runs.append(
            Run(
                algorithm=settings["algorithm"],
                seed=int(settings["seed"]),
                curves=json.loads((run_dir / "curves.json").read_text()),
                analysis=optional("analysis.json"),
                shares=optional("shares.json"),
            )
        )
    return runs


def _by_algorithm(runs: Sequence[Run]) -> dict[str, list[Run]]:
    present = {r.algorithm for r in runs}
    names = [a for a in ORDER if a in present] + sorted(present - set(ORDER))
    return {a: sorted((r for r in runs if r.algorithm == a), key=lambda r: r.seed) for a in names}


def _series(run: Run, column: str) -> list[float]:
    values = run.curves["global"] if column == "global" else run.curves["spaces"][column]
    return [float(v) for v in values]


def _columns(runs: Sequence[Run]) -> list[str]:
    return ["global", *runs[0].curves["spaces"]]


def _mean_std(values: Sequence[float]) -> str:
    return f"{np.mean(values):.4f} ± {float(sample_std(np.array(values))):.4f}"


def final_table(groups: Mapping[str, list[Run]], columns: Sequence[str]) -> str:
    """Final error per learner and column, mean ± sample std over seeds, the lowest mean bold."""
    finals = {a: {c: [_series(r, c)[-1] for r in rs] for c in columns} for a, rs in groups.items()}
    best = {c: min(groups, key=lambda a: float(np.mean(finals[a][c]))) for c in columns}
    lines = ["| learner | " + " | ".join(columns) + " |", "|---" * (len(columns) + 1) + "|"]
    for a in groups:
        cells = []
        for c in columns:
            text = _mean_std(finals[a][c])
            cells.append(f"**{text}**" if best[c] == a else text)
        lines.append(f"| {a} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def gain_table(groups: Mapping[str, list[Run]], columns: Sequence[str]) -> str:
    """How far each learner's mean error still fell over the second half of its run and over
    its last tenth, in percent of the value at the start of that stretch: whether the curves
    have flattened."""
    iterations = next(iter(groups.values()))[0].curves["iterations"]
    last = iterations[-1]
    half = min(iterations, key=lambda i: abs(i - last / 2))
    tenth = min(iterations, key=lambda i: abs(i - last * 0.9))
    lines = [
        f"| learner | column | mean at {half:,} | mean at {last:,} | fall over the second half "
        f"| fall over the last tenth ({tenth:,} to {last:,}) |",
        "|---|---|---|---|---|---|",
    ]
    for a, rs in groups.items():
        for c in columns:
            mean = np.mean([_series(r, c) for r in rs], axis=0)
            at = dict(zip(iterations, mean, strict=True))
            second = 100 * (at[half] - at[last]) / at[half]
            final = 100 * (at[tenth] - at[last]) / at[tenth]
            lines.append(
                f"| {a} | {c} | {at[half]:.4f} | {at[last]:.4f} | {second:.1f} % | {final:.1f} % |"
            )
    return "\n".join(lines)


def welch_table(groups: Mapping[str, list[Run]], columns: Sequence[str]) -> str:
    """Every pair of learners at the end, per column, by the lab's Welch test (two-sided,
    p < 0.05, ``worker.evaluation.claims.welch``): the p and who is lower."""
    lines = ["| A against B | " + " | ".join(columns) + " |", "|---" * (len(columns) + 1) + "|"]
    for a, b in combinations(groups, 2):
        cells = []
        for c in columns:
            test = welch(
                [_series(r, c)[-1] for r in groups[a]], [_series(r, c)[-1] for r in groups[b]]
            )
            p = test.get("p")
            said = {"beats": f"{a} lower", "loses": f"{b} lower"}.get(
                test["verdict"], test["verdict"]
            )
            cells.append(f"p = {p:.2g}, {said}" if p is not None else said)
        lines.append(f"| {a} against {b} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _reading(analysis: Mapping[str, Any], gamma: float) -> Mapping[str, Any] | None:
    if analysis.get("gamma") == gamma:
        return analysis
    return next((r for r in analysis.get("readings", []) if r.get("gamma") == gamma), None)


def sizes_table(groups: Mapping[str, list[Run]], gamma: float) -> str:
    """Per learner and space, the sizes of the known policies a learner would use for the
    analysis' random goals (least ``distance * gamma ** size``), pooled over seeds: the most
    chosen size, the mean size, and the share of each size."""
    rows = []
    width = 0
    for a, rs in groups.items():
        readings = [x for r in rs if r.analysis and (x := _reading(r.analysis, gamma))]
        if not readings:
            continue
        for space in readings[0]["spaces"]:
            pooled = pooled_histogram(readings, space)
            width = max(width, len(pooled["sizes"]))
            rows.append((a, space, pooled))
    head = " | ".join(str(s) for s in range(1, width + 1))
    lines = [f"| learner | space | most chosen | mean size | {head} |", "|---" * (width + 4) + "|"]
    for a, space, pooled in rows:
        share = pooled["share"] + [0.0] * (width - len(pooled["share"]))
        mean = float(np.dot(pooled["sizes"], pooled["share"]))
        most = pooled["sizes"][int(np.argmax(pooled["counts"]))]
        cells = " | ".join(f"{100 * s:.0f} %" for s in share)
        lines.append(f"| {a} | {space} | {most} | {mean:.2f} | {cells} |")
    return "\n".join(lines)


def shares_table(groups: Mapping[str, list[Run]]) -> str:
    """Per learner, the mean share (over seeds) of its iterations by executed strategy and of
    its goals per space, from each run's ``shares.json``."""
    strategies: list[str] = []
    spaces: list[str] = []
    for rs in groups.values():
        for r in rs:
            if r.shares:
                strategies += [s for s in r.shares["strategy"] if s not in strategies]
                spaces += [s for s in r.shares["goal_space"] if s not in spaces]
    lines = [
        "| learner | "
        + " | ".join(strategies)
        + " | "
        + " | ".join(f"goals in {s}" for s in spaces)
        + " |",
        "|---" * (len(strategies) + len(spaces) + 1) + "|",
    ]
    for a, rs in groups.items():
        kept = [r.shares for r in rs if r.shares]
        if not kept:
            continue
        cells = [
            f"{100 * np.mean([k['strategy'].get(s, 0) for k in kept]):.1f} %" for s in strategies
        ]
        cells += [
            f"{100 * np.mean([k['goal_space'].get(s, 0) for k in kept]):.1f} %" for s in spaces
        ]
        lines.append(f"| {a} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def report(directory: Path) -> str:
    runs = load(directory)
    if not runs:
        raise SystemExit(f"{directory}: runs/ holds no run")
    groups = _by_algorithm(runs)
    columns = _columns(runs)
    seeds = sorted({r.seed for r in runs})
    gammas = sorted(
        {float(r.analysis["gamma"]) for r in runs if r.analysis}
        | {float(x["gamma"]) for r in runs if r.analysis for x in r.analysis.get("readings", [])}
    )
    parts = [
        f"Final errors (iteration {runs[0].curves['iterations'][-1]:,}; mean ± sample std over "
        f"seeds {', '.join(map(str, seeds))}; metres, lower is better):",
        final_table(groups, columns),
        "Mean error's fall:",
        gain_table(groups, columns),
    ]
    for gamma in sorted(gammas, reverse=True):
        parts += [f"Chosen policy sizes, gamma = {gamma:g}:", sizes_table(groups, gamma)]
    parts += [
        "Shares of iterations by strategy, and of goals by space:",
        shares_table(groups),
        "Welch's two-sided t-test at the end, every pair (p < 0.05 says who is lower):",
        welch_table(groups, columns),
    ]
    return "\n\n".join(parts) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m impb_pusher.study", description=__doc__)
    parser.add_argument("directory", type=Path, help="a directory written by impb export")
    args = parser.parse_args(argv)
    print(report(args.directory), end="")


if __name__ == "__main__":
    main()
