"""The benchmark: a regular grid over each outcome space (docs/model.md, "Benchmark").

The paper only says "linearly distributed across the Omega_i, of 27,600 points"; the grid shapes
below are our reading of that number (4 x 4,000 + 10,000 + 1,600).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from worker.world.spaces import SPACES, OutcomeSpace

GRID_SHAPES: Mapping[str, tuple[int, ...]] = {
    "Omega0": (20, 20, 10),
    "Omega1": (20, 20, 10),
    "Omega2": (10, 10, 10, 10),
    "Omega3": (20, 20, 10),
    "Omega4": (20, 20, 10),
    "Omega5": (40, 40),
}
"""Points per dimension of each space's grid (10 along the third dimension of the 3-D spaces)."""


def grid(space: OutcomeSpace, shape: Sequence[int]) -> np.ndarray:
    """The ``linspace(lo, hi, n)`` grid of one space, ends included, as ``(prod(shape), dim)``.

    Points are in C order (the first dimension varies slowest), so the layout is stable and a
    stored per-point result could be matched back to its grid cell.
    """
    shape = tuple(int(n) for n in shape)
    if len(shape) != space.dim:
        raise ValueError(f"shape {shape} has {len(shape)} axes, space {space.name} has {space.dim}")
    if any(n < 1 for n in shape):
        raise ValueError(f"shape {shape} must have at least one point per axis")
    axes = [np.linspace(lo, hi, n) for lo, hi, n in zip(space.lo, space.hi, shape, strict=True)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def benchmark_points(
    spaces: Sequence[OutcomeSpace] = SPACES,
    shapes: Mapping[str, tuple[int, ...]] = GRID_SHAPES,
) -> tuple[np.ndarray, ...]:
    """The benchmark points of each space, in raw units, in the order of ``spaces``."""
    missing = [s.name for s in spaces if s.name not in shapes]
    if missing:
        raise ValueError(f"shapes has no grid for spaces {missing}")
    return tuple(grid(space, shapes[space.name]) for space in spaces)
