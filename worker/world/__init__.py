"""The simulated arm world of the paper, exactly as docs/model.md, "The world", fixes it.

Importing this package loads only the arm's configuration and spaces (what its declaration,
``worker.world.declaration``, needs, and the server with it); the engine (``World``, its numba
kernels) is loaded on first use of ``World``, ``Execution`` or ``Trajectory``, by workers.
"""

from typing import TYPE_CHECKING, Any

from worker.world.config import WorldConfig
from worker.world.spaces import N_SPACES, SPACE_NAMES, SPACES, TOTAL_DIM, OutcomeSpace

if TYPE_CHECKING:
    from worker.world.world import Execution, Trajectory, World

__all__ = [
    "N_SPACES",
    "SPACES",
    "SPACE_NAMES",
    "TOTAL_DIM",
    "Execution",
    "OutcomeSpace",
    "Trajectory",
    "World",
    "WorldConfig",
]

_ENGINE = {"Execution", "Trajectory", "World"}


def __getattr__(name: str) -> Any:
    if name in _ENGINE:
        from worker.world import world

        return getattr(world, name)
    raise AttributeError(f"module 'worker.world' has no attribute {name!r}")
