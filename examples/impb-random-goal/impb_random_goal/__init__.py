"""Random goal exploration (RGE) for impb-lab: the declaration the lab's registry loads.

Light by design (pydantic and the lab's declarations only): the server imports this module to
validate a run's settings and to list the learner; the algorithm itself
(``impb_random_goal.learner``) is named by ``implementation`` and imported by workers alone.
"""

from __future__ import annotations

from impb_random_goal.settings import RandomGoalSettings
from worker.plugins import LearnerDeclaration

__all__ = ["RANDOM_GOAL", "RandomGoalSettings"]

__version__ = "0.1.0"

RANDOM_GOAL = LearnerDeclaration(
    name="Random-Goal",
    version=__version__,
    label="Random goal exploration",
    description=(
        "Each iteration a goal drawn uniformly in an outcome space drawn uniformly, reached by "
        "SAGG-RIAC's nearest-neighbour inverse model with random-or-local exploration "
        "(Baranes & Oudeyer 2013; Forestier et al. 2017)."
    ),
    settings=RandomGoalSettings,
    implementation="impb_random_goal.learner:RandomGoal",
    # Every setting it has is one it reads: grid cells differing in any are different runs.
    reads=frozenset(RandomGoalSettings.model_fields),
    strategies=("policy",),
    colour="#862e9c",
    order=10,
)
