"""The paper's experiment on this machine: algorithms x seeds in parallel processes, then a summary.

Each run is independent and deterministic, so runs go to a process pool longest-first (IM-PB and
SAGG-RIAC cost the most) and the summary is computed from the run directories they write.
"""

from __future__ import annotations

import csv
import json
import sys
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from worker.errors import CliError
from worker.evaluation.claims import check_claims, pooled_histogram
from worker.experiment.figures import write_experiment_figures
from worker.experiment.pool_run import run_into
from worker.experiment.results import read_run, run_dir
from worker.numerics.sample_std import sample_std
from worker.settings import RunSettings

COST_ORDER = ("IM-PB", "SAGG-RIAC", "Random-PB", "RandomPolicy")

SeedsOf = Mapping[str, Sequence[int]]
"""The seeds summarized for each algorithm: all of the experiment's, but for a run that is not
in the directory (deleted on the server before ``impb export``, or never finished)."""


def plan(
    base: dict[str, Any], algorithms: Sequence[str], seeds: Sequence[int], analyse: str
) -> list[RunSettings]:
    """The runs of the experiment, most expensive first."""
    order = sorted(algorithms, key=lambda a: COST_ORDER.index(a) if a in COST_ORDER else 99)
    runs = []
    for algorithm in order:
        for seed in seeds:
            data = json.loads(json.dumps(base))
            if analyse == "none" or (analyse == "IM-PB" and algorithm != "IM-PB"):
                data.setdefault("evaluation", {})["analysis_goals"] = 0
            runs.append(RunSettings.model_validate({**data, "algorithm": algorithm, "seed": seed}))
    return runs


def reproduce(
    out: Path,
    *,
    base: dict[str, Any],
    algorithms: Sequence[str],
    seeds: Sequence[int],
    jobs: int,
    analyse: str = "IM-PB",
    stream: Any = None,
    summary_only: bool = False,
) -> dict[str, Any]:
    """Run everything, write ``summary.{json,csv,md}`` and the figures; return the summary.

    With ``summary_only`` the runs already in ``out`` are summarized again and none is run (the
    wall time is then the one recorded by the run that made them).
    """
    stream = stream if stream is not None else sys.stdout
    runs = plan(base, algorithms, seeds, analyse)
    previous = out / "summary.json"
    if summary_only:
        wall = json.loads(previous.read_text()).get("wall_seconds") if previous.exists() else None
    else:
        start = time.perf_counter()
        _run_all(out, runs, jobs, stream)
        wall = time.perf_counter() - start
    seeds_of = present_seeds(out, algorithms, seeds, stream)
    summary = summarize(out, algorithms, seeds_of)
    summary["wall_seconds"] = wall
    summary["runs"] = sum(len(v) for v in seeds_of.values())
    summary["jobs"] = jobs
    summary["claims"] = claims_of(out, algorithms, seeds_of)
    summary["figures"] = write_experiment_figures(out, summary, algorithms, seeds_of)
    write_summary(out, summary)
    previous.write_text(json.dumps(summary, indent=1))
    print(format_table(summary), file=stream)
    print(format_claims(summary["claims"], bold=False), file=stream, end="")
    took = "?" if wall is None else f"{wall:.1f} s"
    print(f"reproduce: done in {took}; summary in {out / 'summary.md'}", file=stream)
    return summary


def _complete(directory: Path) -> bool:
    status = directory / "status.json"
    return (
        (directory / "curves.json").exists()
        and status.exists()
        and bool(json.loads(status.read_text()).get("complete"))
    )


def present_seeds(
    out: Path, algorithms: Sequence[str], seeds: Sequence[int], stream: Any
) -> dict[str, list[int]]:
    """Each algorithm's seeds whose run directory is complete; the others are named on
    ``stream`` and left out. Raises ``CliError`` when an algorithm has no run at all."""
    seeds_of: dict[str, list[int]] = {}
    for algorithm in algorithms:
        seeds_of[algorithm] = [s for s in seeds if _complete(run_dir(out, algorithm, s))]
        missing = [s for s in seeds if s not in seeds_of[algorithm]]
        if not seeds_of[algorithm]:
            raise CliError(
                f"{out / 'runs'}: no complete run of {algorithm} (seeds {list(seeds)} looked for)"
            )
        for s in missing:
            print(
                f"reproduce: {algorithm} seed {s}: no complete run in "
                f"{run_dir(out, algorithm, s)}, summarized without it",
                file=stream,
            )
    return seeds_of


def _run_all(out: Path, runs: list[RunSettings], jobs: int, stream: Any) -> None:
    print(f"reproduce: {len(runs)} runs on {jobs} processes -> {out}", file=stream, flush=True)
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
        futures = {
            pool.submit(run_into, s.model_dump_json(), str(run_dir(out, s.algorithm, s.seed))): s
            for s in runs
        }
        for done, fut in enumerate(as_completed(futures), start=1):
            r = fut.result()
            print(
                f"[{done}/{len(runs)}] {r['algorithm']} seed {r['seed']}: {r['seconds']:.1f} s, "
                f"final global error {r['global']:.4f}",
                file=stream,
                flush=True,
            )


def summarize(out: Path, algorithms: Sequence[str], seeds: SeedsOf) -> dict[str, Any]:
    """Final error per algorithm and space over its seeds (mean, sample std), plus the
    curves."""
    table: dict[str, Any] = {}
    curves: dict[str, Any] = {}
    seconds: dict[str, list[float]] = {}
    for algorithm in algorithms:
        runs = [read_run(run_dir(out, algorithm, s)) for s in seeds[algorithm]]
        names = list(runs[0]["curves"]["spaces"])
        finals = {name: [r["curves"]["spaces"][name][-1] for r in runs] for name in names}
        finals["global"] = [r["curves"]["global"][-1] for r in runs]
        table[algorithm] = {k: _mean_std(v) for k, v in finals.items()}
        iterations = runs[0]["curves"]["iterations"]
        per: dict[str, Any] = {}
        for key in [*names, "global"]:
            rows = np.array(
                [
                    r["curves"]["global"] if key == "global" else r["curves"]["spaces"][key]
                    for r in runs
                ]
            )
            per[key] = {
                "mean": rows.mean(0).tolist(),
                "std": sample_std(rows).tolist(),
            }
        curves[algorithm] = {"iterations": iterations, "series": per}
        seconds[algorithm] = [r["status"]["seconds"] for r in runs]
    analysis = {}
    for algorithm in algorithms:
        counts = [read_run(run_dir(out, algorithm, s))["analysis"] for s in seeds[algorithm]]
        counts = [c for c in counts if c]
        if counts:
            analysis[algorithm] = _sum_histograms(counts)
    return {
        "algorithms": list(algorithms),
        "seeds": sorted({s for a in algorithms for s in seeds[a]}),
        "seeds_of": {a: list(seeds[a]) for a in algorithms},
        "final": table,
        "curves": curves,
        "analysis": analysis,
        "run_seconds": seconds,
    }


def claims_of(out: Path, algorithms: Sequence[str], seeds: SeedsOf) -> list[dict[str, Any]]:
    """The claims' verdicts (docs/model.md, "Reading the claims") on the runs' own curves and
    IM-PB's analyses, both readings of claim 5 among them."""
    curves = {a: [read_run(run_dir(out, a, s))["curves"] for s in seeds[a]] for a in algorithms}
    analyses = []
    if "IM-PB" in algorithms:
        analyses = [read_run(run_dir(out, "IM-PB", s))["analysis"] for s in seeds["IM-PB"]]
    return check_claims(curves, [a for a in analyses if a])


def verdict(holds: bool | None) -> str:
    return {True: "holds", False: "does not hold", None: "not judged"}[holds]


def format_claims(claims: Sequence[dict[str, Any]], *, bold: bool = True) -> str:
    """One line per claim: its verdict, how many comparisons it made, the numbers it rests on."""
    mark = "**" if bold else ""
    return "".join(
        f"{c['claim']}. {c['text']}: {mark}{verdict(c['holds'])}{mark} "
        f"({c['comparisons']} comparisons). {c['detail']}\n"
        for c in claims
    )


def format_sizes(claims: Sequence[dict[str, Any]]) -> str:
    """Claim 5's histograms, per reading and space: each size's share of the pooled goals
    ± the std over runs of the run's own share, the most chosen size and sizes 3-4 together."""
    five = next((c for c in claims if c["claim"] == 5), None)
    if five is None or "readings" not in five:
        return ""
    lines = []
    for r in five["readings"]:
        if not r["available"]:
            lines.append(f"gamma = {r['gamma']:g}: not available ({r['why']}).\n")
            continue
        first = next(iter(r["spaces"].values()))
        sizes = first["sizes"][:6]
        lines.append(f"gamma = {r['gamma']:g} ({first['runs']} runs pooled):\n\n")
        lines.append("| space | most chosen | sizes 3-4 | " + " | ".join(map(str, sizes)) + " |\n")
        lines.append("|---|---|---|" + "---|" * len(sizes) + "\n")
        for name, h in r["spaces"].items():
            cells = [f"{h['share'][k]:.3f} ± {h['share_std'][k]:.3f}" for k in range(len(sizes))]
            lines.append(
                f"| {name} | {h['mode']} | {h['share_3_4']:.3f} | " + " | ".join(cells) + " |\n"
            )
        lines.append("\n")
    return "".join(lines)


def _mean_std(values: list[float]) -> dict[str, float]:
    a = np.asarray(values, dtype=float)
    return {"mean": float(a.mean()), "std": float(sample_std(a))}


def _sum_histograms(analyses: list[dict[str, Any]]) -> dict[str, Any]:
    """Histograms of several runs added up, per space (the paper's figure pools its runs), at
    the runs' own gamma, with each size's share and its spread over runs."""
    return {name: pooled_histogram(analyses, name) for name in analyses[0]["spaces"]}


def format_table(summary: dict[str, Any]) -> str:
    """Markdown table of final errors: mean ± std over seeds."""
    algorithms = summary["algorithms"]
    keys = [*next(iter(summary["final"].values())).keys()]
    keys = ["global", *[k for k in keys if k != "global"]]
    lines = [
        "| algorithm | " + " | ".join(keys) + " |",
        "|---|" + "---|" * len(keys),
    ]
    for a in algorithms:
        cells = [
            f"{summary['final'][a][k]['mean']:.4f} ± {summary['final'][a][k]['std']:.4f}"
            for k in keys
        ]
        lines.append(f"| {a} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _left_out(summary: dict[str, Any]) -> str:
    """A line naming the runs the summary lacks (none: the empty string)."""
    seeds_of = summary.get("seeds_of", {})
    missing = [
        f"{a} seed {s}" for a, mine in seeds_of.items() for s in summary["seeds"] if s not in mine
    ]
    if not missing:
        return ""
    return f"\nNot in the directory, so left out: {', '.join(missing)}.\n"


def write_summary(out: Path, summary: dict[str, Any]) -> None:
    claims = format_claims(summary.get("claims", []))
    sizes = format_sizes(summary.get("claims", []))
    (out / "summary.md").write_text(
        f"Final evaluation error (mean ± sample std over seeds {summary['seeds']}), "
        "raw units, lower is better.\n\n"
        + format_table(summary)
        + "\n"
        + (
            "\nThe paper's claims, checked (second version: Welch's two-sided t-test, p < 0.05, "
            f"no correction for the number of comparisons):\n\n{claims}"
            if claims
            else ""
        )
        + (f"\nIM-PB's policy sizes, share of goals per size:\n\n{sizes}" if sizes else "")
        + _left_out(summary)
    )
    with (out / "summary.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["algorithm", "space", "mean", "std"])
        for a in summary["algorithms"]:
            for k, v in summary["final"][a].items():
                w.writerow([a, k, v["mean"], v["std"]])
