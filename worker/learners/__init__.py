"""The learners: IM-PB and its three baselines (docs/model.md, "The learners").

``make_learner(settings, world=None)`` is the one entry point the runner uses::

    learner = make_learner(settings, world)
    plan = learner.produce()                       # what to execute -> Plan
    record = learner.perceive(plan, world.execute(plan.policy))  # -> EpisodeRecord
    record = learner.step()        # the three above, in the learner's own world
    records = learner.run(n)       # n more steps
    learner.iteration_, learner.memory_, learner.regions()

The learners' settings live in ``worker.settings`` (with the run's), so that the wire format and
the server never import this package.
"""

from __future__ import annotations

from worker.learners.algorithms import (
    IMPB,
    LEARNERS,
    Learner,
    Plan,
    RandomPB,
    RandomPolicy,
    SaggRiac,
)
from worker.learners.factory import make_learner
from worker.learners.memory import EpisodicMemory
from worker.settings import ALGORITHMS, LearnerConfig

__all__ = [
    "ALGORITHMS",
    "IMPB",
    "LEARNERS",
    "EpisodicMemory",
    "Learner",
    "LearnerConfig",
    "Plan",
    "RandomPB",
    "RandomPolicy",
    "SaggRiac",
    "make_learner",
]
