"""A real IM-PB memory for the policy-size analysis' benchmark and tests, cached under ``.bench/``.

``memory(seed, iterations)`` runs IM-PB (default settings) for ``iterations`` and returns, per
analysed space, ``(outcomes, sizes)`` as ``memory_.space_outcomes``/``space_sizes`` hand them to
the analysis; the arrays are saved to ``.bench/analysis-memory-<seed>-<iterations>.npz``, so the
run is paid once (the learners' runs are bit for bit the same at every commit since 47337ee: the
golden digests). ``load(path)`` reads such a file back.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SPACES = (0, 1, 2)

Memory = dict[int, tuple[np.ndarray, np.ndarray]]


def path(seed: int, iterations: int) -> Path:
    return ROOT / ".bench" / f"analysis-memory-{seed}-{iterations}.npz"


def load(file: Path) -> Memory:
    with np.load(file) as data:
        return {i: (data[f"outcomes{i}"], data[f"sizes{i}"]) for i in SPACES}


def memory(seed: int = 0, iterations: int = 25_000) -> Memory:
    """The arrays of IM-PB's memory after ``iterations`` (made, or read from the cache)."""
    file = path(seed, iterations)
    if file.exists():
        return load(file)
    sys.path.insert(0, str(ROOT))
    from worker.learners import make_learner
    from worker.settings import RunSettings

    learner = make_learner(RunSettings(algorithm="IM-PB", seed=seed, iterations=iterations))
    learner.run(iterations)
    mem = learner.memory_
    arrays = {i: (mem.space_outcomes(i).copy(), mem.space_sizes(i).copy()) for i in SPACES}
    file.parent.mkdir(exist_ok=True)
    np.savez(
        file,
        **{f"outcomes{i}": o for i, (o, _) in arrays.items()},
        **{f"sizes{i}": s for i, (_, s) in arrays.items()},
    )
    return arrays
