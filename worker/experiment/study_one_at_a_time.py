"""The report of a one-at-a-time study (each setting varied alone from the default), from an
experiment exported by ``impb export``; ``worker.experiment.study`` chooses it by the design.

What it computes, from the runs' plain JSON only:

- the final errors per (algorithm, cell): mean and sample std over seeds, global and per space;
- the claims per IM-PB cell (``worker.evaluation.claims``, claim 2 under both readings with its
  p). Each IM-PB cell is compared, for each other algorithm, with that algorithm's cell whose
  values agree with the IM-PB cell on every path the algorithm reads (the IM-PB cell's values,
  the defaults where IM-PB does not read a path), else with that algorithm's default cell;
- IM-PB's shares per cell: of iterations by executed strategy and of goals per space (each
  run's ``shares.json``), and the mean size of the policy chosen per space (each run's
  ``analysis.json`` histogram at the run's own gamma: the mean over its goals of the chosen
  policy's size, then mean and std over seeds);
- each varied cell's effect, for every algorithm: the paired (same seed) difference of the final
  error, cell minus the algorithm's default cell, per column: mean over seeds with its 95 %
  confidence interval, ``mean ± t(0.975, n - 1) · std / sqrt(n)`` (none for one seed).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy import stats

from worker.cells import mean_std
from worker.evaluation.claims import IM_PB, check_claims
from worker.experiment.study_design import ONE_AT_A_TIME, Cell, base_cell, varied
from worker.numerics.sample_std import sample_std
from worker.settings import algorithms

if TYPE_CHECKING:  # study.py imports this module to dispatch to it
    from worker.experiment.study import StudyRun as Run

CONFIDENCE = 0.95


def columns_of(runs: Sequence[Run]) -> tuple[str, ...]:
    """``global`` and the spaces in the world's order (the runs' curves list them so)."""
    return ("global", *runs[0].curves["spaces"]) if runs else ("global",)


def label(cell: Cell, base: Mapping[str, Any]) -> str:
    """A cell by what it changes: ``default``, or ``procedure_depth=2``."""
    changed = varied(cell, base)
    return ", ".join(f"{p.split('.')[-1]}={v}" for p, v in changed) or "default"


def by_cell(runs: Sequence[Run], base: Mapping[str, Any]) -> dict[tuple[str, Cell], list[Run]]:
    """Runs by (algorithm, cell): algorithms in the installed order, each one's default cell
    first, then its varied cells by path and value."""
    out: dict[tuple[str, Cell], list[Run]] = defaultdict(list)
    for r in runs:
        out[(r.algorithm, r.cell)].append(r)
    known = algorithms()

    def order(key: tuple[str, Cell]) -> tuple[int, int, str]:
        algorithm, cell = key
        rank = known.index(algorithm) if algorithm in known else len(known)
        return rank, len(varied(cell, base)), str(varied(cell, base))

    return {k: out[k] for k in sorted(out, key=order)}


def final_table(
    runs: Sequence[Run], base: Mapping[str, Any], columns: Sequence[str]
) -> list[dict[str, Any]]:
    rows = []
    for (algorithm, cell), members in by_cell(runs, base).items():
        row: dict[str, Any] = {
            "algorithm": algorithm,
            "cell": dict(cell),
            "label": label(cell, base),
            "runs": len(members),
        }
        for c in columns:
            row[c] = mean_std([m.final[c] for m in members])
        rows.append(row)
    return rows


def matching_cell(cell: Cell, candidates: Sequence[Cell], base: Mapping[str, Any]) -> Cell | None:
    """Of one other algorithm's cells, the one agreeing with the IM-PB ``cell`` on every path
    it reads (where IM-PB does not read a path, its default stands for IM-PB's value), else
    that algorithm's default cell; None if it has neither."""
    values = {**base, **dict(cell)}
    for c in candidates:
        if all(values[p] == v for p, v in c):
            return c
    defaults = [c for c in candidates if not varied(c, base)]
    return defaults[0] if defaults else None


def claims_per_cell(runs: Sequence[Run], base: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The five claims for each IM-PB cell against the matching cells (claim 2's readings
    with their p kept whole; the other claims as verdict and detail)."""
    groups = by_cell(runs, base)
    cells: dict[str, list[Cell]] = defaultdict(list)
    for algorithm, cell in groups:
        cells[algorithm].append(cell)
    out = []
    for cell in cells.get(IM_PB, []):
        impb = groups[(IM_PB, cell)]
        curves = {IM_PB: [r.curves for r in impb]}
        compared = {}
        for algorithm, candidates in cells.items():
            if algorithm == IM_PB:
                continue
            found = matching_cell(cell, candidates, base)
            compared[algorithm] = None if found is None else label(found, base)
            if found is not None:
                curves[algorithm] = [r.curves for r in groups[(algorithm, found)]]
        analyses = [r.analysis for r in impb if r.analysis is not None]
        verdicts = check_claims(curves, analyses)
        out.append(
            {
                "cell": dict(cell),
                "label": label(cell, base),
                "runs": len(impb),
                "compared": compared,
                "claims": [
                    {"claim": v["claim"], "holds": v["holds"], "detail": v["detail"]}
                    for v in verdicts
                ],
                "claim1_from": verdicts[0].get("holds_from"),
                "claim2": {
                    "per_space": verdicts[1].get("per_space"),
                    "readings": verdicts[1].get("readings", []),
                },
                "claim5": verdicts[4].get("readings", []),
            }
        )
    return out


def mean_policy_size(analysis: Mapping[str, Any]) -> dict[str, float]:
    """Per space of the run's analysis (its own gamma): the mean size of the chosen policy."""
    out = {}
    for space, h in (analysis.get("spaces") or {}).items():
        counts = np.asarray(h.get("counts", []), dtype=float)
        sizes = np.asarray(h.get("sizes", np.arange(1, len(counts) + 1)), dtype=float)
        if counts.sum() > 0:
            out[space] = float((sizes * counts).sum() / counts.sum())
    return out


def impb_shares(runs: Sequence[Run], base: Mapping[str, Any]) -> list[dict[str, Any]]:
    rows = []
    for (algorithm, cell), members in by_cell(runs, base).items():
        if algorithm != IM_PB:
            continue
        shares = [m.shares for m in members if m.shares is not None]
        sizes = [mean_policy_size(m.analysis) for m in members if m.analysis is not None]
        row: dict[str, Any] = {"cell": dict(cell), "label": label(cell, base), "runs": len(members)}
        if shares:
            row["strategy"] = {
                k: mean_std([s["strategy"][k] for s in shares]) for k in shares[0]["strategy"]
            }
            row["goals"] = {
                k: mean_std([s["goal_space"][k] for s in shares]) for k in shares[0]["goal_space"]
            }
        if sizes:
            row["policy_size"] = {k: mean_std([s[k] for s in sizes if k in s]) for k in sizes[0]}
        rows.append(row)
    return rows


def paired_effect(diffs: np.ndarray) -> dict[str, Any]:
    """Mean of the paired differences with its confidence interval (t, n - 1 dof)."""
    n = len(diffs)
    mean = float(diffs.mean())
    if n < 2:
        return {"mean": mean, "n": n, "std": None, "ci": None}
    std = float(sample_std(diffs))
    half = float(stats.t.ppf(0.5 + CONFIDENCE / 2, n - 1)) * std / np.sqrt(n)
    return {"mean": mean, "n": n, "std": std, "ci": [mean - half, mean + half]}


def effects(
    runs: Sequence[Run], base: Mapping[str, Any], columns: Sequence[str]
) -> list[dict[str, Any]]:
    """Each algorithm's varied cells against its default cell, paired by seed."""
    groups = by_cell(runs, base)
    out = []
    for (algorithm, cell), members in groups.items():
        if not varied(cell, base):
            continue
        default = groups.get((algorithm, base_cell(cell, base)))
        if not default:
            continue
        ref = {r.seed: r for r in default}
        pairs = sorted((m.seed, m) for m in members if m.seed in ref)
        if not pairs:
            continue
        diffs = np.array([[m.final[c] - ref[s].final[c] for c in columns] for s, m in pairs])
        out.append(
            {
                "algorithm": algorithm,
                "cell": dict(cell),
                "label": label(cell, base),
                "seeds": [s for s, _ in pairs],
                **{c: paired_effect(diffs[:, k]) for k, c in enumerate(columns)},
            }
        )
    return out


def report(runs: Sequence[Run], base: Mapping[str, Any]) -> dict[str, Any]:
    columns = columns_of(runs)
    return {
        "design": ONE_AT_A_TIME,
        "factors": list(base),
        "defaults": dict(base),
        "runs": len(runs),
        "columns": list(columns),
        "final": final_table(runs, base, columns),
        "claims": claims_per_cell(runs, base),
        "shares": impb_shares(runs, base),
        "effects": effects(runs, base, columns),
    }
