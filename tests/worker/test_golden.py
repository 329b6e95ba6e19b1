"""Golden logs: short runs of the four learners with fixed seeds give exactly the recorded bits.

The digests in ``golden_digests.json`` (the episode log, the curves, the analysis, the interest
regions: ``tests/helpers/run_digest.py``) were recorded once our own CPU-independent numerics
were in place (docs/determinism.md), so they hold on every x86-64 machine. A change meant to
keep results -- speed work, refactoring, new storage -- must keep this test passing untouched.

Re-recording is legitimate only for a change meant to change results (a spec correction, a new
default); say so in the commit, and regenerate ``docs/results`` with it:

    .venv/bin/python -m tests.worker.test_golden --record
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from tests.helpers.run_digest import digests

DATA = Path(__file__).with_name("golden_digests.json")
CASES = [
    ("RandomPolicy", 0, 400),
    ("SAGG-RIAC", 0, 600),
    ("SAGG-RIAC", 1, 600),
    ("Random-PB", 0, 400),
    ("IM-PB", 0, 600),
    ("IM-PB", 1, 600),
]


def _recorded() -> dict[str, dict]:
    return {
        f"{r['algorithm']}-seed{r['seed']}-{r['iterations']}": r
        for r in json.loads(DATA.read_text())
    }


@pytest.mark.parametrize(("algorithm", "seed", "iterations"), CASES)
def test_run_gives_its_recorded_digests(algorithm: str, seed: int, iterations: int) -> None:
    want = _recorded()[f"{algorithm}-seed{seed}-{iterations}"]
    assert digests(algorithm, seed, iterations) == want


def record() -> None:
    rows = [digests(a, s, n) for a, s, n in CASES]
    DATA.write_text(json.dumps(rows, indent=1) + "\n")
    print(f"recorded {len(rows)} runs in {DATA}")


if __name__ == "__main__":
    if sys.argv[1:] != ["--record"]:
        sys.exit("usage: python -m tests.worker.test_golden --record")
    record()
