"""Hand-made tip paths for testing the contact rules one at a time."""

import numpy as np

from worker.world.config import WorldConfig

CFG = WorldConfig()
RESET = np.array([0.99, 0.0, 0.0])


def path(*legs: tuple[tuple[float, float, float], tuple[float, float, float]]) -> np.ndarray:
    """One primitive per leg: ``T`` steps going linearly from ``a`` (exclusive) to ``b``."""
    T = CFG.steps
    out = []
    for a, b in legs:
        a, b = np.asarray(a, float), np.asarray(b, float)
        frac = np.arange(1, T + 1)[:, None] / T
        out.append(a + frac * (b - a))
    return np.vstack(out)
