"""The paper's claims, checked on summaries built by hand."""

from __future__ import annotations

from worker.experiment.claims import check_claims

ALGS = ["RandomPolicy", "SAGG-RIAC", "Random-PB", "IM-PB"]
SPACES = [f"Omega{i}" for i in range(6)]


def summary(final: dict[str, list[float]], global_curves: dict[str, list[float]], hist=None):
    its = [0, 10, 100, 1000]

    def series(a):
        return {"global": {"mean": global_curves[a], "std": [0.0] * 4}}

    return {
        "algorithms": ALGS,
        "final": {
            a: {
                "global": {"mean": sum(final[a]) / 6, "std": 0.0},
                **{s: {"mean": v, "std": 0.0} for s, v in zip(SPACES, final[a], strict=True)},
            }
            for a in ALGS
        },
        "curves": {a: {"iterations": its, "series": series(a)} for a in ALGS},
        "analysis": {"IM-PB": hist} if hist else {},
    }


def hist(mode0: int, mode1: int, mode2: int):
    def one(mode):
        counts = [1] * 10
        counts[mode - 1] = 100
        return {"sizes": list(range(1, 11)), "counts": counts}

    return {"Omega0": one(mode0), "Omega1": one(mode1), "Omega2": one(mode2)}


def test_claims_hold_on_the_papers_picture():
    final = {
        "RandomPolicy": [0.07, 0.15, 0.55, 0.09, 0.08, 0.03],
        "SAGG-RIAC": [0.07, 0.15, 0.56, 0.09, 0.09, 0.04],
        "Random-PB": [0.07, 0.12, 0.45, 0.08, 0.075, 0.015],
        "IM-PB": [0.069, 0.10, 0.40, 0.07, 0.07, 0.012],
    }
    curves = {
        "RandomPolicy": [5, 2, 1, 0.2],
        "SAGG-RIAC": [5, 2.1, 1.1, 0.2],
        "Random-PB": [5, 1.9, 0.9, 0.15],
        "IM-PB": [5, 1.8, 0.8, 0.13],
    }
    claims = check_claims(summary(final, curves, hist(1, 3, 3)))
    assert [c["holds"] for c in claims] == [True, True, True, True, True]


def test_claims_that_fail_say_where():
    final = {
        "RandomPolicy": [0.05, 0.15, 0.55, 0.09, 0.08, 0.03],
        "SAGG-RIAC": [0.07, 0.15, 0.56, 0.09, 0.09, 0.04],
        "Random-PB": [0.10, 0.12, 0.45, 0.08, 0.075, 0.015],
        "IM-PB": [0.069, 0.13, 0.40, 0.07, 0.07, 0.012],
    }
    curves = {
        "RandomPolicy": [5, 1.5, 1, 0.2],
        "SAGG-RIAC": [5, 2.1, 1.1, 0.2],
        "Random-PB": [5, 1.9, 0.9, 0.15],
        "IM-PB": [5, 1.8, 0.8, 0.13],
    }
    one, two, three, four, five = check_claims(summary(final, curves, hist(1, 3, 4)))
    assert not one["holds"] and "first evaluation where not: 10" in one["detail"]
    assert not two["holds"] and "Omega0: RandomPolicy" in two["detail"]
    assert "Omega1: Random-PB" in two["detail"]
    assert three["holds"]  # IM-PB's 0.13 on Omega1 is still below the plain learners' 0.15
    assert not four["holds"]  # 0.05 to 0.10 is not "about the same"
    assert not five["holds"]  # the most chosen size grows from Omega1 (3) to Omega2 (4)
