"""The goal-directed optimizations as they were written first (``worker.learners.strategies``):
every search made before the random-or-local draw, whether its answer is read or not. The
oracle the strategies' tests hold the optimized code to, bit for bit, with the same rebuilds
of the indexes and the same stream of draws."""

from __future__ import annotations

import numpy as np

from worker.learners.config import LearnerConfig
from worker.learners.memory import EpisodicMemory
from worker.learners.procedural_memory import ProceduralMemory
from worker.learners.regression import perturbed_prediction
from worker.learners.strategies import (
    ProcedureDraft,
    explores_randomly,
    random_policy,
    random_procedure,
)


def optimize_policy(
    rng: np.random.Generator,
    config: LearnerConfig,
    memory: EpisodicMemory,
    space: int,
    goal: np.ndarray,
) -> tuple[np.ndarray, str]:
    best = memory.best(space, goal)
    dstar = 1.0 if best is None else best.dn
    P = memory.primitive_size
    if explores_randomly(rng, config, dstar) or best is None:
        return random_policy(rng, config, P), "random"
    size = best.size
    metric = memory.metric(space)
    dists, positions = memory.knn(space, goal, config.neighbours, size)
    noise = rng.normal(0.0, 2.0 * config.local_noise, size * P)
    m = positions.shape[0]
    if m < metric.dim + 1:
        y = memory.policy(space, best.position).ravel() + noise
        return np.minimum(np.maximum(y, -1.0), 1.0).reshape(size, P), "local"
    y = perturbed_prediction(
        goal,
        memory.outcomes_at(space, positions),
        metric.lo,
        metric.width,
        memory.policies(space, positions, size).reshape(m, size * P),
        dists,
        noise,
        -1.0,
        1.0,
        ridge=config.ridge,
        floor=config.distance_floor,
    )
    return y.reshape(size, P), "local"


def optimize_procedure(
    rng: np.random.Generator,
    config: LearnerConfig,
    memory: EpisodicMemory,
    procedures: ProceduralMemory,
    space: int,
    goal: np.ndarray,
) -> tuple[ProcedureDraft, str]:
    best_entry = memory.best(space, goal)
    dstar = 1.0 if best_entry is None else best_entry.dn
    best = procedures.best(space, goal)
    if explores_randomly(rng, config, dstar) or best is None:
        return random_procedure(rng, memory, config.procedure_arity), "random"
    spaces = best.spaces
    metric = memory.metric(space)
    layout = procedures.layout(spaces)
    dists, x, ids = procedures.knn(space, goal, config.neighbours, spaces)
    noise = rng.normal(0.0, config.local_noise, int(layout.lo.shape[0]))
    if ids.shape[0] < metric.dim + 1:
        y = procedures.subtasks(np.array([best.procedure]), spaces)[0] + noise
        y = np.minimum(np.maximum(y, 0.0), 1.0)
    else:
        y = perturbed_prediction(
            goal,
            x,
            metric.lo,
            metric.width,
            procedures.subtasks(ids, spaces),
            dists,
            noise,
            0.0,
            1.0,
            ridge=config.ridge,
            floor=config.distance_floor,
        )
    raw = layout.lo + y * layout.width
    return ProcedureDraft(spaces, tuple(raw[a:b] for a, b in layout.cuts)), "local"
