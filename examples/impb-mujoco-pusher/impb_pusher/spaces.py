"""The pusher's outcome spaces and their benchmark, as data (README, "Outcome spaces").

Three spaces of increasing difficulty, each reached only through the one before it: the
fingertip's position (any policy reaches it), the object's position on the table (reached only by
pushing the object), and the object's push, its displacement by the last primitive alone (reached
only by a primitive that pushes it from where the earlier ones left it and the arm).
"""

from __future__ import annotations

import numpy as np

from worker.plugins import OutcomeSpace, PolicySpace, WorldShape
from worker.plugins.spaces import packed
from worker.world.benchmark import grid

__all__ = [
    "BENCHMARK_SHAPES",
    "DRIVEN",
    "JOINTS",
    "MAX_SIZE",
    "SPACE_ROWS",
    "benchmark",
    "pusher_shape",
    "spaces",
]

MAX_SIZE = 10
"""The most primitives a policy chains: the learners' default ``max_policy_size``."""

JOINTS = (
    "shoulder_pan",
    "shoulder_lift",
    "upper_arm_roll",
    "elbow_flex",
    "forearm_roll",
    "wrist_flex",
    "wrist_roll",
)
"""The Pusher's seven joints, in the model's order (``r_<name>_joint``)."""

DRIVEN: tuple[tuple[str, float, float], ...] = (
    ("shoulder_pan", -1.0, 1.0),
    ("shoulder_lift", 0.3, 1.3963),
    ("elbow_flex", -1.2, 0.0),
    ("wrist_flex", -1.094, 0.0),
)
"""The joints a primitive drives and the span (radians) its parameter in [-1, 1] maps onto:
inside each joint's range, the part where the hand works over the table (README, "Policies").
The three roll joints are held at 0: they twist the hand out of the arm's plane and, driven at
random, keep it off the table."""

# (name, label, components, lo, hi): README, "Outcome spaces", says how each bound was chosen.
SPACE_ROWS: tuple[tuple[str, str, tuple[str, ...], tuple[float, ...], tuple[float, ...]], ...] = (
    ("fingertip", "Fingertip position", ("x", "y", "z"), (0.3, -1.25, -0.35), (0.9, 0.05, 0.2)),
    ("object", "Object position on the table", ("x", "y"), (0.4, -0.8), (0.9, -0.1)),
    ("push", "Object pushed by the last primitive", ("dx", "dy"), (-0.2, -0.2), (0.2, 0.2)),
)

BENCHMARK_SHAPES: tuple[tuple[int, ...], ...] = ((12, 12, 8), (30, 30), (21, 21))
"""Grid points per component of each space's benchmark (README, "Benchmark")."""


def spaces() -> tuple[OutcomeSpace, ...]:
    return packed(SPACE_ROWS)


def pusher_shape(settings: object = None) -> WorldShape:
    """One target per driven joint, each in [-1, 1] (its span in ``DRIVEN``); the spaces."""
    names = tuple(f"{j}.target" for j, _, _ in DRIVEN)
    policy = PolicySpace(names, (-1.0,) * len(names), (1.0,) * len(names), MAX_SIZE)
    return WorldShape(policy, spaces())


def benchmark(settings: object = None) -> tuple[np.ndarray, ...]:
    """A regular grid over each space's bounds, ends included (as the arm's benchmark)."""
    return tuple(grid(s, n) for s, n in zip(spaces(), BENCHMARK_SHAPES, strict=True))
