"""Golden logs: short runs of the four learners with fixed seeds give exactly the recorded bits.

The digests (the episode log, the curves, the analysis, the interest regions:
``tests/helpers/run_digest.py``) are kept per progress measure of the interest model
(docs/progress.md), each run with that measure set explicitly:

- ``golden_digests.json``: ``memory``. Recorded before the setting existed, once our own
  CPU-independent numerics were in place (docs/determinism.md), and never re-recorded since:
  the measure ``memory`` is the code of that time, bit for bit, and runs stored then are read
  back as ``memory`` runs.
- ``golden_digests_sgim-acts.json``: ``sgim-acts``, the default, recorded when it was added.

They hold on every x86-64 machine. A change meant to keep results -- speed work, refactoring,
new storage -- must keep this test passing untouched. Re-recording is legitimate only for a
change meant to change results (a spec correction, a new default) of that measure; say so in
the commit, and regenerate ``docs/results`` with it:

    .venv/bin/python -m tests.worker.test_golden --record sgim-acts
"""

from __future__ import annotations

import json
import sys

import pytest

from tests.helpers.golden import DATA
from tests.helpers.golden import recorded as _recorded
from tests.helpers.run_digest import digests

CASES = [
    ("RandomPolicy", 0, 400),
    ("SAGG-RIAC", 0, 600),
    ("SAGG-RIAC", 1, 600),
    ("Random-PB", 0, 400),
    ("IM-PB", 0, 600),
    ("IM-PB", 1, 600),
]


@pytest.mark.parametrize("progress", list(DATA))
@pytest.mark.parametrize(("algorithm", "seed", "iterations"), CASES)
def test_run_gives_its_recorded_digests(
    algorithm: str, seed: int, iterations: int, progress: str
) -> None:
    want = _recorded(progress)[f"{algorithm}-seed{seed}-{iterations}"]
    assert digests(algorithm, seed, iterations, progress) == want


def test_the_measures_differ_only_where_an_interest_model_runs() -> None:
    """The random learners read no progress measure: their digests are the same under both;
    the goal-driven ones' logs differ (or the second set would prove nothing)."""
    memory, sgim = _recorded("memory"), _recorded("sgim-acts")
    for key, row in memory.items():
        if row["algorithm"] in ("RandomPolicy", "Random-PB"):
            assert sgim[key] == row
        else:
            assert sgim[key]["log"] != row["log"]


def record(progress: str) -> None:
    rows = [digests(a, s, n, progress) for a, s, n in CASES]
    DATA[progress].write_text(json.dumps(rows, indent=1) + "\n")
    print(f"recorded {len(rows)} runs in {DATA[progress]}")


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] != "--record" or sys.argv[2] not in DATA:
        sys.exit(f"usage: python -m tests.worker.test_golden --record {{{','.join(DATA)}}}")
    record(sys.argv[2])
