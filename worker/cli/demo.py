"""A short demonstration of the world: a few seeded random policies and what they reach."""

from __future__ import annotations

import numpy as np

from worker.world import SPACES, World


def describe(policies: int = 8, seed: int = 0, size: int = 3) -> list[str]:
    """One line per policy: its size and the final value of every space it reached."""
    rng = np.random.default_rng(seed)
    world = World()
    lines = []
    for i in range(policies):
        ex = world.execute(rng.uniform(-1, 1, (size, 13)))
        parts = []
        for s in SPACES:
            if ex.reached[-1, s.index]:
                vals = ", ".join(f"{v:+.2f}" for v in ex.outcomes[-1, s.slice])
                parts.append(f"{s.name} ({s.label}) = ({vals})")
        lines.append(f"policy {i} ({size} primitives): " + "; ".join(parts))
    return lines
