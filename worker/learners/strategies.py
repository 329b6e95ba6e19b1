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
  smallest size reaching space ``b``, so that a ``pi2`` always fits (with ``k`` subtasks, each
  leaves room for the shortest entry of every later one). If even that is impossible
  (a configuration with a tiny ``max_policy_size``), ``pi1`` alone is executed (size
  ``<= max_policy_size``) and ``refined_b`` is empty; such an episode is not a procedure and is not
  stored in the procedural memory.
- Random procedures with an empty memory cannot be refined; the algorithms then execute a random
  policy instead (see ``algorithms``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from worker.errors import LearnerStateError
from worker.learners.config import LearnerConfig
from worker.learners.memory import EpisodicMemory
from worker.learners.procedural_memory import ProceduralMemory
from worker.learners.regression import gathered_prediction, perturbed_prediction


class ProcedureDraft(NamedTuple):
    """Subtasks (raw units) in spaces, before refinement: the paper's pair, or
    ``procedure_arity`` of them (a named tuple, as ``Refined``: made every procedure
    iteration, a third of a frozen dataclass's cost)."""

    spaces: tuple[int, ...]
    targets: tuple[np.ndarray, ...]

    @property
    def space_a(self) -> int:
        return self.spaces[0]

    @property
    def space_b(self) -> int:
        return self.spaces[1]

    @property
    def target_a(self) -> np.ndarray:
        return self.targets[0]

    @property
    def target_b(self) -> np.ndarray:
        return self.targets[1]


class Refined(NamedTuple):
    """A procedure after refinement: the policy to execute and, per subtask reached, the chosen
    entry's outcome (``refined``) and the stored procedure that reached it (``via``, -1 for a
    policy). ``complete`` is False when the first subtask left no room for the others: then
    its entry alone is executed (see the module's docstring). ``depth``: the executed tree's
    levels, 1 for policies only."""

    policy: np.ndarray
    refined: tuple[np.ndarray, ...]
    via: tuple[int, ...]
    depth: int
    complete: bool

    @property
    def refined_a(self) -> np.ndarray:
        return self.refined[0]

    @property
    def refined_b(self) -> np.ndarray:
        return self.refined[1] if len(self.refined) > 1 else np.empty(0)


def random_policy(
    rng: np.random.Generator, config: LearnerConfig, primitive_size: int
) -> np.ndarray:
    """Size uniform in ``1..max_random_size``, every parameter uniform in ``[-1, 1]``."""
    size = int(rng.integers(1, config.max_random_size + 1))
    return rng.uniform(-1.0, 1.0, (size, primitive_size))


def random_procedure(
    rng: np.random.Generator, memory: EpisodicMemory, arity: int = 2
) -> ProcedureDraft:
    """``arity`` spaces uniform with replacement among those reached; subtasks uniform in
    bounds, drawn in the spaces' order.

    Before anything but Omega0 is reached, every subtask is therefore in Omega0.

    The subtasks are one draw of all their components (the Generator's doubles come one after
    the other, so ``random(d1 + d2)`` is ``random(d1)`` then ``random(d2)``), denormalized side
    by side: each part is its space's ``Metric.denormalize`` of its draw."""
    reached = memory.reached_spaces()
    spaces = tuple(reached[k] for k in rng.integers(len(reached), size=arity).tolist())
    lo, width, cuts = memory.draft_bounds(spaces)
    raw = lo + rng.random(lo.shape[0]) * width
    return ProcedureDraft(spaces, tuple(raw[a:b] for a, b in cuts))


def explores_randomly(rng: np.random.Generator, config: LearnerConfig, dstar: float) -> bool:
    """Random with probability ``min(1, explore_base + explore_slope * d*)``."""
    return _random_given(rng.random(), config, dstar)


def _random_given(u: float, config: LearnerConfig, dstar: float) -> bool:
    """``explores_randomly``'s verdict for its draw ``u``."""
    return u < min(1.0, config.explore_base + config.explore_slope * dstar)


def _random_whatever_dstar(u: float, config: LearnerConfig) -> bool:
    """Whether draw ``u`` explores randomly for every ``d*``: the probability is never below
    ``min(1, explore_base)`` (``explore_slope * d*`` is >= 0, or NaN, for which ``min`` gives 1),
    so a draw below ``explore_base`` needs no search for ``d*``."""
    return u < config.explore_base


class _Tree(NamedTuple):
    """A refined procedure before it is chained: its entries, in execution order."""

    parts: list[tuple[int, int]]  # (space, position) of each entry chained
    size: int
    refined: tuple[np.ndarray, ...]
    via: tuple[int, ...]
    depth: int


def refine(
    memory: EpisodicMemory,
    config: LearnerConfig,
    draft: ProcedureDraft,
    procedures: ProceduralMemory | None = None,
) -> Refined:
    """Algo. 1: for each subtask in turn the best entry that leaves room for the shortest entry
    of each later subtask; chained. With ``procedure_depth > 1`` (and the procedural memory), a
    subtask whose best entry is a stored procedure's whole execution is reached by that
    procedure, its drafted subtasks refined the same way, one level down (docs/model.md,
    "Procedures of any depth and arity, and credit")."""
    cap = config.max_policy_size
    depth = config.procedure_depth if procedures is not None else 1
    tree = _refine(memory, procedures, draft.spaces, draft.targets, cap, depth)
    if tree is not None:
        policy = memory.chain(tree.parts)
        return Refined(policy, tree.refined, tree.via, tree.depth, True)
    a, target = draft.spaces[0], draft.targets[0]
    only = memory.best(a, target, max_size=cap)
    if only is None:
        raise LearnerStateError(
            f"refine: the memory holds no entry of space {a} of at most {cap} primitives, "
            "yet lists the space as reached"
        )
    pos = only.position
    policy = memory.chain([(a, pos)])
    return Refined(policy, (memory.outcomes_at(a, pos),), (-1,), 1, False)


def _refine(
    memory: EpisodicMemory,
    procedures: ProceduralMemory | None,
    spaces: tuple[int, ...],
    targets: tuple[np.ndarray, ...],
    cap: int,
    depth: int,
) -> _Tree | None:
    """The subtasks refined within ``cap`` primitives; None when the first leaves no room for
    the others (a later one always fits: each earlier one left room for it)."""
    k = len(spaces)
    # later[j]: the least room the subtasks after j need, the sum of their smallest sizes.
    later = [0] * k
    for j in range(k - 1, 0, -1):
        later[j - 1] = later[j] + memory.min_size(spaces[j])
    parts: list[tuple[int, int]] = []
    refined: list[np.ndarray] = []
    via: list[int] = []
    used, levels = 0, 1
    for j in range(k):
        space = spaces[j]
        budget = cap - used - later[j]
        best = memory.best(space, targets[j], max_size=budget)
        if best is None:
            if j == 0:
                return None
            raise LearnerStateError(
                f"refine: no entry of space {space} fits after {used} primitives of spaces "
                f"{list(spaces[:j])}"
            )
        position = best.position
        by = -1
        if depth > 1:
            assert procedures is not None
            pid = memory.origin(space, position)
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
                    parts += sub.parts
                    used += sub.size
                    by = pid
                    levels = max(levels, sub.depth + 1)
        if by < 0:
            parts.append((space, position))
            used += best.size
        refined.append(memory.outcomes_at(space, position))
        via.append(by)
    return _Tree(parts, used, tuple(refined), tuple(via), levels)


def optimize_policy(
    rng: np.random.Generator,
    config: LearnerConfig,
    memory: EpisodicMemory,
    space: int,
    goal: np.ndarray,
) -> tuple[np.ndarray, str]:
    """Goal-directed policy optimization (SAGG-RIAC's low level): ``(policy, exploration)``.

    Local: the candidates are the entries of the best entry's size reaching the goal's space;
    ``x`` = their normalized outcome, ``y`` = their policy parameters.

    The random-or-local draw comes first (the searches draw nothing, so the stream is that of
    drawing it after ``d*``'s search): a draw random whatever ``d*`` makes no search, the index
    rebuilt only if the search would have rebuilt it (the rebuild schedule is part of a run's
    bits)."""
    u = rng.random()
    P = memory.primitive_size
    if _random_whatever_dstar(u, config):
        memory.index_if_due(space)
        return random_policy(rng, config, P), "random"
    best = memory.best(space, goal)
    if best is None or _random_given(u, config, best.dn):
        return random_policy(rng, config, P), "random"
    size = best.size
    metric = memory.metric(space)
    dists, positions = memory.knn(space, goal, config.neighbours, size)
    # sigma in normalized units: a parameter in [-1, 1] spans 2. Drawn before the fit, which
    # draws nothing: the stream is that of drawing it after.
    noise = rng.normal(0.0, 2.0 * config.local_noise, size * P)
    m = positions.shape[0]
    if m < metric.dim + 1:
        y = memory.policy(space, best.position).ravel() + noise
        return np.minimum(np.maximum(y, -1.0), 1.0).reshape(size, P), "local"  # np.clip's bits
    # x: the candidates' raw outcomes, y: their policies, gathered by the fit's call.
    points, prim_ids, primitives = memory.entry_arrays(space)
    y = gathered_prediction(
        goal,
        points,
        memory.entry_starts(space, positions),
        prim_ids,
        primitives,
        positions,
        size,
        metric.lo,
        metric.width,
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
    """Goal-directed procedure optimization: ``(draft to refine, exploration)``.

    Local: the candidates are the procedures with the best procedure's spaces
    ``(space_a, space_b, ...)`` credited in the goal's space; ``x`` = their normalized outcome,
    ``y`` = their normalized refined ``(t1', t2', ...)``.

    Random or local follows docs/model.md, "Building blocks", for both strategies: ``d*`` is the
    ``dn`` of the best
    *entry* of the episodic memory for the goal (1 where the space has none), not of the best
    procedure; with no procedure reaching the goal's space there is nothing to optimize locally
    and the procedure is random.

    As in ``optimize_policy`` the draw comes first, and a search whose answer the draw leaves
    unread is not made (``d*``'s when the draw is random whatever ``d*``, the best procedure's
    when it is random), its index rebuilt only where the search would have."""
    u = rng.random()
    if _random_whatever_dstar(u, config):
        memory.index_if_due(space)
        random = True
    else:
        best_entry = memory.best(space, goal)
        random = _random_given(u, config, 1.0 if best_entry is None else best_entry.dn)
    best = None if random else procedures.best(space, goal)
    if best is None:
        if random:
            procedures.index_if_due(space)
        return random_procedure(rng, memory, config.procedure_arity), "random"
    spaces = best.spaces
    metric = memory.metric(space)
    layout = procedures.layout(spaces)
    dists, x, ids = procedures.knn(space, goal, config.neighbours, spaces)
    # Drawn before the fit, which draws nothing: the stream is that of drawing it after.
    noise = rng.normal(0.0, config.local_noise, int(layout.lo.shape[0]))
    if ids.shape[0] < metric.dim + 1:
        y = procedures.subtasks(np.array([best.procedure]), spaces)[0] + noise
        y = np.minimum(np.maximum(y, 0.0), 1.0)  # np.clip's bits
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
    raw = layout.lo + y * layout.width  # each space's Metric.denormalize, side by side
    return ProcedureDraft(spaces, tuple(raw[a:b] for a, b in layout.cuts)), "local"
