"""From a choice to a policy to execute: the building blocks (docs/model.md, "Building blocks").

Random policy, random procedure, refinement (paper, Algo. 1), random-or-local, and the two
goal-directed optimizations. Each takes the run's ``Generator`` and draws from it in a fixed
order, so a run is replayed exactly from its seed.

Choices where the spec is silent or would fail:
- Random-or-local in the procedural space uses ``d*`` of the best *entry* of the episodic
  memory, as the model says for both strategies, not that of the best procedure (docs/results.md
  reports the difference); with no procedure reaching the goal's space it is random.
- The random draw deciding random-or-local is made even when the probability is 1, so the
  stream of draws does not depend on ``d*``.
- Refinement searches ``pi1`` among entries of size ``<= max_policy_size - s_b``, ``s_b`` the
  smallest size reaching space ``b``, so that a ``pi2`` always fits. If even that is impossible
  (a configuration with a tiny ``max_policy_size``), ``pi1`` alone is executed (size
  ``<= max_policy_size``) and ``refined_b`` is empty; such an episode is not a procedure and is not
  stored in the procedural memory.
- Random procedures with an empty memory cannot be refined; the algorithms then execute a random
  policy instead (see ``algorithms``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from worker.errors import LearnerStateError
from worker.learners.config import LearnerConfig
from worker.learners.memory import EpisodicMemory
from worker.learners.procedural_memory import ProceduralMemory
from worker.learners.regression import local_linear_regression


@dataclass(frozen=True)
class Refined:
    """A procedure after refinement: the policy to execute and the chosen entries' outcomes."""

    policy: np.ndarray
    refined_a: np.ndarray
    refined_b: np.ndarray  # empty when pi2 could not fit (see the module's docstring)


@dataclass(frozen=True)
class ProcedureDraft:
    """Two subtasks (raw units) in two spaces, before refinement."""

    space_a: int
    target_a: np.ndarray
    space_b: int
    target_b: np.ndarray


def random_policy(
    rng: np.random.Generator, config: LearnerConfig, primitive_size: int
) -> np.ndarray:
    """Size uniform in ``1..max_random_size``, every parameter uniform in ``[-1, 1]``."""
    size = int(rng.integers(1, config.max_random_size + 1))
    return rng.uniform(-1.0, 1.0, (size, primitive_size))


def random_procedure(rng: np.random.Generator, memory: EpisodicMemory) -> ProcedureDraft:
    """Two spaces uniform with replacement among those reached; subtasks uniform in bounds.

    Before anything but Omega0 is reached, both subtasks are therefore in Omega0."""
    reached = memory.reached_spaces()
    a, b = (reached[k] for k in rng.integers(len(reached), size=2).tolist())
    ma, mb = memory.metric(a), memory.metric(b)
    t1 = ma.denormalize(rng.random(ma.dim))
    t2 = mb.denormalize(rng.random(mb.dim))
    return ProcedureDraft(a, t1, b, t2)


def explores_randomly(rng: np.random.Generator, config: LearnerConfig, dstar: float) -> bool:
    """Random with probability ``min(1, explore_base + explore_slope * d*)``."""
    p = min(1.0, config.explore_base + config.explore_slope * dstar)
    return bool(rng.random() < p)


def refine(memory: EpisodicMemory, config: LearnerConfig, draft: ProcedureDraft) -> Refined:
    """Algo. 1: the best entry for each subtask, the second short enough to fit; chained."""
    cap = config.max_policy_size
    a, b = draft.space_a, draft.space_b
    first = memory.best(a, draft.target_a, max_size=cap - memory.min_size(b))
    if first is None:
        only = memory.best(a, draft.target_a, max_size=cap)
        if only is None:
            raise LearnerStateError(
                f"refine: the memory holds no entry of space {a} of at most {cap} primitives, "
                "yet lists the space as reached"
            )
        pos = only.position
        return Refined(memory.chain([(a, pos)]), memory.outcomes_at(a, pos).copy(), np.empty(0))
    second = memory.best(b, draft.target_b, max_size=cap - first.size)
    if second is None:  # the cap on the first leaves room for the shortest entry of b
        raise LearnerStateError(
            f"refine: no entry of space {b} fits after {first.size} primitives of space {a}"
        )
    policy = memory.chain([(a, first.position), (b, second.position)])
    return Refined(
        policy,
        memory.outcomes_at(a, first.position).copy(),
        memory.outcomes_at(b, second.position).copy(),
    )


def optimize_policy(
    rng: np.random.Generator,
    config: LearnerConfig,
    memory: EpisodicMemory,
    space: int,
    goal: np.ndarray,
) -> tuple[np.ndarray, str]:
    """Goal-directed policy optimization (SAGG-RIAC's low level): ``(policy, exploration)``.

    Local: the candidates are the entries of the best entry's size reaching the goal's space;
    ``x`` = their normalized outcome, ``y`` = their policy parameters."""
    best = memory.best(space, goal)
    dstar = 1.0 if best is None else best.dn
    P = memory.primitive_size
    if explores_randomly(rng, config, dstar) or best is None:
        return random_policy(rng, config, P), "random"
    size = best.size
    metric = memory.metric(space)
    dists, positions = memory.knn(space, goal, config.neighbours, size)
    if positions.shape[0] < metric.dim + 1:
        y = memory.policy(space, best.position).ravel()
    else:
        x = metric.normalize(memory.outcomes_at(space, positions))
        ys = memory.policies(space, positions, size).reshape(positions.shape[0], size * P)
        y = local_linear_regression(
            metric.normalize(goal),
            x,
            ys,
            dists,
            ridge=config.ridge,
            floor=config.distance_floor,
        )
    # sigma in normalized units: a parameter in [-1, 1] spans 2.
    y = y + rng.normal(0.0, 2.0 * config.local_noise, y.shape[0])
    return np.clip(y, -1.0, 1.0).reshape(size, P), "local"


def optimize_procedure(
    rng: np.random.Generator,
    config: LearnerConfig,
    memory: EpisodicMemory,
    procedures: ProceduralMemory,
    space: int,
    goal: np.ndarray,
) -> tuple[ProcedureDraft, str]:
    """Goal-directed procedure optimization: ``(draft to refine, exploration)``.

    Local: the candidates are the procedures with the best procedure's ``(space_a, space_b)``
    reaching the goal's space; ``x`` = their normalized outcome, ``y`` = their normalized
    refined ``(t1', t2')``.

    Random or local follows docs/model.md, "Building blocks", for both strategies: ``d*`` is the
    ``dn`` of the best
    *entry* of the episodic memory for the goal (1 where the space has none), not of the best
    procedure; with no procedure reaching the goal's space there is nothing to optimize locally
    and the procedure is random."""
    best_entry = memory.best(space, goal)
    dstar = 1.0 if best_entry is None else best_entry.dn
    best = procedures.best(space, goal)
    if explores_randomly(rng, config, dstar) or best is None:
        return random_procedure(rng, memory), "random"
    a, b = best.space_a, best.space_b
    metric = memory.metric(space)
    dists, x, ids = procedures.knn(space, goal, config.neighbours, a, b)
    if ids.shape[0] < metric.dim + 1:
        y = procedures.subtasks(np.array([best.procedure]), a, b)[0]
    else:
        y = local_linear_regression(
            metric.normalize(goal),
            x,
            procedures.subtasks(ids, a, b),
            dists,
            ridge=config.ridge,
            floor=config.distance_floor,
        )
    y = np.clip(y + rng.normal(0.0, config.local_noise, y.shape[0]), 0.0, 1.0)
    da = memory.metric(a).dim
    t1 = memory.metric(a).denormalize(y[:da])
    t2 = memory.metric(b).denormalize(y[da:])
    return ProcedureDraft(a, t1, b, t2), "local"
