"""The paper's five claims, second version (docs/model.md, "Reading the claims"): data in,
verdicts out.

Pure data: the evaluation curves of each algorithm's runs (the ``curves`` format of
``worker.runner.RunOutput``) and the analyses of IM-PB's runs (its ``analysis`` format); numpy
and scipy only, so that the server can compute the verdicts of every grid cell without loading
any learner code, and ``impb reproduce`` prints the very same ones.

One comparison is Welch's two-sided t-test between two algorithms' runs at one evaluation point
of one space (or global): A **beats** B when A's mean is lower and p < 0.05, **loses** when it
is higher and p < 0.05, and they are **indistinguishable** otherwise; when both samples have
zero variance the means are compared exactly (``p`` is then None). With fewer than two runs on a
side there is no test: the verdict is ``n/a``. Every claim reports its comparisons with their p
and how many it made (no multiple-comparison correction). A run shorter than the schedule counts
at the points it has: each point's samples are the runs that reached it, and "the last
iteration" is the last point that every compared algorithm reached.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from worker.numerics.sample_std import sample_std

ALPHA = 0.05
RANDOM_POLICY, SAGG_RIAC, RANDOM_PB, IM_PB = "RandomPolicy", "SAGG-RIAC", "Random-PB", "IM-PB"
PROCEDURAL = (RANDOM_PB, IM_PB)
PLAIN = (RANDOM_POLICY, SAGG_RIAC)
ALGORITHMS = (RANDOM_POLICY, SAGG_RIAC, RANDOM_PB, IM_PB)
GLOBAL = "global"
FIRST_SPACE = "Omega0"  # claims 3 and 4 set it apart
MOST_VISIBLY = ("Omega1", "Omega2", "Omega5")  # the paper's "most visibly" (claim 3)
SIZE_SPACES = ("Omega0", "Omega1", "Omega2")  # claim 5's histograms
WITHIN = 0.10  # claim 4: every mean within 10 % of the four's mean
PAPER_GAMMA = 1.0  # claim 5's first reading: "the known policy that would reach the closest"

Curves = Mapping[str, Any]  # one run's curves: {"iterations", "spaces": {name: [..]}, "global"}
Analysis = Mapping[str, Any]  # one run's analysis: {"gamma", "goals", "spaces", "readings"?}


# --- one comparison ------------------------------------------------------------------------


def welch(a: Sequence[float], b: Sequence[float]) -> dict[str, Any]:
    """A against B by Welch's two-sided t-test and the decision rule above, JSON-ready."""
    return welch_many([(a, b)])[0]


def welch_many(pairs: Sequence[tuple[Sequence[float], Sequence[float]]]) -> list[dict[str, Any]]:
    """``welch`` of each pair. The tests of samples of the same sizes are one vectorized
    ``ttest_ind`` call (a claim makes hundreds: one call each costs most of the check)."""
    cleaned = [(_finite(a), _finite(b)) for a, b in pairs]
    out = [_verdict_without_test(x, y) for x, y in cleaned]
    groups: dict[tuple[int, int], list[int]] = {}
    for i, r in enumerate(out):
        if r["test"] == "welch":
            groups.setdefault((r["n_a"], r["n_b"]), []).append(i)
    for members in groups.values():
        xs = np.array([cleaned[i][0] for i in members])
        ys = np.array([cleaned[i][1] for i in members])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # nearly equal samples: a caution
            ps = np.atleast_1d(stats.ttest_ind(xs, ys, axis=1, equal_var=False).pvalue)
        for i, p in zip(members, ps, strict=True):
            r = out[i]
            r["p"] = float(p)
            r["verdict"] = _order(r["mean_a"], r["mean_b"]) if p < ALPHA else "indistinguishable"
    return out


def _verdict_without_test(x: np.ndarray, y: np.ndarray) -> dict[str, Any]:
    """The verdict where no test is needed (too few runs, zero variance), else a pending
    ``welch`` entry for ``welch_many`` to fill."""
    out: dict[str, Any] = {
        "mean_a": float(x.mean()) if len(x) else None,
        "mean_b": float(y.mean()) if len(y) else None,
        "n_a": len(x),
        "n_b": len(y),
        "p": None,
        "test": "welch",
        "verdict": None,
    }
    if len(x) < 2 or len(y) < 2:
        return {**out, "verdict": "n/a", "test": "too few runs"}
    if np.ptp(x) == 0 and np.ptp(y) == 0:  # variance 0 exactly (np.var may round to 1e-35)
        return {**out, "verdict": _order(out["mean_a"], out["mean_b"]), "test": "exact"}
    return out


def _order(mean_a: float, mean_b: float) -> str:
    if mean_a < mean_b:
        return "beats"
    return "loses" if mean_a > mean_b else "indistinguishable"


def _finite(values: Sequence[float | None]) -> np.ndarray:
    a = np.array([np.nan if v is None else v for v in values], dtype=float)
    finite: np.ndarray = a[np.isfinite(a)]
    return finite


# --- reading the curves --------------------------------------------------------------------


@dataclass(frozen=True)
class Samples:
    """The runs' values by algorithm, key (a space or ``global``) and point, read once."""

    values: Mapping[str, Mapping[str, Mapping[int, list[float]]]]
    points: Mapping[str, frozenset[int]]  # the points some run of an algorithm reached
    spaces: tuple[str, ...]

    def at(self, algorithm: str, key: str, point: int) -> list[float]:
        """The errors at ``point`` of the runs that reached it."""
        return self.values.get(algorithm, {}).get(key, {}).get(point, [])

    def later_points(self, algorithms: Sequence[str]) -> list[int]:
        """Every point after 0 that some run of ``algorithms`` reached."""
        return sorted({t for a in algorithms for t in self.points.get(a, ()) if t > 0})

    def last_common_point(self, algorithms: Sequence[str]) -> int:
        """The last point every one of ``algorithms`` reached (with one run at least)."""
        common = frozenset.intersection(*(self.points.get(a, frozenset()) for a in algorithms))
        return max(common, default=-1)


def samples(curves: Mapping[str, Sequence[Curves]]) -> Samples:
    values: dict[str, dict[str, dict[int, list[float]]]] = {}
    points: dict[str, frozenset[int]] = {}
    for algorithm, runs in curves.items():
        per = values.setdefault(algorithm, {})
        for c in runs:
            its = [int(t) for t in c.get("iterations", [])]
            series = {GLOBAL: c.get(GLOBAL, []), **c.get("spaces", {})}
            for key, ys in series.items():
                at = per.setdefault(key, {})
                for t, y in zip(its, ys, strict=False):
                    if y is not None:
                        at.setdefault(t, []).append(float(y))
        points[algorithm] = frozenset(int(t) for c in runs for t in c.get("iterations", []))
    spaces = sorted({n for runs in curves.values() for c in runs for n in c.get("spaces", {})})
    return Samples(values, points, tuple(spaces))


def compare_at(data: Samples, a: str, b: str, key: str, point: int) -> dict[str, Any]:
    """``a`` against ``b`` on ``key`` at ``point``, named."""
    return compare_over(data, a, b, key, [point])[0]


def compare_over(
    data: Samples, a: str, b: str, key: str, points: Sequence[int]
) -> list[dict[str, Any]]:
    """``compare_at`` at each of ``points``, the tests in one go."""
    got = welch_many([(data.at(a, key, t), data.at(b, key, t)) for t in points])
    return [
        {"a": a, "b": b, "key": key, "iteration": t, **g} for t, g in zip(points, got, strict=True)
    ]


def first_from(points: Sequence[int], ok: Sequence[bool]) -> int | None:
    """The first point from which ``ok`` holds at it and at every later point; None if it
    does not hold at the last."""
    start = None
    for t, good in zip(points, ok, strict=True):
        if not good:
            start = None
        elif start is None:
            start = t
    return start


def _has(curves: Mapping[str, Sequence[Curves]], algorithms: Sequence[str]) -> bool:
    return all(curves.get(a) for a in algorithms)


def _missing(number: int, text: str, algorithms: Sequence[str]) -> dict[str, Any]:
    return {
        "claim": number,
        "text": text,
        "holds": None,
        "comparisons": 0,
        "detail": "not available: needs runs of " + ", ".join(algorithms),
    }


def _p(c: Mapping[str, Any]) -> str:
    if c["test"] == "exact":
        return "exact, zero variance"
    return "p n/a" if c["p"] is None else f"p={c['p']:.3g}"


def _said(c: Mapping[str, Any]) -> str:
    return f"{c['a']} {c['verdict']} {c['b']} ({_p(c)})"


# --- claim 1 -------------------------------------------------------------------------------

CLAIM1 = (
    "Random-PB and IM-PB have lower global error than RandomPolicy and SAGG-RIAC, from the "
    "beginning to the end"
)


def claim1(curves: Mapping[str, Sequence[Curves]]) -> dict[str, Any]:
    """The 4 pairs on the global error at every point after 0."""
    if not _has(curves, ALGORITHMS):
        return _missing(1, CLAIM1, ALGORITHMS)
    data = samples(curves)
    points = data.later_points(ALGORITHMS)
    by_pair = [compare_over(data, p, q, GLOBAL, points) for p in PROCEDURAL for q in PLAIN]
    rows = []
    for k, t in enumerate(points):
        pairs = [over[k] for over in by_pair]
        rows.append(
            {"iteration": t, "holds": all(c["verdict"] == "beats" for c in pairs), "pairs": pairs}
        )
    since = first_from(points, [bool(r["holds"]) for r in rows])
    fails = [r["iteration"] for r in rows if not r["holds"]]
    holds = bool(points) and since == points[0]
    detail = (
        f"holds from iteration {since} on" if since is not None else "never holds to the end"
    ) + (f"; fails at {fails}" if fails else "; holds at every point after 0")
    return {
        "claim": 1,
        "text": CLAIM1,
        "holds": holds,
        "comparisons": 4 * len(points),
        "holds_from": since,
        "fails_at": fails,
        "points": rows,
        "detail": detail,
    }


# --- claim 2 -------------------------------------------------------------------------------

CLAIM2 = "IM-PB has the lowest error on every space"


def claim2(curves: Mapping[str, Sequence[Curves]]) -> dict[str, Any]:
    """IM-PB against each other at the last point, per space and global, and over the curves;
    read strictly (every space: the verdict) and without the world's first space."""
    if not _has(curves, ALGORITHMS):
        return _missing(2, CLAIM2, ALGORITHMS)
    data = samples(curves)
    others = [a for a in ALGORITHMS if a != IM_PB]
    last = data.last_common_point(ALGORITHMS)
    keys = [*data.spaces, GLOBAL]
    per_key = {}
    for key in keys:
        pairs = [compare_at(data, IM_PB, o, key, last) for o in others]
        per_key[key] = {
            "counts": all(c["verdict"] == "beats" for c in pairs),
            "pairs": pairs,
            "never_beaten_from": never_beaten_from(data, key, others),
        }
    counted = [k for k in data.spaces if per_key[k]["counts"]]
    first = first_space(curves)
    readings = [
        claim2_reading("strict", list(data.spaces), per_key),
        claim2_reading(
            f"without {first or 'the first space'}",
            [s for s in data.spaces if s != first],
            per_key,
        ),
    ]
    return {
        "claim": 2,
        "text": CLAIM2,
        "holds": readings[0]["holds"] is True,
        # The curves' comparisons include the last iteration's.
        "comparisons": len(others) * len(keys) * len(data.later_points(ALGORITHMS)),
        "iteration": last,
        "spaces_counted": counted,
        "per_space": per_key,
        "readings": readings,
        "detail": _claim2_detail(last, counted, per_key, readings),
    }


def first_space(curves: Mapping[str, Sequence[Curves]]) -> str | None:
    """The world's first space (the arm's own, Omega0 for the arm), which the paper's figure
    shows with "all evaluations superposed": the first one the runs' curves list (the runner
    writes them in the world's order)."""
    for runs in curves.values():
        for c in runs:
            for name in c.get("spaces", {}):
                return str(name)
    return None


def claim2_reading(name: str, spaces: Sequence[str], per_key: Mapping[str, Any]) -> dict[str, Any]:
    """Claim 2 on ``spaces``: holds when IM-PB beats all three on each of them (None when there
    is none to judge, as for a world of one space without it); the global verdict is given
    beside, not counted, as in the strict reading. ``p``: each pair's p per space and global
    (None for an exact or absent test)."""
    keys = [*spaces, GLOBAL]
    failing = [s for s in spaces if not per_key[s]["counts"]]
    return {
        "name": name,
        "spaces": list(spaces),
        "holds": (not failing) if spaces else None,
        "fails_on": failing,
        "globally": bool(per_key[GLOBAL]["counts"]),
        "p": {k: {c["b"]: c["p"] for c in per_key[k]["pairs"]} for k in keys},
    }


def _claim2_detail(
    last: int, counted: list[str], per_key: Mapping[str, Any], readings: Sequence[Mapping[str, Any]]
) -> str:
    glob = " and globally" if per_key[GLOBAL]["counts"] else ", not globally"
    pairs = "; ".join(
        f"{k}: " + ", ".join(_said(c) for c in row["pairs"]) for k, row in per_key.items()
    )
    said = "; ".join(_said_claim2_reading(r) for r in readings)
    return (
        f"at iteration {last}, IM-PB beats all three on {counted or 'no space'}{glob}; "
        f"{said}; {pairs}"
    )


def _said_claim2_reading(r: Mapping[str, Any]) -> str:
    if r["holds"] is None:
        return f"{r['name']}: not judged (no space)"
    if r["holds"]:
        return f"{r['name']}: holds"
    return f"{r['name']}: does not hold (fails on {', '.join(r['fails_on'])})"


def never_beaten_from(data: Samples, key: str, others: Sequence[str]) -> int | None:
    """The first point (after 0) from which no other algorithm beats IM-PB on ``key``."""
    points = data.later_points(ALGORITHMS)
    by_other = [compare_over(data, IM_PB, o, key, points) for o in others]
    ok = [all(over[k]["verdict"] != "loses" for over in by_other) for k in range(len(points))]
    return first_from(points, ok)


# --- claim 3 -------------------------------------------------------------------------------

CLAIM3 = (
    "the learners without procedures learn less on every space but Omega0, most visibly on "
    "Omega1, Omega2 and Omega5"
)


def claim3(curves: Mapping[str, Sequence[Curves]]) -> dict[str, Any]:
    """Per space at the last point: the worse procedural learner against the better plain one."""
    if not _has(curves, ALGORITHMS):
        return _missing(3, CLAIM3, ALGORITHMS)
    data = samples(curves)
    last = data.last_common_point(ALGORITHMS)
    rows = {}
    for space in data.spaces:
        means = {a: _mean(data.at(a, space, last)) for a in ALGORITHMS}
        plain = min(PLAIN, key=lambda a: means[a])
        proc = max(PROCEDURAL, key=lambda a: means[a])
        c = compare_at(data, proc, plain, space, last)
        ratio = means[plain] / means[proc] if means[proc] > 0 else None
        rows[space] = {"better_plain": plain, "worse_procedural": proc, "ratio": ratio, **c}
    judged = [s for s in rows if s != FIRST_SPACE]
    ranked = sorted(
        (s for s in judged if rows[s]["ratio"] is not None), key=lambda s: -rows[s]["ratio"]
    )
    top = ranked[:3]
    holds = bool(judged) and all(rows[s]["verdict"] == "beats" for s in judged)
    detail = (
        f"at iteration {last}; "
        + "; ".join(
            f"{s}: worse procedural {r['worse_procedural']} {r['verdict']} better plain "
            f"{r['better_plain']} ({_p(r)}), ratio {_ratio(r['ratio'])}"
            for s, r in rows.items()
        )
        + f"; largest ratios (most visibly): {top}"
    )
    return {
        "claim": 3,
        "text": CLAIM3,
        "holds": holds,
        "comparisons": len(rows),
        "iteration": last,
        "per_space": rows,
        "most_visibly": top,
        "most_visibly_as_paper": sorted(top) == sorted(MOST_VISIBLY),
        "detail": detail,
    }


def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values)) if len(values) else float("nan")


def _ratio(r: float | None) -> str:
    return "n/a" if r is None else f"x{r:.2f}"


# --- claim 4 -------------------------------------------------------------------------------

CLAIM4 = "on Omega0 the four are about the same"


def claim4(curves: Mapping[str, Sequence[Curves]]) -> dict[str, Any]:
    """On Omega0 at the last point: the 6 pairs, and every mean within 10 % of the four's."""
    if not _has(curves, ALGORITHMS):
        return _missing(4, CLAIM4, ALGORITHMS)
    data = samples(curves)
    last = data.last_common_point(ALGORITHMS)
    pairs = [
        compare_at(data, a, b, FIRST_SPACE, last)
        for i, a in enumerate(ALGORITHMS)
        for b in ALGORITHMS[i + 1 :]
    ]
    means = {a: _mean(data.at(a, FIRST_SPACE, last)) for a in ALGORITHMS}
    centre = float(np.mean(list(means.values())))
    spread = max(abs(m - centre) for m in means.values()) / centre if centre > 0 else None
    indistinct = all(c["verdict"] == "indistinguishable" for c in pairs)
    within = spread is not None and spread <= WITHIN
    reading = {
        (True, True): "both",
        (True, False): "pairwise indistinguishable",
        (False, True): "within 10 %",
        (False, False): "neither",
    }[(indistinct, within)]
    return {
        "claim": 4,
        "text": CLAIM4,
        "holds": indistinct or within,
        "comparisons": len(pairs),
        "iteration": last,
        "pairwise_indistinguishable": indistinct,
        "within_10_percent": within,
        "largest_deviation": spread,
        "reading": reading,
        "means": means,
        "pairs": pairs,
        "detail": f"at iteration {last}: {reading}; largest deviation from the mean "
        + ("n/a" if spread is None else f"{spread:.1%}")
        + "; "
        + ", ".join(_said(c) for c in pairs),
    }


# --- claim 5 -------------------------------------------------------------------------------

CLAIM5 = (
    "IM-PB chooses policies of size 1 mostly for Omega0 and longer ones (3 and 4) for Omega1 and "
    "Omega2, without growing from Omega1 to Omega2"
)


def reading_of(analysis: Analysis, gamma: float) -> Mapping[str, Any] | None:
    """The reading of one run's analysis at ``gamma``, from either stored format (the run's own
    ``gamma`` at the top, further ones under ``readings``); None if the run has none."""
    if not isinstance(analysis, Mapping) or not _well_formed(analysis):
        return None
    further = analysis.get("readings")
    for r in [analysis, *(further if isinstance(further, list) else [])]:
        if _well_formed(r) and float(r["gamma"]) == float(gamma):
            found: Mapping[str, Any] = r
            return found
    return None


def _well_formed(r: Any) -> bool:
    """A reading as ``worker.evaluation.analysis.analyse`` writes it (stored data is checked,
    not trusted: a malformed one counts as absent)."""
    if not isinstance(r, Mapping) or not isinstance(r.get("gamma"), int | float):
        return False
    spaces = r.get("spaces")
    return isinstance(spaces, Mapping) and all(
        isinstance(h, Mapping)
        and isinstance(h.get("counts"), list)
        and all(isinstance(c, int) and not isinstance(c, bool) and c >= 0 for c in h["counts"])
        for h in spaces.values()
    )


def pooled_histogram(readings: Sequence[Mapping[str, Any]], space: str) -> dict[str, Any]:
    """Counts summed over runs, each size's share of the pool, and the std over runs of each
    run's own share (ddof=1; 0 for one run)."""
    counts = [list(r["spaces"][space]["counts"]) for r in readings if space in r.get("spaces", {})]
    width = max((len(c) for c in counts), default=0)
    table = np.zeros((len(counts), width))
    for i, c in enumerate(counts):
        table[i, : len(c)] = c
    total = table.sum()
    shares = table / np.maximum(table.sum(1, keepdims=True), 1)
    spread = sample_std(shares)
    return {
        "sizes": list(range(1, width + 1)),
        "counts": [int(v) for v in table.sum(0)],
        "share": [float(v / total) if total else 0.0 for v in table.sum(0)],
        "share_std": [float(v) for v in spread],
        "runs": len(counts),
    }


def size_reading(analyses: Sequence[Analysis], gamma: float) -> dict[str, Any]:
    """One reading of claim 5: per space the pooled histogram, its most chosen size, and for
    Omega1 and Omega2 the share of sizes 3 and 4 together."""
    readings = [r for a in analyses if (r := reading_of(a, gamma)) is not None]
    if not readings or len(readings) < len(analyses):
        missing = len(analyses) - len(readings)
        return {
            "gamma": gamma,
            "available": False,
            "why": f"{missing} of {len(analyses)} runs have no analysis at gamma={gamma:g}",
        }
    spaces = {}
    for name in SIZE_SPACES:
        h = pooled_histogram(readings, name)
        counts = np.asarray(h["counts"])
        h["mode"] = int(counts.argmax()) + 1 if counts.sum() else None  # ties: the shorter
        h["share_3_4"] = float(sum(h["share"][2:4]))
        spaces[name] = h
    modes = {n: spaces[n]["mode"] for n in SIZE_SPACES}
    holds = None not in modes.values() and (
        modes["Omega0"] == 1
        and modes["Omega1"] in (3, 4)
        and modes["Omega2"] in (3, 4)
        and modes["Omega2"] <= modes["Omega1"]
    )
    return {
        "gamma": gamma,
        "available": True,
        "holds": bool(holds),
        "modes": modes,
        "spaces": spaces,
    }


def claim5(analyses: Sequence[Analysis], run_gamma: float | None = None) -> dict[str, Any]:
    """Both readings: gamma = 1 (the paper's words) and the run's gamma (the metric, by default
    the gamma the runs' own analysis was made at)."""
    analyses = [a for a in analyses if isinstance(a, Mapping) and _well_formed(a)]
    if not analyses:
        return {**_missing(5, CLAIM5, [IM_PB]), "detail": "not available: no analysis of IM-PB"}
    if run_gamma is None:
        run_gamma = float(analyses[0]["gamma"])
    gammas = [PAPER_GAMMA] + ([run_gamma] if run_gamma != PAPER_GAMMA else [])
    readings = [size_reading(analyses, g) for g in gammas]
    known = [r["holds"] for r in readings if r["available"]]
    # Fails if a reading fails; holds only when every reading is there and holds.
    holds = False if False in known else (True if len(known) == len(readings) else None)
    return {
        "claim": 5,
        "text": CLAIM5,
        "holds": holds,
        "comparisons": 0,
        "readings": readings,
        "detail": "; ".join(_said_reading(r) for r in readings),
    }


def _said_reading(r: Mapping[str, Any]) -> str:
    if not r["available"]:
        return f"gamma={r['gamma']:g}: not available ({r['why']})"
    s = r["spaces"]
    return (
        f"gamma={r['gamma']:g}: {'holds' if r['holds'] else 'does not hold'}, most chosen size "
        + ", ".join(f"{n} {s[n]['mode'] or 'none (no entry)'}" for n in SIZE_SPACES)
        + f"; sizes 3-4: Omega1 {s['Omega1']['share_3_4']:.0%}, "
        f"Omega2 {s['Omega2']['share_3_4']:.0%}"
    )


# --- all of them ---------------------------------------------------------------------------


def check_claims(
    curves: Mapping[str, Sequence[Curves]],
    analyses: Sequence[Analysis] = (),
    *,
    run_gamma: float | None = None,
) -> list[dict[str, Any]]:
    """The five claims' verdicts. ``curves``: algorithm -> its runs' curves; ``analyses``:
    IM-PB's runs' analyses; ``run_gamma``: the runs' ``learner.gamma`` (by default the gamma of
    their stored analysis)."""
    out = [claim1(curves), claim2(curves), claim3(curves), claim4(curves)]
    verdicts: list[dict[str, Any]] = json_safe([*out, claim5(analyses, run_gamma)])
    return verdicts


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float (a mean over no run) as None: strict JSON."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value
