"""The simulated arm world of the paper, exactly as docs/model.md, "The world", fixes it."""

from worker.world.config import WorldConfig
from worker.world.spaces import N_SPACES, SPACE_NAMES, SPACES, TOTAL_DIM, OutcomeSpace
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
