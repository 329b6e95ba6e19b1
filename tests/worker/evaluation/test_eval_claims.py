"""The claims check, second version (docs/model.md, "Reading the claims"), on hand-made curves
and histograms: cases that beat, tie and lose, zero variance, too few runs and short runs."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import stats

from worker.evaluation import claims as C  # noqa: N812

ALGS = ["RandomPolicy", "SAGG-RIAC", "Random-PB", "IM-PB"]
SPACES = [f"Omega{i}" for i in range(6)]
ITS = [0, 10, 100, 1000]
JITTER = np.array([-0.02, -0.01, 0.0, 0.01, 0.02])  # five seeds around a mean (relative)


def run(glob: list[float], finals: list[float] | None = None, its: list[int] = ITS) -> dict:
    """One run's curves: the global series as given; each space flat at 5 until its final."""
    finals = finals or [g for g in [glob[-1]] * 6]
    spaces = {s: [5.0] * (len(its) - 1) + [f] for s, f in zip(SPACES, finals, strict=True)}
    return {"iterations": list(its), "spaces": spaces, "global": list(glob)}


def seeds(glob: list[float], finals: list[float], jitter: np.ndarray = JITTER) -> list[dict]:
    """Five runs whose values spread by ``jitter`` around the given ones (point 0 stays 5)."""
    out = []
    for j in jitter:
        g = [glob[0], *(v * (1 + j) for v in glob[1:])]
        out.append(run(g, [f * (1 + j) for f in finals]))
    return out


PAPER = {
    "RandomPolicy": ([5, 2.0, 1.0, 0.20], [0.07, 0.15, 0.55, 0.09, 0.08, 0.030]),
    "SAGG-RIAC": ([5, 2.1, 1.1, 0.21], [0.07, 0.15, 0.56, 0.09, 0.09, 0.040]),
    "Random-PB": ([5, 1.6, 0.8, 0.15], [0.07, 0.11, 0.45, 0.08, 0.075, 0.015]),
    "IM-PB": ([5, 1.3, 0.6, 0.12], [0.0705, 0.08, 0.36, 0.07, 0.065, 0.010]),
}


def curves(table: dict[str, tuple[list[float], list[float]]] = PAPER) -> dict[str, list[dict]]:
    return {a: seeds(*table[a]) for a in ALGS}


# --- Welch's test and the decision rule --------------------------------------------------------


@pytest.mark.parametrize(
    ("a", "b"),
    [
        ([1.0, 1.1, 0.9, 1.05], [2.0, 2.2, 1.7, 2.1, 1.9]),
        ([0.30, 0.31, 0.29], [0.30, 0.33, 0.28, 0.35]),
        ([5.0, 5.0, 5.0], [4.0, 4.5, 5.5]),
    ],
)
def test_welch_p_is_scipys(a: list[float], b: list[float]) -> None:
    want = stats.ttest_ind(a, b, equal_var=False).pvalue
    assert C.welch(a, b)["p"] == pytest.approx(want, rel=1e-12)


def test_welch_p_matches_the_formula_by_hand() -> None:
    a, b = np.array([1.0, 1.2, 0.9, 1.1]), np.array([1.5, 1.9, 1.4, 1.6, 2.0])
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    t = (a.mean() - b.mean()) / np.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    assert C.welch(a, b)["p"] == pytest.approx(2 * stats.t.sf(abs(t), df), rel=1e-9)


def test_beats_loses_and_indistinguishable() -> None:
    low, high = [1.0, 1.1, 0.9], [2.0, 2.1, 1.9]
    assert C.welch(low, high)["verdict"] == "beats"
    assert C.welch(high, low)["verdict"] == "loses"
    close = C.welch([1.0, 1.5, 0.5], [1.1, 1.6, 0.6])
    assert close["verdict"] == "indistinguishable" and close["p"] >= 0.05


def test_a_lower_mean_alone_does_not_beat() -> None:
    got = C.welch([0.9, 1.4, 0.4], [1.0, 1.5, 0.5])
    assert got["mean_a"] < got["mean_b"] and got["verdict"] == "indistinguishable"


def test_zero_variance_compares_means_exactly() -> None:
    beats = C.welch([5.0, 5.0], [6.0, 6.0, 6.0])
    assert (beats["verdict"], beats["test"], beats["p"]) == ("beats", "exact", None)
    assert C.welch([6.0] * 3, [5.0] * 3)["verdict"] == "loses"
    assert C.welch([5.0] * 3, [5.0] * 4)["verdict"] == "indistinguishable"


def test_one_run_a_side_is_no_test() -> None:
    got = C.welch([1.0], [2.0, 2.1])
    assert got["verdict"] == "n/a" and got["p"] is None and got["n_a"] == 1


@given(
    st.lists(st.floats(0.01, 10), min_size=2, max_size=8),
    st.lists(st.floats(0.01, 10), min_size=2, max_size=8),
)
def test_swapping_the_sides_swaps_the_verdict(a: list[float], b: list[float]) -> None:
    ab, ba = C.welch(a, b), C.welch(b, a)
    flip = {"beats": "loses", "loses": "beats", "indistinguishable": "indistinguishable"}
    assert ba["verdict"] == flip[ab["verdict"]]
    assert ab["p"] == ba["p"] or (ab["p"] is not None and ab["p"] == pytest.approx(ba["p"]))


def test_first_from() -> None:
    assert C.first_from([10, 20, 30, 40], [False, True, True, True]) == 20
    assert C.first_from([10, 20, 30, 40], [True, False, True, True]) == 30
    assert C.first_from([10, 20, 30], [True, True, False]) is None
    assert C.first_from([], []) is None


# --- claims 1 to 4 -----------------------------------------------------------------------------


def test_the_papers_picture_holds_claim_by_claim() -> None:
    one, two, three, four, five = C.check_claims(curves())
    assert one["holds"] and one["holds_from"] == 10 and one["fails_at"] == []
    assert one["comparisons"] == 4 * 3  # 4 pairs at the 3 points after 0
    assert {(c["a"], c["b"]) for c in one["points"][0]["pairs"]} == {
        ("Random-PB", "RandomPolicy"),
        ("Random-PB", "SAGG-RIAC"),
        ("IM-PB", "RandomPolicy"),
        ("IM-PB", "SAGG-RIAC"),
    }
    assert all(c["p"] < 0.05 for r in one["points"] for c in r["pairs"])
    # IM-PB's 0.0705 on Omega0 is not told apart from the others' 0.07: not every space counts.
    assert not two["holds"] and two["spaces_counted"] == SPACES[1:]
    assert two["iteration"] == 1000 and two["per_space"]["global"]["counts"]
    verdicts = {c["b"]: c["verdict"] for c in two["per_space"]["Omega0"]["pairs"]}
    assert verdicts == dict.fromkeys(["RandomPolicy", "SAGG-RIAC", "Random-PB"], "loses") or set(
        verdicts.values()
    ) <= {"loses", "indistinguishable"}
    assert two["per_space"]["Omega1"]["never_beaten_from"] == 10
    assert two["comparisons"] == 3 * 7 * 3
    assert three["holds"] and three["comparisons"] == 6
    assert three["per_space"]["Omega1"]["better_plain"] == "RandomPolicy"
    assert three["per_space"]["Omega1"]["worse_procedural"] == "Random-PB"
    assert three["per_space"]["Omega1"]["ratio"] == pytest.approx(0.15 / 0.11)
    ratios = {s: r["ratio"] for s, r in three["per_space"].items() if s != "Omega0"}
    assert three["most_visibly"] == sorted(ratios, key=lambda s: -ratios[s])[:3]
    assert four["holds"] and four["comparisons"] == 6 and four["within_10_percent"]
    assert five["holds"] is None and "not available" in five["detail"]


def test_claim1_says_from_where_it_holds_and_where_it_fails() -> None:
    table = dict(PAPER)
    table["SAGG-RIAC"] = ([5, 1.3, 1.1, 0.21], PAPER["SAGG-RIAC"][1])  # IM-PB's 1.3 at 10
    one = C.claim1(curves(table))
    assert not one["holds"] and one["holds_from"] == 100 and one["fails_at"] == [10]
    failing = {(c["a"], c["b"]): c["verdict"] for c in one["points"][0]["pairs"]}
    assert failing[("Random-PB", "SAGG-RIAC")] == "loses"
    assert failing[("IM-PB", "SAGG-RIAC")] == "indistinguishable"


def test_claim1_never_when_it_fails_at_the_end() -> None:
    table = dict(PAPER)
    table["RandomPolicy"] = ([5, 2.0, 1.0, 0.12], PAPER["RandomPolicy"][1])
    one = C.claim1(curves(table))
    assert one["holds_from"] is None and 1000 in one["fails_at"]
    assert "never" in one["detail"]


def test_claim2_holds_when_impb_beats_all_three_everywhere() -> None:
    table = dict(PAPER)
    table["IM-PB"] = (PAPER["IM-PB"][0], [0.05, 0.08, 0.36, 0.06, 0.06, 0.010])
    two = C.claim2(curves(table))
    assert two["holds"] and two["spaces_counted"] == SPACES


def test_claim2_loses_and_never_beaten_from() -> None:
    table = dict(PAPER)
    table["Random-PB"] = (PAPER["Random-PB"][0], [0.07, 0.05, 0.45, 0.08, 0.075, 0.015])
    two = C.claim2(curves(table))
    pairs = {c["b"]: c["verdict"] for c in two["per_space"]["Omega1"]["pairs"]}
    assert pairs["Random-PB"] == "loses" and pairs["RandomPolicy"] == "beats"
    assert two["per_space"]["Omega1"]["never_beaten_from"] is None
    assert "IM-PB loses Random-PB" in two["detail"]


def test_claim2_fails_strictly_on_omega0_alone_and_holds_without_it() -> None:
    table = dict(PAPER)
    table["IM-PB"] = (PAPER["IM-PB"][0], [0.09, 0.08, 0.36, 0.07, 0.065, 0.010])
    two = C.claim2(curves(table))
    strict, without = two["readings"]
    assert not two["holds"] and strict["holds"] is False and strict["fails_on"] == ["Omega0"]
    assert strict["spaces"] == SPACES and strict["holds"] == two["holds"]
    assert (without["name"], without["spaces"]) == ("without Omega0", SPACES[1:])
    assert without["holds"] is True and without["fails_on"] == []
    assert without["globally"] is True
    # Each reading carries each pair's p, the very ones of the per-space verdicts.
    for reading in (strict, without):
        assert set(reading["p"]) == {*reading["spaces"], "global"}
        for key, ps in reading["p"].items():
            assert ps == {c["b"]: c["p"] for c in two["per_space"][key]["pairs"]}
    assert two["per_space"]["Omega0"]["pairs"][0]["verdict"] == "loses"
    assert without["p"]["Omega1"]["Random-PB"] < 0.05
    assert "strict: does not hold (fails on Omega0); without Omega0: holds" in two["detail"]


def test_claim2_fails_both_readings_when_it_fails_beyond_omega0() -> None:
    table = dict(PAPER)
    table["IM-PB"] = (PAPER["IM-PB"][0], [0.09, 0.08, 0.36, 0.07, 0.065, 0.010])
    table["Random-PB"] = (PAPER["Random-PB"][0], [0.07, 0.11, 0.30, 0.08, 0.075, 0.015])
    strict, without = C.claim2(curves(table))["readings"]
    assert strict["fails_on"] == ["Omega0", "Omega2"]
    assert without["holds"] is False and without["fails_on"] == ["Omega2"]
    assert without["p"]["Omega2"]["Random-PB"] < 0.05


def test_claim2_leaves_out_the_first_space_the_curves_list_not_a_name() -> None:
    order = ["tip", "pen"]  # the world's order, not the alphabet's
    made = {
        a: [
            {
                "iterations": [0, 10],
                "spaces": {
                    "tip": [5.0, 1.0 * (1 + j)],
                    "pen": [5.0, (0.5 if a == C.IM_PB else 1.0) * (1 + j)],
                },
                "global": [5.0, 1.0 * (1 + j)],
            }
            for j in JITTER
        ]
        for a in ALGS
    }
    strict, without = C.claim2(made)["readings"]
    assert C.first_space(made) == order[0]
    assert strict["fails_on"] == ["tip"]
    assert (without["name"], without["spaces"], without["holds"]) == ("without tip", ["pen"], True)


def test_claim2_in_a_world_of_one_space_does_not_judge_the_reading_without_it() -> None:
    made = {
        a: [
            {
                "iterations": [0, 10],
                "spaces": {"only": [5.0, (0.5 if a == C.IM_PB else 1.0) * (1 + j)]},
                "global": [5.0, (0.5 if a == C.IM_PB else 1.0) * (1 + j)],
            }
            for j in JITTER
        ]
        for a in ALGS
    }
    two = C.claim2(made)
    strict, without = two["readings"]
    assert two["holds"] and strict["holds"] is True
    assert without["spaces"] == [] and without["holds"] is None and without["globally"] is True
    assert set(without["p"]) == {"global"}
    assert "without only: not judged (no space)" in two["detail"]


def test_claim3_fails_where_a_plain_learner_keeps_up() -> None:
    table = dict(PAPER)
    table["SAGG-RIAC"] = (PAPER["SAGG-RIAC"][0], [0.07, 0.15, 0.56, 0.07, 0.09, 0.040])
    three = C.claim3(curves(table))
    assert not three["holds"]
    omega3 = three["per_space"]["Omega3"]
    assert omega3["better_plain"] == "SAGG-RIAC" and omega3["worse_procedural"] == "Random-PB"
    assert omega3["verdict"] == "loses"  # Random-PB's 0.08 against SAGG-RIAC's 0.07
    assert omega3["ratio"] == pytest.approx(0.07 / 0.08)


def test_claim4_readings() -> None:
    far = dict(PAPER)
    far["RandomPolicy"] = (PAPER["RandomPolicy"][0], [0.05, *PAPER["RandomPolicy"][1][1:]])
    four = C.claim4(curves(far))
    assert not four["holds"] and four["reading"] == "neither"
    # Wide spread over seeds: the pairs are indistinguishable though the means differ by 30 %.
    wide = np.array([-0.5, -0.25, 0.0, 0.25, 0.5])
    noisy = {a: seeds(*far[a], jitter=wide) for a in ALGS}
    four = C.claim4(noisy)
    assert four["holds"] and four["reading"] == "pairwise indistinguishable"


def test_zero_variance_curves_compare_exactly() -> None:
    flat = {a: seeds(*PAPER[a], jitter=np.zeros(3)) for a in ALGS}
    one = C.claim1(flat)
    assert one["holds"]
    assert {c["test"] for r in one["points"] for c in r["pairs"]} == {"exact"}
    four = C.claim4(flat)
    # Equal means are indistinguishable; 0.0705 against 0.07 is an exact difference.
    verdicts = {(c["a"], c["b"]): c["verdict"] for c in four["pairs"]}
    assert verdicts[("RandomPolicy", "SAGG-RIAC")] == "indistinguishable"
    assert verdicts[("RandomPolicy", "IM-PB")] == "beats"
    assert four["reading"] == "within 10 %"


def test_short_runs_are_judged_on_the_points_they_have() -> None:
    data = curves()
    # Two of IM-PB's five runs stopped after iteration 100.
    for c in data["IM-PB"][:2]:
        c["iterations"] = c["iterations"][:3]
        c["global"] = c["global"][:3]
        c["spaces"] = {k: v[:3] for k, v in c["spaces"].items()}
    one = C.claim1(data)
    last = one["points"][-1]
    assert last["iteration"] == 1000
    assert {c["n_a"] for c in last["pairs"] if c["a"] == "IM-PB"} == {3}
    assert {c["n_a"] for c in one["points"][0]["pairs"] if c["a"] == "IM-PB"} == {5}
    # Every run of the experiment stopped at 100: the last iteration is 100.
    short = {a: [dict(c, iterations=ITS[:3]) for c in runs] for a, runs in data.items()}
    assert C.claim2(short)["iteration"] == 100


def test_missing_algorithms_are_not_judged() -> None:
    got = C.check_claims({a: seeds(*PAPER[a]) for a in ALGS[1:]})
    assert [c["holds"] for c in got] == [None] * 5
    assert "RandomPolicy" in got[0]["detail"]


# --- claim 5 -----------------------------------------------------------------------------------


def counts(mode: int, width: int = 10, peak: int = 100) -> list[int]:
    c = [1] * width
    c[mode - 1] = peak
    return c


def analysis(modes: dict[float, tuple[int, int, int]], first: float = 1.2) -> dict[str, Any]:
    """One run's analysis at ``first`` (top level) and the other gammas under ``readings``."""

    def one(gamma: float) -> dict[str, Any]:
        m = modes[gamma]
        spaces = {
            f"Omega{i}": {"sizes": list(range(1, 11)), "counts": counts(m[i])} for i in range(3)
        }
        return {"gamma": gamma, "goals": 109, "spaces": spaces}

    out = one(first)
    rest = [one(g) for g in modes if g != first]
    if rest:
        out["readings"] = rest
    return out


def test_claim5_reads_both_gammas() -> None:
    runs = [analysis({1.2: (1, 3, 3), 1.0: (1, 4, 5)}) for _ in range(3)]
    five = C.claim5(runs)
    paper, metric = five["readings"]
    assert paper["gamma"] == 1.0 and not paper["holds"] and paper["modes"]["Omega2"] == 5
    assert metric["gamma"] == 1.2 and metric["holds"] and metric["modes"]["Omega1"] == 3
    assert not five["holds"]
    assert metric["spaces"]["Omega1"]["share_3_4"] == pytest.approx(101 / 109)
    assert "gamma=1: does not hold" in five["detail"]


def test_claim5_old_runs_have_no_gamma1_reading() -> None:
    five = C.claim5([analysis({1.2: (1, 3, 3)}) for _ in range(2)])
    paper, metric = five["readings"]
    assert not paper["available"] and "2 of 2 runs have no analysis at gamma=1" in paper["why"]
    assert metric["holds"] and five["holds"] is None  # half judged: not a verdict
    assert "gamma=1: not available" in five["detail"]


def test_claim5_at_gamma_1_has_one_reading() -> None:
    five = C.claim5([analysis({1.0: (1, 3, 3)}, first=1.0)])
    assert [r["gamma"] for r in five["readings"]] == [1.0] and five["holds"]


def test_pooled_histogram_and_its_per_run_spread() -> None:
    a = {"gamma": 1.2, "spaces": {"Omega1": {"counts": [1, 1, 2]}}}
    b = {"gamma": 1.2, "spaces": {"Omega1": {"counts": [3, 1]}}}
    h = C.pooled_histogram([a, b], "Omega1")
    assert h["counts"] == [4, 2, 2] and h["share"] == [0.5, 0.25, 0.25]
    want = np.array([[0.25, 0.25, 0.5], [0.75, 0.25, 0.0]]).std(0, ddof=1)
    assert h["share_std"] == pytest.approx(want.tolist())
    assert C.pooled_histogram([a], "Omega1")["share_std"] == [0.0, 0.0, 0.0]


def test_the_most_chosen_size_ties_to_the_shorter() -> None:
    run = {"gamma": 1.0, "goals": 4, "spaces": {}}
    run["spaces"] = {f"Omega{i}": {"counts": [0, 0, 2, 2]} for i in range(3)}
    run["spaces"]["Omega0"] = {"counts": [3, 3, 0, 0]}
    r = C.size_reading([run], 1.0)
    assert r["modes"] == {"Omega0": 1, "Omega1": 3, "Omega2": 3} and r["holds"]


def test_claim5_fails_when_the_reading_it_has_fails() -> None:
    five = C.claim5([analysis({1.2: (2, 3, 3)}) for _ in range(2)])
    assert five["holds"] is False and not five["readings"][0]["available"]


def test_values_missing_at_the_last_point_give_null_not_nan() -> None:
    data = curves()
    for c in data["IM-PB"]:
        c["spaces"]["Omega3"][-1] = None  # a space without a value at the end
    got = C.check_claims(data)
    json.dumps(got, allow_nan=False)  # strict JSON: raises on a NaN
    pairs = got[1]["per_space"]["Omega3"]["pairs"]
    assert {c["verdict"] for c in pairs} == {"n/a"} and {c["mean_a"] for c in pairs} == {None}


@pytest.mark.parametrize(
    "bad",
    [
        {"readings": "x"},
        {"readings": [{"gamma": 1.0, "spaces": {"Omega0": {"counts": "no"}}}]},
        {"readings": [{"gamma": "1", "spaces": {}}]},
        {"readings": [None]},
    ],
)
def test_a_malformed_stored_reading_counts_as_absent(bad: dict[str, Any]) -> None:
    run = {**analysis({1.2: (1, 3, 3)}), **bad}
    five = C.claim5([run, run])
    assert not five["readings"][0]["available"] and five["readings"][1]["holds"]
    assert C.claim5([{"gamma": 1.2, "spaces": {"Omega0": {"counts": [-1]}}}])["holds"] is None


def test_many_tests_at_once_give_each_ones_scipy_p_and_verdict() -> None:
    rng = np.random.default_rng(7)
    pairs = [(rng.normal(1, 0.1, n), rng.normal(1.05, 0.1, m)) for n, m in [(5, 5), (3, 5)] * 4]
    pairs += [([1.0, 1.0], [2.0, 2.0]), ([1.0], [1.0, 2.0])]
    got = C.welch_many(pairs)
    for (a, b), g in zip(pairs, got, strict=True):
        one = C.welch(a, b)
        assert g["verdict"] == one["verdict"] and g["test"] == one["test"]
        if g["test"] == "welch":
            want = stats.ttest_ind(a, b, equal_var=False).pvalue
            assert g["p"] == pytest.approx(want, rel=1e-12)
    assert [g["test"] for g in got[-2:]] == ["exact", "too few runs"]
