"""How large a difference the claims' Welch test can see with a given number of runs, and the
paper's protocol to set an experiment's size against (docs/model.md, "Reading the claims").

A "does not hold" from two seeds is not the paper's "does not hold" from five: with few runs a
side the test reaches p < 0.05 only for differences of several standard deviations. The figure
given is the smallest difference, in the runs' standard deviations, that can give p < 0.05 at
all: Welch's test at its most powerful, equal sample sizes and variances, where its degrees of
freedom are ``2n - 2`` and ``t = d / sqrt(2 / n)``.
"""

from __future__ import annotations

import math

from scipy import stats

from worker.evaluation.claims import ALPHA

PAPER_ITERATIONS = 25_000  # the paper's runs' length (its figures' last iteration)
PAPER_SEEDS = 5  # the paper's runs per algorithm


def smallest_detectable(runs: int, alpha: float = ALPHA) -> float | None:
    """The least difference of means, in standard deviations, for which Welch's two-sided test
    of ``runs`` against ``runs`` values can give p < ``alpha``; None below two runs (no test)."""
    if runs < 2:
        return None
    t_crit = float(stats.t.ppf(1 - alpha / 2, 2 * runs - 2))
    return t_crit * math.sqrt(2 / runs)
