"""The algorithm: random goal exploration (RGE), imported by workers only.

Each iteration picks an outcome space uniformly among the world's spaces and a goal uniformly in
its bounds, then asks the same inverse model as SAGG-RIAC's policy strategy
(``worker.learners.strategies.optimize_policy``): random with probability
``min(1, explore_base + explore_slope * d*)``, else a local linear regression on the goal's
nearest neighbours in the episodic memory, plus Gaussian noise. There is no interest model:
this is the baseline that tells how much of an intrinsically motivated learner's gain comes from
choosing *where* to set goals (Baranes & Oudeyer 2013; Forestier et al. 2017, "random goal
exploration").

It reuses the core's ``Learner``: the seeded generator ``rng_`` (every draw in a fixed order, so a
run is replayed exactly from its seed), the episodic memory, ``perceive`` and ``replay``.
"""

from __future__ import annotations

from worker.learners import Learner, Plan
from worker.learners.strategies import optimize_policy


class RandomGoal(Learner):
    """A uniformly random goal in a uniformly random space, reached by the policy strategy."""

    algorithm = "Random-Goal"

    def _plan(self) -> Plan:
        space = int(self.rng_.integers(len(self.spaces_)))
        metric = self.memory_.metric(space)
        normalized = self.rng_.random(metric.dim)
        goal = metric.denormalize(normalized)
        policy, exploration = optimize_policy(self.rng_, self.config_, self.memory_, space, goal)
        return Plan(
            policy,
            "policy",
            goal_space=space,
            goal=goal,
            goal_normalized=normalized,
            exploration=exploration,
        )
