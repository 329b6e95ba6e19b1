"""The goal-directed optimizations and the refinement as they were written first
(``worker.learners.strategies``): every search made before the random-or-local draw, whether its
answer is read or not; the refinement's subtasks zipped with their targets and a sum of the
later ones' least sizes each. The oracle the strategies' tests hold the optimized code to, bit
for bit, with the same rebuilds of the indexes and the same stream of draws."""

from __future__ import annotations

import numpy as np

from worker.errors import LearnerStateError
from worker.learners.config import LearnerConfig
from worker.learners.memory import EpisodicMemory
from worker.learners.procedural_memory import ProceduralMemory
from worker.learners.regression import perturbed_prediction
from worker.learners.strategies import (
    ProcedureDraft,
    Refined,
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


def _chain(memory: EpisodicMemory, parts: list[tuple[int, int]]) -> np.ndarray:
    """``memory.chain`` by its definition: the entries' policies one after the other."""
    return np.concatenate([memory.space_policies(i)[j] for i, j in parts])


def refine(
    memory: EpisodicMemory,
    config: LearnerConfig,
    draft: ProcedureDraft,
    procedures: ProceduralMemory | None = None,
) -> Refined:
    """Algo. 1, as ``worker.learners.strategies.refine`` (chained here by definition)."""
    cap = config.max_policy_size
    depth = config.procedure_depth if procedures is not None else 1
    tree = _refine(memory, procedures, draft.spaces, draft.targets, cap, depth)
    if tree is not None:
        policy = _chain(memory, tree[0])
        return Refined(policy, tree[2], tree[3], tree[4], True)
    a, target = draft.spaces[0], draft.targets[0]
    only = memory.best(a, target, max_size=cap)
    if only is None:
        raise LearnerStateError(
            f"refine: the memory holds no entry of space {a} of at most {cap} primitives, "
            "yet lists the space as reached"
        )
    pos = only.position
    policy = _chain(memory, [(a, pos)])
    return Refined(policy, (memory.space_outcomes(a)[pos].copy(),), (-1,), 1, False)


def _refine(
    memory: EpisodicMemory,
    procedures: ProceduralMemory | None,
    spaces: tuple[int, ...],
    targets: tuple[np.ndarray, ...],
    cap: int,
    depth: int,
) -> tuple[list[tuple[int, int]], int, tuple[np.ndarray, ...], tuple[int, ...], int] | None:
    """The subtasks refined within ``cap`` primitives: parts, size, refined, via, depth."""
    mins = [memory.min_size(s) for s in spaces]
    parts: list[tuple[int, int]] = []
    refined: list[np.ndarray] = []
    via: list[int] = []
    used, levels = 0, 1
    for j, (space, target) in enumerate(zip(spaces, targets, strict=True)):
        budget = cap - used - sum(mins[j + 1 :])
        best = memory.best(space, target, max_size=budget)
        if best is None:
            if j == 0:
                return None
            raise LearnerStateError(
                f"refine: no entry of space {space} fits after {used} primitives of spaces "
                f"{list(spaces[:j])}"
            )
        piece, size, by = [(space, best.position)], best.size, -1
        if depth > 1:
            assert procedures is not None
            pid = memory.origin(space, best.position)
            if pid >= 0:
                sub = _refine(
                    memory,
                    procedures,
                    procedures.spaces_of(pid),
                    procedures.targets_of(pid),
                    budget,
                    depth - 1,
                )
                if sub is not None:
                    piece, size, by = sub[0], sub[1], pid
                    levels = max(levels, sub[4] + 1)
        parts += piece
        used += size
        refined.append(memory.space_outcomes(space)[best.position].copy())
        via.append(by)
    return parts, used, tuple(refined), tuple(via), levels
