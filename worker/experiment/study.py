"""The sensitivity study's report, from an experiment exported by ``impb export``; a factorial
one here, a one-at-a-time one in ``worker.experiment.study_one_at_a_time`` (by the design).

The study (docs/model.md, "Sensitivity study") crosses the settings where the paper is
silent (the progress measure, the local noise, the procedure strategy's cost) over the four
algorithms; the service runs it as one grid experiment and ``impb export`` writes its runs as
directories. This module reads those directories and computes what the report shows:

- the final errors per (algorithm, cell): mean and sample std over seeds, global and per space;
- IM-PB's share of iterations by executed strategy and of goals per space, per cell;
- the main effects: for each factor, the mean over the other factors' IM-PB cells of the paired
  (same seed) difference of IM-PB's final error between the factor's two values, with its std
  over seeds; and the same for claim 2's margin (IM-PB's final error minus the best other
  algorithm's mean, the others being SAGG-RIAC at the same shared factors and the two
  baselines' single cells).

Everything is computed from plain JSON, so ``impb study DIR`` gives the same report from the
files kept under ``docs/results/`` as from a fresh export.
"""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from worker.cells import mean_std
from worker.experiment import study_one_at_a_time as one_at_a_time
from worker.experiment import study_one_at_a_time_markdown as one_at_a_time_markdown
from worker.experiment.study_design import (
    ONE_AT_A_TIME,
    DesignError,
    base_values,
    design_of,
    setting_at,
)
from worker.grid import reads
from worker.numerics.sample_std import sample_std
from worker.settings import algorithms
from worker.world.spaces import SPACE_NAMES

Cell = tuple[tuple[str, Any], ...]
COLUMNS: tuple[str, ...] = ("global", *SPACE_NAMES)
OTHERS: tuple[str, ...] = ("SAGG-RIAC", "RandomPolicy", "Random-PB")


@dataclass(frozen=True)
class StudyRun:
    """One exported run: its algorithm, seed, cell (the factors its algorithm reads), its
    final errors per column, its curves and its shares."""

    algorithm: str
    seed: int
    cell: Cell
    final: dict[str, float]
    curves: dict[str, Any]
    shares: dict[str, Any] | None
    analysis: dict[str, Any] | None


def final_errors(curves: Mapping[str, Any]) -> dict[str, float]:
    out = {"global": float(curves["global"][-1])}
    out.update({name: float(values[-1]) for name, values in curves["spaces"].items()})
    return out


def load(directory: Path, factors: Sequence[str]) -> list[StudyRun]:
    runs = []
    for run_dir in sorted((directory / "runs").iterdir()):
        settings = json.loads((run_dir / "settings.json").read_text())
        curves = json.loads((run_dir / "curves.json").read_text())
        algorithm = settings["algorithm"]
        cell = tuple((f, setting_at(settings, f)) for f in factors if reads(algorithm, f))
        runs.append(
            StudyRun(
                algorithm=algorithm,
                seed=int(settings["seed"]),
                cell=cell,
                final=final_errors(curves),
                curves=curves,
                shares=_maybe_json(run_dir / "shares.json"),
                analysis=_maybe_json(run_dir / "analysis.json"),
            )
        )
    return runs


def _maybe_json(path: Path) -> Any:
    return json.loads(path.read_text()) if path.exists() else None


def grid_of(directory: Path) -> dict[str, list[Any]]:
    """The grid (paths and values), from the exported experiment record."""
    info = json.loads((directory / "experiment.json").read_text())
    return dict(info.get("grid") or {})


def cell_label(cell: Sequence[tuple[str, Any]]) -> str:
    return ", ".join(f"{path.split('.')[-1]}={value}" for path, value in cell) or "(one cell)"


def groups(runs: Sequence[StudyRun]) -> dict[tuple[str, Cell], list[StudyRun]]:
    """Runs by (algorithm, cell), in the order of ``ALGORITHM_ORDER`` then of cells."""
    out: dict[tuple[str, Cell], list[StudyRun]] = defaultdict(list)
    for r in runs:
        out[(r.algorithm, r.cell)].append(r)
    return dict(sorted(out.items(), key=lambda kv: (_order(kv[0][0]), str(kv[0][1]))))


def _order(algorithm: str) -> int:
    known = algorithms()
    return known.index(algorithm) if algorithm in known else len(known)


def final_table(runs: Sequence[StudyRun]) -> list[dict[str, Any]]:
    """One row per (algorithm, cell): seeds and final error mean and std per column."""
    rows = []
    for (algorithm, cell), members in groups(runs).items():
        row: dict[str, Any] = {
            "algorithm": algorithm,
            "cell": dict(cell),
            "label": cell_label(cell),
            "runs": len(members),
        }
        for c in COLUMNS:
            row[c] = mean_std([m.final[c] for m in members])
        rows.append(row)
    return rows


def impb_shares(runs: Sequence[StudyRun]) -> list[dict[str, Any]]:
    """Per IM-PB cell: mean (over seeds) share of iterations by executed strategy and of goals
    per space."""
    rows = []
    for (algorithm, cell), members in groups(runs).items():
        if algorithm != "IM-PB" or any(m.shares is None for m in members):
            continue
        strategy = {
            k: mean_std([m.shares["strategy"][k] for m in members])  # type: ignore[index]
            for k in members[0].shares["strategy"]  # type: ignore[index]
        }
        goal_space = {
            k: mean_std([m.shares["goal_space"][k] for m in members])  # type: ignore[index]
            for k in SPACE_NAMES
        }
        rows.append(
            {
                "cell": dict(cell),
                "label": cell_label(cell),
                "strategy": strategy,
                "goals": goal_space,
            }
        )
    return rows


def comparators(
    cell: Sequence[tuple[str, Any]], runs: Sequence[StudyRun]
) -> dict[str, list[StudyRun]]:
    """The runs IM-PB's cell is compared with: each other algorithm at the values of the
    factors it shares with the cell (SAGG-RIAC at the same progress and noise; the baselines,
    which read none of the factors, their single cell)."""
    values = dict(cell)
    out: dict[str, list[StudyRun]] = {}
    for algorithm in OTHERS:
        out[algorithm] = [
            r
            for r in runs
            if r.algorithm == algorithm and all(values.get(p) == v for p, v in r.cell)
        ]
    return out


def margins(
    impb: Sequence[StudyRun], others: Mapping[str, Sequence[StudyRun]]
) -> dict[int, dict[str, float]]:
    """Claim 2's margin per seed and column: IM-PB's final error minus the best (least) mean
    final error of the other algorithms (negative: IM-PB is ahead)."""
    best = {
        c: min(float(np.mean([r.final[c] for r in rs])) for rs in others.values() if rs)
        for c in COLUMNS
    }
    return {r.seed: {c: r.final[c] - best[c] for c in COLUMNS} for r in impb}


def main_effects(
    runs: Sequence[StudyRun], grid: Mapping[str, Sequence[Any]]
) -> list[dict[str, Any]]:
    """Per factor read by IM-PB with two values (``a`` first, ``b`` second, in the grid's
    order): the mean over the other factors' IM-PB cells of the paired (same seed)
    difference ``error(b) - error(a)``, with its std over seeds, for the final error and for
    claim 2's margin, per column."""
    impb = [r for r in runs if r.algorithm == "IM-PB"]
    by_cell: dict[Cell, dict[int, StudyRun]] = defaultdict(dict)
    for r in impb:
        by_cell[r.cell][r.seed] = r
    margin_of = {
        cell: margins(list(seeds.values()), comparators(cell, runs))
        for cell, seeds in by_cell.items()
    }
    out = []
    for factor, values in grid.items():
        if len(values) != 2 or not reads("IM-PB", factor):
            continue
        a, b = values
        diffs: dict[str, list[list[list[float]]]] = {"error": [], "margin": []}
        for cell, seeds in by_cell.items():
            if dict(cell)[factor] != a:
                continue
            twin = tuple((p, b if p == factor else v) for p, v in cell)
            if twin not in by_cell:
                continue
            common = sorted(set(seeds) & set(by_cell[twin]))
            diffs["error"].append(
                [[by_cell[twin][s].final[c] - seeds[s].final[c] for c in COLUMNS] for s in common]
            )
            diffs["margin"].append(
                [[margin_of[twin][s][c] - margin_of[cell][s][c] for c in COLUMNS] for s in common]
            )
        row: dict[str, Any] = {"factor": factor, "a": a, "b": b, "pairs": len(diffs["error"])}
        for kind, blocks in diffs.items():
            if not blocks:
                continue
            # (cells, seeds, columns): the effect is the mean over cells of each seed's
            # difference, then mean and std over seeds.
            per_seed = np.asarray(blocks, dtype=float).mean(axis=0)
            row[kind] = {
                c: {
                    "mean": float(per_seed[:, k].mean()),
                    "std": float(sample_std(per_seed[:, k])),
                }
                for k, c in enumerate(COLUMNS)
            }
        out.append(row)
    return out


def report(directory: Path) -> dict[str, Any]:
    """The study's report, of its design (``worker.experiment.study_design``): the factorial
    one below, or the one-at-a-time one (``worker.experiment.study_one_at_a_time``), which is
    also that of an experiment without a grid (a confirmation at chosen settings)."""
    grid = grid_of(directory)
    runs = load(directory, list(grid))
    info = json.loads((directory / "experiment.json").read_text())
    try:
        base: dict[str, Any] | None = base_values(info, list(grid))
    except DesignError:
        base = None
    if design_of(info, runs, base) == ONE_AT_A_TIME:
        if base is None:
            base_values(info, list(grid))  # raises, naming the path without a default
        return one_at_a_time.report(runs, base or {})
    return {
        "factors": list(grid),
        "runs": len(runs),
        "final": final_table(runs),
        "shares": impb_shares(runs),
        "effects": main_effects(runs, grid),
    }


def _ms(v: Mapping[str, float], digits: int = 3) -> str:
    return f"{v['mean']:.{digits}f} ± {v['std']:.{digits}f}"


def to_markdown(rep: Mapping[str, Any]) -> str:
    """The report's tables as Markdown (``study.md``): final errors, IM-PB's shares, effects
    (a one-at-a-time report: ``worker.experiment.study_one_at_a_time_markdown``)."""
    if rep.get("design") == ONE_AT_A_TIME:
        return one_at_a_time_markdown.to_markdown(rep)
    strategies = ("random", "policy", "procedure")
    effects = [
        [row["factor"], f"{row['a']} -> {row['b']}", label, *(_ms(row[kind][c]) for c in COLUMNS)]
        for row in rep["effects"]
        for kind, label in (("error", "final error"), ("margin", "claim 2 margin"))
        if kind in row
    ]
    lines = [
        f"# Sensitivity study: {rep['runs']} runs, factors {', '.join(rep['factors'])}",
        *one_at_a_time_markdown.section(
            "Final errors (mean ± std over seeds; lower is better)",
            ["algorithm", "cell", "runs", *COLUMNS],
            [
                [r["algorithm"], r["label"], r["runs"], *(_ms(r[c]) for c in COLUMNS)]
                for r in rep["final"]
            ],
        ),
        *one_at_a_time_markdown.section(
            "IM-PB: share of iterations by executed strategy, and of goals per space",
            ["cell", *strategies, *SPACE_NAMES],
            [
                [
                    r["label"],
                    *(f"{r['strategy'][k]['mean']:.3f}" for k in strategies),
                    *(f"{r['goals'][k]['mean']:.3f}" for k in SPACE_NAMES),
                ]
                for r in rep["shares"]
            ],
        ),
        *one_at_a_time_markdown.section(
            "Main effects on IM-PB (paired by seed: b minus a; mean ± std over seeds)",
            ["factor", "a -> b", "kind", *COLUMNS],
            effects,
        ),
    ]
    return "\n".join(lines) + "\n"
