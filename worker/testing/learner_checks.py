"""``check_learner``: what a learner plugin must satisfy for the lab to run, store, resume and
show its runs (docs/plugin-testing.md). Each check raises ``ConformanceError`` naming what
failed."""

from __future__ import annotations

import json
import random
import re
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel

from worker.plugins import LearnerDeclaration, RecordField, WorldDeclaration, WorldShape, registry
from worker.protocol import EXPLORATIONS, STRATEGIES, EpisodeBatch
from worker.settings import DEFAULT_WORLD, EvaluationConfig, RunSettings
from worker.testing.declaration_checks import check_identity
from worker.testing.errors import ConformanceError
from worker.testing.loading import load
from worker.testing.records import first_difference, same_value
from worker.testing.settings_checks import check_settings

ITERATIONS = 80  # each run of the checks; enough for the memories to answer goal-directed plans
REPLAYED = 50  # the replay check replays this many records, then runs on
COLOUR = re.compile(r"^#[0-9a-fA-F]{6}$")


def check_learner(
    declaration: LearnerDeclaration,
    world: WorldDeclaration | None = None,
    *,
    settings: BaseModel | None = None,
    seed: int = 0,
    iterations: int = ITERATIONS,
) -> None:
    """Check a learner's declaration and implementation in ``world`` (default: the installed
    ``arm``); ``ConformanceError`` (an ``AssertionError``) on the first failure.

    ``settings`` are the learner's (default: its model's defaults). Checked: the declaration's
    fields, its settings model (defaults validate, a bad value is refused at its field) and that
    ``reads`` names its settings and ``needs`` what the world offers; then, over ``iterations``
    produce/execute/perceive steps: nothing drawn from a global random state; the records'
    shapes and codes (the world's policy and outcome widths, goals in a space, strategies the
    declaration lists); the same seed gives the same records bit for bit and another seed
    others; a batch of the records survives the wire format; a fresh learner replaying the
    first records then runs on exactly as the run did; ``state()``/``restore()``, when the
    learner has them, round-trip; and, for an installed declaration, ``worker.runner.run``
    gives the same records as the steps.
    """
    name = check_declaration(declaration)
    world = world if world is not None else registry.world(DEFAULT_WORLD)
    learner_settings = (
        settings if settings is not None else check_settings(name, declaration.settings)
    )
    if not isinstance(learner_settings, declaration.settings):
        raise ConformanceError(
            name, "settings", f"the settings given are not a {declaration.settings.__name__}"
        )
    missing = sorted(declaration.needs - world.features)
    if missing:
        raise ConformanceError(
            name, "needs", f"world {world.name!r} does not offer {', '.join(missing)}"
        )
    bench = Bench.make(name, declaration, world, learner_settings, iterations)
    first = bench.watched(seed)
    check_records(bench, first)
    check_determinism(bench, seed, first)
    check_seeded(bench, seed, first)
    check_batch(bench, first)
    check_replay(bench, seed, first)
    check_state(bench, seed, first)
    check_runner(bench, seed, first)


def check_declaration(declaration: LearnerDeclaration) -> str:
    """The declaration's fields; the learner's name as the messages say it."""
    name = check_identity("learner", declaration)
    model = declaration.settings
    check_settings(name, model)
    for field in ("reads", "needs"):
        value = getattr(declaration, field)
        if not isinstance(value, frozenset) or not all(isinstance(v, str) for v in value):
            raise ConformanceError(name, field, f"must be a frozenset of strings, not {value!r}")
    unknown = sorted(declaration.reads - set(model.model_fields))
    if unknown:
        raise ConformanceError(
            name,
            "reads",
            f"{', '.join(map(repr, unknown))} is not a setting of {model.__name__} "
            f"(its settings: {', '.join(model.model_fields)})",
        )
    strategies = declaration.strategies
    if not strategies or not set(strategies) <= set(STRATEGIES):
        raise ConformanceError(
            name, "strategies", f"{strategies!r} must be some of {', '.join(STRATEGIES)}"
        )
    if not all(isinstance(f, RecordField) for f in declaration.record_fields):
        raise ConformanceError(name, "record_fields", "must be a tuple of RecordField")
    colour = declaration.colour
    if colour is not None and not COLOUR.match(colour):
        raise ConformanceError(name, "colour", f"{colour!r} is not None or '#rrggbb'")
    return name


@dataclass(frozen=True)
class Step:
    """One iteration as the checks saw it: the record and what the world gave for its plan."""

    record: Any
    executed: np.ndarray  # the policy handed to the world
    outcomes: np.ndarray  # what the world returned


@dataclass(frozen=True)
class Bench:
    """Makes learners and their world's engines, and runs them step by step."""

    name: str
    declaration: LearnerDeclaration
    world: WorldDeclaration
    learner_settings: BaseModel
    world_settings: BaseModel
    shape: WorldShape
    iterations: int
    learner_class: Any
    engine_factory: Any

    @classmethod
    def make(
        cls,
        name: str,
        declaration: LearnerDeclaration,
        world: WorldDeclaration,
        learner_settings: BaseModel,
        iterations: int,
    ) -> Bench:
        world_settings = world.settings()
        return cls(
            name=name,
            declaration=declaration,
            world=world,
            learner_settings=learner_settings,
            world_settings=world_settings,
            shape=world.shape(world_settings),
            iterations=iterations,
            learner_class=load(name, declaration.implementation),
            engine_factory=load(f"world {world.name!r}", world.implementation),
        )

    @property
    def installed(self) -> bool:
        """Whether the registry holds these very declarations (``RunSettings`` then validates
        them the way the server does)."""
        return (
            registry.learners().get(self.declaration.name) is self.declaration
            and registry.worlds().get(self.world.name) is self.world
        )

    def run_settings(self, seed: int, iterations: int | None = None) -> RunSettings:
        """The run's settings; small evaluation: the checks read the records, not the curves."""
        data: dict[str, Any] = {
            "algorithm": self.declaration.name,
            "world_name": self.world.name,
            "seed": seed,
            "iterations": iterations or self.iterations,
            "learner": self.learner_settings,
            "world": self.world_settings,
            "evaluation": {
                "early": [0],
                "every": iterations or self.iterations,
                "analysis_goals": 50,
                "analysis_spaces": list(self.world.analysis_spaces),
            },
        }
        if self.installed:
            return RunSettings.model_validate(data)
        # Not installed (a plugin under test before its entry point exists): the plugin's own
        # models validated its sections; the registry cannot be asked about it.
        data["evaluation"] = EvaluationConfig.model_validate(data["evaluation"])
        return RunSettings.model_construct(**data)

    def learner(self, seed: int) -> Any:
        learner = self.learner_class(self.run_settings(seed), self.engine())
        learner.reset()
        return learner

    def engine(self) -> Any:
        return self.engine_factory(self.world_settings)

    def steps(self, learner: Any, n: int) -> list[Step]:
        """``n`` iterations, produce / execute / perceive, as ``worker.runner.step`` does."""
        engine = self.engine()
        out = []
        for _ in range(n):
            plan = learner.produce()
            executed = np.array(plan.policy, copy=True)
            problem = policy_problem(self.shape, executed)
            if problem is not None:
                done = getattr(learner, "iteration_", "?")
                raise ConformanceError(self.name, "produce", f"after {done} iterations: {problem}")
            execution = engine.execute(plan.policy)
            record = learner.perceive(plan, execution)
            out.append(Step(record, executed, np.array(execution.outcomes, copy=True)))
        return out

    def records(self, seed: int, n: int | None = None) -> list[Any]:
        return [s.record for s in self.steps(self.learner(seed), n or self.iterations)]

    def watched(self, seed: int) -> list[Step]:
        """A run during which numpy's and Python's global random states must not move."""
        before_np, before_py = np.random.get_state(), random.getstate()
        learner = self.learner(seed)
        steps = self.steps(learner, self.iterations)
        after_np, after_py = np.random.get_state(), random.getstate()
        if not same_value(tuple(before_np), tuple(after_np)) or before_py != after_py:
            which = "numpy's (np.random.*)" if before_py == after_py else "Python's (random.*)"
            raise ConformanceError(
                self.name,
                "global random state",
                f"the learner drew from {which} global generator: draw from one "
                "numpy.random.Generator seeded with settings.seed",
            )
        done = getattr(learner, "iteration_", None)
        if done != self.iterations:
            raise ConformanceError(
                self.name, "iteration_", f"is {done!r} after {self.iterations} iterations"
            )
        try:
            json.dumps(learner.regions())
        except (TypeError, ValueError) as exc:
            raise ConformanceError(self.name, "regions", f"not JSON-ready ({exc})") from exc
        return steps


def check_records(bench: Bench, steps: list[Step]) -> None:
    """Each record's shapes and codes against the world's shape and the declaration."""
    for k, step in enumerate(steps):
        problem = record_problem(bench, k + 1, step)
        if problem is not None:
            raise ConformanceError(bench.name, "records", f"record {k}: {problem}")


def record_problem(bench: Bench, iteration: int, step: Step) -> str | None:
    shape, r = bench.shape, step.record
    if r.iteration != iteration:
        return f"iteration {r.iteration}, expected {iteration} (1-based, one per perceive)"
    if not isinstance(r.policy, np.ndarray) or not same_value(r.policy, step.executed):
        return "its policy is not the one the world executed"
    n = step.executed.shape[0]
    if np.shape(r.outcomes) != (n, shape.total_dim):
        return f"outcomes of shape {np.shape(r.outcomes)}, expected ({n}, {shape.total_dim})"
    if not same_value(r.outcomes, step.outcomes):
        return (
            f"outcomes of shape {np.shape(r.outcomes)} are not the world's "
            f"{step.outcomes.shape} execution"
        )
    if r.strategy not in bench.declaration.strategies:
        return f"strategy {r.strategy!r} is not among the declared {bench.declaration.strategies}"
    if r.exploration is not None and r.exploration not in EXPLORATIONS:
        return f"exploration {r.exploration!r} is not None or one of {EXPLORATIONS}"
    if r.mode is not None and not 0 <= r.mode < 127:
        return f"mode {r.mode!r} is not None or 0..126"
    goal = goal_problem(shape, r.goal_space, r.goal)
    if goal is not None:
        return goal
    if r.procedure is not None:
        q = r.procedure
        for space, values in ((q.space_a, q.target_a), (q.space_b, q.target_b)):
            problem = goal_problem(shape, space, values)
            if problem is not None:
                return f"procedure: {problem}"
    return None


def policy_problem(shape: WorldShape, policy: Any) -> str | None:
    """What is wrong with a planned policy for the world's policy space, None if nothing."""
    p = shape.policy
    if not isinstance(policy, np.ndarray) or policy.ndim != 2 or policy.shape[1] != p.size:
        got = getattr(policy, "shape", type(policy).__name__)
        return f"a policy of shape {got}, expected (n, {p.size})"
    if not 1 <= policy.shape[0] <= p.max_size:
        return f"a policy of {policy.shape[0]} primitives, expected 1..{p.max_size}"
    if not np.isfinite(policy).all() or (policy < p.lo).any() or (policy > p.hi).any():
        return "policy parameters outside the policy space's bounds"
    return None


def goal_problem(shape: WorldShape, space: Any, goal: Any) -> str | None:
    if space is None:
        return None if goal is None else "a goal without a goal space"
    if not isinstance(space, int) or not 0 <= space < shape.n_spaces:
        return f"goal space {space!r} is not 0..{shape.n_spaces - 1}"
    dim = shape.spaces[space].dim
    if goal is None or len(goal) != dim or not np.isfinite(np.asarray(goal, dtype=float)).all():
        return f"goal {goal!r} is not {dim} finite numbers (space {shape.spaces[space].name!r})"
    return None


def check_determinism(bench: Bench, seed: int, first: list[Step]) -> None:
    again = bench.records(seed)
    where = first_difference([s.record for s in first], again)
    if where is not None:
        raise ConformanceError(
            bench.name,
            "determinism",
            f"two learners of the same settings and seed {seed} differ at {where}: every "
            "random draw must come from a generator seeded with settings.seed",
        )


def check_seeded(bench: Bench, seed: int, first: list[Step]) -> None:
    other = bench.records(seed + 1)
    if first_difference([s.record for s in first], other) is None:
        raise ConformanceError(
            bench.name,
            "seed",
            f"seeds {seed} and {seed + 1} gave the same {bench.iterations} records: the "
            "learner's generator must be seeded with settings.seed",
        )


def check_batch(bench: Bench, steps: list[Step]) -> None:
    """The records through ``EpisodeBatch`` bytes and back, as a worker uploads them."""
    records = [s.record for s in steps]
    try:
        back = EpisodeBatch.from_bytes(EpisodeBatch.from_records(records).to_bytes()).records()
    except (ValueError, TypeError, IndexError) as exc:
        raise ConformanceError(bench.name, "batch", f"the records do not pack ({exc})") from exc
    where = first_difference(records, back)
    if where is not None:
        raise ConformanceError(bench.name, "batch", f"a batch's round trip changes {where}")


def check_replay(bench: Bench, seed: int, first: list[Step]) -> None:
    """A fresh learner replaying the first records ends in the run's state: it relives each
    record exactly, then its next steps are the run's next records (a resumed run's guarantee,
    ``worker.checkpoint``)."""
    records = [s.record for s in first]
    k = min(REPLAYED, len(records) - 1)
    fresh = bench.learner(seed)
    for i, record in enumerate(records[:k]):
        try:
            mine = fresh.replay(record)
        except ValueError as exc:
            raise ConformanceError(
                bench.name, "replay", f"record {i} of its own run is refused ({exc})"
            ) from exc
        where = first_difference([record], [mine])
        if where is not None:
            raise ConformanceError(
                bench.name, "replay", f"replaying record {i} gives another record ({where})"
            )
    rest = [s.record for s in bench.steps(fresh, len(records) - k)]
    where = first_difference(records[k:], rest)
    if where is not None:
        raise ConformanceError(
            bench.name,
            "replay",
            f"after replaying {k} records the learner runs on differently from the run "
            f"(the next records differ at {where})",
        )


def check_state(bench: Bench, seed: int, first: list[Step]) -> None:
    """``restore(state())`` on a fresh learner gives the run's next records, both with the
    dict itself and through the bytes a checkpoint stores it as (``worker.state_container``:
    plain arrays and numbers only); the same run gives the same bytes."""
    from worker.learners.learner_state import StateUnsupported
    from worker.state_container import decode, encode

    probe = bench.learner(seed)
    if not (callable(getattr(probe, "state", None)) and callable(getattr(probe, "restore", None))):
        return
    records = [s.record for s in first]
    k = min(REPLAYED, len(records) - 1)
    bench.steps(probe, k)
    try:
        state = probe.state()
    except StateUnsupported:  # a subclass with state of its own: its runs resume by replay
        return
    try:
        data = encode(state).to_bytes()
    except TypeError as exc:
        raise ConformanceError(
            bench.name, "state", f"state() holds what a checkpoint cannot store ({exc})"
        ) from exc
    twin = bench.learner(seed)
    bench.steps(twin, k)
    if encode(twin.state()).to_bytes() != data:
        raise ConformanceError(
            bench.name, "state", "two runs of one seed give states of different bytes"
        )
    for how, given in (("state()", state), ("its bytes", decode(data))):
        fresh = bench.learner(seed)
        fresh.restore(given)
        rest = [s.record for s in bench.steps(fresh, len(records) - k)]
        where = first_difference(records[k:], rest)
        if where is not None:
            raise ConformanceError(
                bench.name,
                "state",
                f"a learner restored from {how} at iteration {k} runs on differently ({where})",
            )


def check_runner(bench: Bench, seed: int, first: list[Step]) -> None:
    """``worker.runner.run`` (evaluation, batches, analysis) gives the steps' records: installed
    declarations only, since the runner finds the learner through the registry."""
    if not bench.installed:
        return
    from worker import runner

    batches: list[EpisodeBatch] = []
    try:
        out = runner.run(bench.run_settings(seed), on_batch=batches.append, batch_size=32)
    except Exception as exc:  # whatever the learner's code raised inside the runner
        raise ConformanceError(
            bench.name, "runner", f"worker.runner.run failed ({type(exc).__name__}: {exc})"
        ) from exc
    where = first_difference([s.record for s in first], EpisodeBatch.concatenate(batches).records())
    if where is not None or not out.complete:
        raise ConformanceError(
            bench.name, "runner", f"worker.runner.run gave other records than the steps ({where})"
        )
