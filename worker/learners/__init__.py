"""The learners: IM-PB and its three baselines (docs/model.md, "The learners").

``make_learner(settings, world=None)`` is the one entry point the runner uses::

    learner = make_learner(settings, world)
    plan = learner.produce()                       # what to execute -> Plan
    record = learner.perceive(plan, world.execute(plan.policy))  # -> EpisodeRecord
    record = learner.step()        # the three above, in the learner's own world
    records = learner.run(n)       # n more steps
    learner.iteration_, learner.memory_, learner.regions()

Importing this package loads nothing of the algorithms: their declarations
(``worker.learners.declarations``) and settings (``worker.learners.config``) are what the
server reads; the names below are loaded on first use, by workers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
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

__all__ = [
    "IMPB",
    "LEARNERS",
    "EpisodicMemory",
    "Learner",
    "Plan",
    "RandomPB",
    "RandomPolicy",
    "SaggRiac",
    "make_learner",
]

_WHERE = {
    "IMPB": "algorithms",
    "LEARNERS": "algorithms",
    "Learner": "algorithms",
    "Plan": "algorithms",
    "RandomPB": "algorithms",
    "RandomPolicy": "algorithms",
    "SaggRiac": "algorithms",
    "make_learner": "factory",
    "EpisodicMemory": "memory",
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(f"worker.learners.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'worker.learners' has no attribute {name!r}")
