"""The recorded golden digests (tests/worker/golden_digests*.json), one set per progress measure;
``tests/worker/test_golden.py`` checks runs against them and re-records them."""

from __future__ import annotations

import json
from pathlib import Path

HERE = Path(__file__).resolve().parents[1] / "worker"
DATA = {
    "memory": HERE / "golden_digests.json",
    "sgim-acts": HERE / "golden_digests_sgim-acts.json",
}


def recorded(progress: str) -> dict[str, dict]:
    """The digests of one measure, keyed ``<algorithm>-seed<seed>-<iterations>``."""
    return {
        f"{r['algorithm']}-seed{r['seed']}-{r['iterations']}": r
        for r in json.loads(DATA[progress].read_text())
    }
