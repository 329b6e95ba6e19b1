"""The four learners of the paper: RandomPolicy, SAGG-RIAC, Random-PB and IM-PB.

A learner is one run. ``produce()`` plans a policy (the algorithm's part) and returns it as a
``Plan`` (with the goal, strategy, exploration and procedure it came from); the caller executes
it in a world (``worker.runner``); ``perceive(plan, execution)`` stores it (episodic and
procedural memory), updates the interest model if it has one, and returns the iteration's
``EpisodeRecord`` (explauto's ``produce`` / ``env.update`` / ``perceive``). ``step()`` does the
three with the learner's own world (tests, benchmarks).

Following scikit-learn, the constructor only stores the settings; ``reset()`` (called by
``make_learner`` and by the first ``produce``) builds the state, every piece of it named with a
trailing underscore, and all randomness comes from ``rng_``, one ``numpy.random.Generator``
seeded with the run's seed.

Choices where the spec is silent:
- ``EpisodeRecord.iteration`` is 1-based: the number of iterations done once it is executed.
- Records: RandomPolicy and Random-PB's random policies have strategy ``"random"`` and no mode,
  goal or exploration; Random-PB's procedures have strategy ``"procedure"``, exploration
  ``"random"`` and no goal. SAGG-RIAC and IM-PB record the mode, goal space, goal (raw units),
  strategy and exploration they used.
- With an empty memory (iteration 1) no procedure can be refined: Random-PB then executes a
  random policy, and IM-PB runs the policy strategy instead (which, with nothing in memory,
  explores randomly) and records and credits that strategy.
- Novelty of a reached outcome uses the *final* record by default (``credit = "final"``): a
  space reached by an earlier record only (the pen broken later) adds no outcome point; with
  ``"every"`` each distinct outcome of the episode does (``worker.learners.credit``). A goal's
  distance ``d_att`` (``sgim-acts``) and ``D_after`` (``memory``) use every record of the
  episode either way (docs/progress.md).
- Procedures of ``procedure_arity`` subtasks and nested down to ``procedure_depth`` levels
  (docs/model.md, "Procedures of any depth and arity, and credit") record what the core
  procedure fields cannot hold as record fields (``worker.learners.procedure_fields``).
- ``D`` (distance to the nearest outcome) is capped at 1, the value for an empty space; it can
  never exceed 1 for outcomes inside the bounds anyway.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from worker.learners.attained import attained_distance
from worker.learners.config import LearnerConfig
from worker.learners.credit import credited, credited_rows
from worker.learners.factory import make_world
from worker.learners.interest_model import InterestModel
from worker.learners.memory import EpisodicMemory
from worker.learners.procedural_memory import ProceduralMemory
from worker.learners.procedure_fields import procedure_field_values, procedure_record_fields
from worker.learners.strategies import (
    ProcedureDraft,
    Refined,
    optimize_policy,
    optimize_procedure,
    random_policy,
    random_procedure,
    refine,
)
from worker.plugins.declarations import RecordField
from worker.protocol import EpisodeRecord, ProcedureRecord, Strategy
from worker.settings import RunSettings, run_shape
from worker.world import Execution, World


@dataclass(frozen=True, init=False)
class Plan:
    """What the algorithm decided for one iteration, before execution."""

    policy: np.ndarray
    strategy: Strategy
    mode: int | None = None
    goal_space: int | None = None
    goal: np.ndarray | None = None  # raw units
    goal_normalized: np.ndarray | None = None
    exploration: str | None = None
    draft: ProcedureDraft | None = None
    refined: Refined | None = None

    def __init__(
        self,
        policy: np.ndarray,
        strategy: Strategy,
        mode: int | None = None,
        goal_space: int | None = None,
        goal: np.ndarray | None = None,
        goal_normalized: np.ndarray | None = None,
        exploration: str | None = None,
        draft: ProcedureDraft | None = None,
        refined: Refined | None = None,
    ) -> None:
        # Written into the instance's dict directly, as EpisodeRecord's (a plan an iteration).
        d = self.__dict__
        d["policy"] = policy
        d["strategy"] = strategy
        d["mode"] = mode
        d["goal_space"] = goal_space
        d["goal"] = goal
        d["goal_normalized"] = goal_normalized
        d["exploration"] = exploration
        d["draft"] = draft
        d["refined"] = refined

    def record(
        self,
        iteration: int,
        outcomes: np.ndarray,
        fields: tuple[RecordField, ...] = (),
    ) -> EpisodeRecord:
        """The iteration's record; ``fields``: the learner's procedure record fields."""
        procedure = None
        d, r = self.draft, self.refined
        if d is not None and r is not None:
            spaces, targets, refined = d.spaces, d.targets, r.refined
            procedure = ProcedureRecord(
                spaces[0],
                spaces[1],
                tuple(targets[0].tolist()),
                tuple(targets[1].tolist()),
                tuple(refined[0].tolist()),
                tuple(refined[1].tolist()) if len(refined) > 1 else (),  # Refined.refined_b
            )
        goal = self.goal
        return EpisodeRecord(
            iteration,
            self.strategy,
            self.mode,
            self.goal_space,
            None if goal is None else tuple(goal.tolist()),
            self.exploration,  # type: ignore[arg-type]
            procedure,
            self.policy,
            outcomes,
            self._field_values(fields) if fields else {},
        )

    def _field_values(self, fields: tuple[RecordField, ...]) -> dict[str, np.ndarray]:
        d, r = self.draft, self.refined
        if d is None or r is None:
            return procedure_field_values(fields, None, None, None, None, 0)
        return procedure_field_values(fields, d.spaces, d.targets, r.refined, r.via, r.depth)


class Learner:
    """One run of one algorithm; subclasses define ``_plan``."""

    algorithm: ClassVar[str] = ""
    # The strategies its interest model chooses among (a subset of a record's), () for none.
    strategies: ClassVar[tuple[Strategy, ...]] = ()
    # Whether it executes procedures (then it reads their depth and arity).
    procedural: ClassVar[bool] = False

    def __init__(self, settings: RunSettings, world: World | None = None) -> None:
        self.settings = settings
        self.world = world

    # -- state -----------------------------------------------------------------------------------

    def reset(self) -> Learner:
        """Build (or rebuild) the run's state from the settings: the same settings, the same run."""
        cfg = self.settings.learner
        self.config_: LearnerConfig = cfg
        self.world_ = self.world if self.world is not None else make_world(self.settings)
        shape = run_shape(self.settings)  # the run's world's, whatever its engine
        self.spaces_ = shape.spaces
        self.rng_ = np.random.default_rng(self.settings.seed)
        self.primitive_size_ = shape.policy.size
        nested = self.procedural and cfg.procedure_depth > 1
        self.arity_ = cfg.procedure_arity if self.procedural else 2
        self.memory_ = EpisodicMemory(
            self.spaces_, cfg.gamma, self.primitive_size_, track_origins=nested
        )
        self.procedures_ = ProceduralMemory(
            self.spaces_, cfg.gamma, arity=self.arity_, keep_targets=nested
        )
        self.fields_: tuple[RecordField, ...] = (
            procedure_record_fields(cfg, shape) if self.procedural else ()
        )
        # K(strategy) is the setting ``cost_<strategy>``, read for the strategies it chooses
        # among only: a learner without an interest model needs no cost in its settings.
        costs = [getattr(cfg, f"cost_{s}") for s in self.strategies]
        self.interest_: InterestModel | None = (
            InterestModel(self.spaces_, self.strategies, costs, cfg) if self.strategies else None
        )
        if self.interest_ is not None:  # its outcome points are the memory's rows
            self.interest_.attach([self.memory_.outcome_rows(i) for i in range(len(self.spaces_))])
        self.iteration_ = 0
        return self

    def _ensure(self) -> None:
        if not hasattr(self, "rng_"):
            self.reset()

    def state(self) -> dict[str, Any]:
        """Everything this learner is after its iterations so far, as a versioned dict of plain
        arrays and numbers (``worker.learners.learner_state``), for a checkpoint. Raises
        ``StateUnsupported`` for a subclass keeping attributes of its own."""
        from worker.learners.learner_state import learner_state

        return learner_state(self)

    def restore(self, state: dict[str, Any]) -> Learner:
        """Become the learner ``state()`` was taken of (this one's settings must be that run's):
        it then continues bit for bit as that one did. Raises ``StateRefused`` (and is left as
        after ``reset()``) for a state of another format, version, algorithm or run."""
        from worker.learners.learner_state import restore_learner

        restore_learner(self, state)
        return self

    # -- the loop --------------------------------------------------------------------------------

    def produce(self) -> Plan:
        """The next iteration's plan: the policy to execute and how it was chosen.

        Draws from ``rng_`` and queries the memories, learning nothing (``iteration_`` and the
        memories' content stay); the caller executes ``plan.policy`` in a world and hands the
        execution to ``perceive``.
        """
        self._ensure()
        return self._plan()

    def perceive(self, plan: Plan, execution: Execution) -> EpisodeRecord:
        """Learn from the execution of ``plan`` (the one ``produce`` returned last); its record."""
        self._learn(plan, execution)
        self.iteration_ += 1
        return plan.record(self.iteration_, execution.outcomes, self.fields_)

    def step(self) -> EpisodeRecord:
        """One iteration in the learner's own world: produce, execute, perceive."""
        plan = self.produce()
        return self.perceive(plan, self.world_.execute(plan.policy))

    def replay(self, record: EpisodeRecord) -> EpisodeRecord:
        """Relive the next iteration from its stored record, without executing the world.

        The plan is made again (the same random draws, the same memory queries, hence the same
        lazy index rebuilds and caches as the run had) and learnt with the record's outcomes,
        so after replaying a log the learner is in exactly the state of the run that wrote it.
        Raises ``ValueError`` when the plan is not the record's (another run's log).
        """
        plan = self.produce()
        outcomes = np.asarray(record.outcomes, dtype=float)
        mine = plan.record(self.iteration_ + 1, outcomes, self.fields_)
        if not (
            mine.iteration == record.iteration
            and mine.policy.shape == record.policy.shape
            and np.array_equal(mine.policy, record.policy)
            and (mine.strategy, mine.mode, mine.goal_space, mine.goal, mine.exploration)
            == (record.strategy, record.mode, record.goal_space, record.goal, record.exploration)
            and mine.procedure == record.procedure
            and _same_fields(mine.fields, record.fields)
        ):
            raise ValueError(f"replay: record {record.iteration} is not what this run planned")
        # A space's components are all NaN or none (worker.world), so its first one tells.
        reached = ~np.isnan(outcomes[:, [s.offset for s in self.spaces_]])
        self.perceive(plan, Execution(outcomes, reached))
        return mine

    def run(self, n: int) -> list[EpisodeRecord]:
        """``n`` more iterations."""
        return [self.step() for _ in range(n)]

    def regions(self) -> dict[str, Any]:
        """The interest model's leaves per space (``{}`` for a learner without one)."""
        self._ensure()
        return {} if self.interest_ is None else self.interest_.regions()

    # -- pieces ----------------------------------------------------------------------------------

    def _plan(self) -> Plan:
        raise NotImplementedError

    def _random_policy_plan(self) -> Plan:
        return Plan(random_policy(self.rng_, self.config_, self.primitive_size_), "random")

    def _procedure_plan(
        self,
        draft: ProcedureDraft,
        exploration: str,
        mode: int | None = None,
        goal_space: int | None = None,
        goal: np.ndarray | None = None,
        goal_normalized: np.ndarray | None = None,
    ) -> Plan:
        """``draft`` refined, as the plan to execute (its fields positional: no keyword dict
        built and unpacked an iteration)."""
        refined = refine(self.memory_, self.config_, draft, self.procedures_)
        return Plan(
            refined.policy,
            "procedure",
            mode,
            goal_space,
            goal,
            goal_normalized,
            exploration,
            draft,
            refined,
        )

    def _learn(self, plan: Plan, execution: Execution) -> None:
        memory = self.memory_
        outcomes, reached = execution.outcomes, execution.reached
        interest = self.interest_
        track = interest is not None and plan.goal_space is not None
        r, draft = plan.refined, plan.draft
        stored = r is not None and r.complete and draft is not None
        positions: list[int] = []  # "every": each point's place among its space's records
        points = (
            credited(outcomes, reached, self.spaces_, self.config_.credit, positions)
            if track or stored
            else []
        )
        if track:
            g = plan.goal_space
            assert g is not None and plan.goal is not None
            spaces = [i for i, _ in points]
            values = [v for _, v in points]
            if self.config_.progress == "memory":  # it needs D_before of the goal too
                d = memory.distance_list([g, *spaces], [plan.goal, *values])
                d_goal, d_before = d[0], d[1:]
            else:
                d_goal, d_before = 1.0, memory.distance_list(spaces, values)
        # Entry counts before the episode, for its credited points' rows in the memory ("final"
        # credits the last record reaching a space: the last row, known from the counts after).
        counts = memory.space_counts() if track and self.config_.credit == "every" else None
        memory.add(plan.policy, outcomes, reached, len(self.procedures_) if stored else -1)
        if stored:
            assert r is not None and draft is not None
            self.procedures_.add(
                draft.spaces, r.refined, points, plan.policy.shape[0], targets=draft.targets
            )
        if not track:
            return
        assert interest is not None and g is not None and plan.goal_normalized is not None
        assert plan.goal is not None
        s = self.strategies.index(plan.strategy)
        # d_att: the least dn to the goal over the episode's records reaching its space.
        d_att = attained_distance(
            outcomes, reached, g, self.spaces_[g].offset, plan.goal, memory.metric(g)
        )
        # memory: D_before - D_after, never negative; sgim-acts: the attempt's competence.
        value = d_goal - min(d_goal, d_att) if self.config_.progress == "memory" else -d_att
        after = memory.space_counts()  # "final": each point is its space's last row
        rows = credited_rows(points, positions, after if counts is None else counts, after)
        interest.add_episode(g, plan.goal_normalized, value, s, points, d_before, rows)


class RandomPolicy(Learner):
    """Baseline: a random policy every iteration."""

    algorithm = "RandomPolicy"

    def _plan(self) -> Plan:
        return self._random_policy_plan()


class RandomPB(Learner):
    """Random Procedure Babbling: a random policy or a random procedure, refined, half and half."""

    algorithm = "Random-PB"
    procedural = True

    def _plan(self) -> Plan:
        procedure = self.rng_.random() < self.config_.p_random_procedure
        if procedure and self.memory_.reaches_any():
            draft = random_procedure(self.rng_, self.memory_, self.arity_)
            return self._procedure_plan(draft, "random")
        return self._random_policy_plan()


class _GoalDriven(Learner):
    """Interest model choosing goal and strategy, then the strategy's optimization."""

    def _plan(self) -> Plan:
        assert self.interest_ is not None
        choice = self.interest_.choose(self.rng_)
        space, mode, normalized = choice.space, choice.mode, choice.goal
        goal = self.memory_.metric(space).denormalize(normalized)
        strategy = self.strategies[choice.strategy]
        # Plans made with positional fields: no keyword dict built and unpacked an iteration.
        if strategy == "procedure" and self.memory_.reaches_any():
            draft, exploration = optimize_procedure(
                self.rng_, self.config_, self.memory_, self.procedures_, space, goal
            )
            return self._procedure_plan(draft, exploration, mode, space, goal, normalized)
        policy, exploration = optimize_policy(self.rng_, self.config_, self.memory_, space, goal)
        return Plan(policy, "policy", mode, space, goal, normalized, exploration)


class SaggRiac(_GoalDriven):
    """SAGG-RIAC (Baranes & Oudeyer 2010): the interest model with the policy strategy only."""

    algorithm = "SAGG-RIAC"
    strategies = ("policy",)


class IMPB(_GoalDriven):
    """IM-PB (the paper): the interest model with the policy and procedure strategies."""

    algorithm = "IM-PB"
    strategies = ("policy", "procedure")
    procedural = True


def _same_fields(a: Any, b: Any) -> bool:
    """Two records' field values alike (NaN equal to NaN, as stored)."""
    if sorted(a) != sorted(b):
        return False
    return all(np.array_equal(np.asarray(a[k]), np.asarray(b[k]), equal_nan=True) for k in a)


LEARNERS: dict[str, type[Learner]] = {
    cls.algorithm: cls for cls in (RandomPolicy, SaggRiac, RandomPB, IMPB)
}
