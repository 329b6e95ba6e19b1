"""The one-at-a-time study's report as Markdown (``study.md``), from the JSON report
``worker.experiment.study_one_at_a_time.report`` makes: its tables, in the report's order."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

ABBREVIATION = {"RandomPolicy": "RP", "SAGG-RIAC": "SR", "Random-PB": "PB", "IM-PB": "IM"}
VERDICT_MARK = {"loses": "L", "indistinguishable": "=", "n/a": "n/a", "beats": "b"}


def _ms(v: Mapping[str, Any], digits: int = 3) -> str:
    if v.get("mean") is None:
        return "–"
    return f"{v['mean']:.{digits}f} ± {(v['std'] or 0.0):.{digits}f}"


def _p(p: float | None) -> str:
    if p is None:
        return "p n/a"
    return "p < 1e-4" if p < 1e-4 else f"p = {p:.2g}"


def section(title: str, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    """A titled Markdown table: every study report's (the factorial one's too)."""
    return [
        "",
        f"## {title}",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        *("| " + " | ".join(str(v) for v in row) + " |" for row in rows),
    ]


def _holds(h: bool | None) -> str:
    return {True: "holds", False: "not", None: "not judged"}[h]


def claim2_reading(reading: Mapping[str, Any], per_space: Mapping[str, Any]) -> str:
    """One reading: holds, or the spaces where it fails with the pairs IM-PB does not win
    there and their p (b beats, L loses, = indistinguishable)."""
    if reading["holds"] is not False:
        return _holds(reading["holds"])
    parts = []
    for space in reading["fails_on"]:
        lost = [c for c in per_space[space]["pairs"] if c["verdict"] != "beats"]
        parts.append(
            f"{space} "
            + ", ".join(
                f"{ABBREVIATION.get(c['b'], c['b'])}:{VERDICT_MARK.get(c['verdict'], '?')} "
                f"{_p(c['p'])}"
                for c in lost
            )
        )
    return "not: " + "; ".join(parts)


def _claim5(readings: Sequence[Mapping[str, Any]]) -> str:
    said = []
    for r in readings:
        if not r.get("available"):
            said.append(f"γ = {r['gamma']:g} n/a")
        else:
            modes = ", ".join(str(m) for m in r["modes"].values())
            said.append(f"γ = {r['gamma']:g} {_holds(r['holds'])} ({modes})")
    return "; ".join(said) or "–"


def _effect(e: Mapping[str, Any]) -> str:
    if e["ci"] is None:
        return f"{e['mean']:+.4f}"
    lo, hi = e["ci"]
    return f"{e['mean']:+.4f} [{lo:+.4f}, {hi:+.4f}]"


def to_markdown(rep: Mapping[str, Any]) -> str:
    columns = rep["columns"]
    defaults = ", ".join(f"{p} = {v}" for p, v in rep["defaults"].items())
    claims_rows = []
    for c in rep["claims"]:
        verdict = {v["claim"]: v["holds"] for v in c["claims"]}
        strict, without = (c["claim2"]["readings"] + [None, None])[:2]
        per_space = c["claim2"]["per_space"] or {}
        claims_rows.append(
            [
                c["label"],
                "; ".join(f"{a} {lbl or 'none'}" for a, lbl in c["compared"].items()),
                c["claim1_from"] if c["claim1_from"] is not None else _holds(verdict[1]),
                claim2_reading(strict, per_space) if strict else "–",
                claim2_reading(without, per_space) if without else "–",
                _holds(verdict[3]),
                _holds(verdict[4]),
                _claim5(c["claim5"]),
            ]
        )
    first = rep["claims"][0]["claim2"]["readings"] if rep["claims"] else []
    names = [f"2 {r['name']}" for r in first] or ["2 strict", "2 without the first space"]
    shares = rep["shares"]
    strategies = list(shares[0].get("strategy", {})) if shares else []
    goal_spaces = list(shares[0].get("goals", {})) if shares else []
    size_spaces = list(shares[0].get("policy_size", {})) if shares else []
    if rep["defaults"]:
        head = [
            f"# One-at-a-time study: {rep['runs']} runs, each setting varied alone from the "
            "default",
            "",
            f"Defaults: {defaults}.",
        ]
    else:
        head = [
            f"# Study without a grid: {rep['runs']} runs, one cell per algorithm",
            "",
            "Settings: the experiment's shared ones (`experiment.json`); each algorithm's one "
            "cell is called its default below.",
        ]
    lines = [
        *head,
        *section(
            "Final errors (mean ± std over seeds; lower is better)",
            ["algorithm", "cell", "runs", *columns],
            [
                [r["algorithm"], r["label"], r["runs"], *(_ms(r[c]) for c in columns)]
                for r in rep["final"]
            ],
        ),
        *section(
            "Claims per IM-PB cell (claim 2 strictly and without the first space; "
            "b beats, L loses, = indistinguishable, Welch's p)",
            ["IM-PB cell", "compared with", "1: from", *names, "3", "4", "5 (most chosen sizes)"],
            claims_rows,
        ),
        *section(
            "IM-PB: share of iterations by executed strategy, of goals per space, and mean "
            "size of the chosen policy per space (at the run's gamma; mean over seeds)",
            ["cell", *strategies, *goal_spaces, *(f"size {s}" for s in size_spaces)],
            [
                [
                    r["label"],
                    *(f"{r['strategy'][k]['mean']:.3f}" for k in strategies),
                    *(f"{r['goals'][k]['mean']:.3f}" for k in goal_spaces),
                    *(_ms(r["policy_size"][k], 2) for k in size_spaces),
                ]
                for r in shares
            ],
        ),
    ]
    if rep["effects"]:
        lines += section(
            "Effects against the default cell (paired by seed: cell minus default; mean "
            "[95 % confidence interval, t with n - 1 dof])",
            ["algorithm", "cell", "seeds", *columns],
            [
                [e["algorithm"], e["label"], len(e["seeds"]), *(_effect(e[c]) for c in columns)]
                for e in rep["effects"]
            ],
        )
    return "\n".join(lines) + "\n"
