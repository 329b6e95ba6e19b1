"""Drives one run: the learner's plans executed in the world, the evaluation schedule, batches
of records, checkpoints, the analysis (docs/architecture.md, "One run").

This is the one place that glues learners, world and evaluation together; ``impb run``, ``impb
reproduce`` and ``impb worker`` all call ``run``.

CONTRACT (fixed; the server and the worker loop are written against it):

    run(settings, *, on_batch=None, on_progress=None, should_stop=None, batch_size=500)
        -> RunOutput

- ``on_batch(batch: EpisodeBatch)`` is called with consecutive records, in order, at most
  ``batch_size`` at a time, and once more at the end with the rest.
- ``on_progress(progress: Progress)`` is called after every evaluation and at least every
  ``batch_size`` iterations, and when the phase changes (``evaluating`` the last point,
  ``analysing``); ``progress.curves`` is the curve points so far (the ``RunOutput.curves``
  format), so a worker can send the curves as they grow. A resumed run reports its replay too,
  every ``batch_size`` records, phase ``replaying``. ``progress.rate`` counts from the first
  executed iteration on (``worker.rate_clock``): compile time and replay are not in it.
- ``should_stop()`` is polled between iterations; when it returns True the run stops early and
  ``RunOutput.complete`` is False.
- ``RunOutput.curves``, ``.analysis`` and ``.regions`` are JSON-ready dicts (formats below).

Checkpoints (``worker.checkpoint``): with ``checkpoint_every=k`` and ``on_checkpoint``, the run
flushes its pending records (``on_batch``) and then hands over a ``Checkpoint`` (with the run's
state, ``Checkpoint.state``, when its learner has one) at multiples of ``k`` iterations, no
sooner than ``checkpoint_cost_factor`` times the last checkpoint's cost after it, and when
``should_stop`` stops it; the records it covers have all been passed to ``on_batch`` before.
``resume=Resume(checkpoint, records, state)`` restores the state (``worker.run_state``) or, when
there is none or it cannot be used (said in the ``worker.runner`` log), replays those records
through the learner (no world execution); either way it checks that it is back at the
checkpoint (``CheckpointMismatch`` otherwise) and continues: ``on_batch`` then gets the records
after the checkpoint only.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from worker.checkpoint import (
    CHECKPOINT_COST_FACTOR,
    Checkpoint,
    CheckpointError,
    CheckpointMismatch,
    LogHash,
    Resume,
)
from worker.protocol import BatchLayout, EpisodeBatch, EpisodeRecord, layout_of
from worker.rate_clock import RateClock
from worker.settings import RunSettings, learner_gamma, max_policy_size

if TYPE_CHECKING:  # imported when a run starts: importing the runner loads no learner
    from worker.evaluation.curves import Curves, Evaluator
    from worker.learners.algorithms import Learner
    from worker.world import World

log = logging.getLogger("worker.runner")
clock = time.perf_counter  # what the checkpoint schedule measures costs with (tests set another)


@dataclass(frozen=True)
class Progress:
    """What a heartbeat carries."""

    iteration: int  # iterations done
    iterations: int  # iterations asked for
    rate: float  # iterations per second since the warm-up (worker.rate_clock); 0.0: unknown
    errors: dict[str, float] | None  # latest evaluation per space name, or None
    global_error: float | None  # latest global evaluation
    # "iterating", "evaluating" (the last point), "analysing"; "replaying" while a resumed run
    # replays its log up to its checkpoint (``iteration`` below the checkpoint's)
    phase: str = "iterating"
    curves: dict[str, Any] | None = None  # the curve points so far (RunOutput.curves' format)


@dataclass
class RunOutput:
    """What a finished (or stopped) run hands over besides its episode batches.

    curves:   {"iterations": [int], "spaces": {"Omega0": [float], ...}, "global": [float]}
    analysis: {"gamma": float, "goals": int,
               "spaces": {"Omega0": {"sizes": [1..max], "counts": [int]}, ...},
               "readings": [{"gamma", "goals", "spaces"}, ...]}  ({} if none)
              at ``learner.gamma``; ``readings`` (absent if none, and in runs stored before
              it) holds the same goals read at each ``evaluation.analysis_gammas``
    regions:  {"Omega0": [{"lo": [..], "hi": [..], "points": int,
               "interest": {"policy": float, "procedure": float}}, ...], ...}  ({} if none)
    """

    complete: bool
    iterations_done: int
    seconds: float
    curves: dict[str, Any] = field(default_factory=dict)
    analysis: dict[str, Any] = field(default_factory=dict)
    regions: dict[str, Any] = field(default_factory=dict)


def run(
    settings: RunSettings,
    *,
    on_batch: Callable[[EpisodeBatch], None] | None = None,
    on_progress: Callable[[Progress], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    batch_size: int = 500,
    analysis_workers: int = 1,
    checkpoint_every: int = 0,
    on_checkpoint: Callable[[Checkpoint], None] | None = None,
    resume: Resume | None = None,
    checkpoint_cost_factor: float = CHECKPOINT_COST_FACTOR,
) -> RunOutput:
    """Execute one run to its end (or until ``should_stop``), see the module's contract.

    The analysis draws its goals from a generator of its own (seeded from the run's seed and a
    fixed tag) so that it never shifts the learner's random stream.
    """
    if batch_size < 1:
        raise ValueError("batch_size must be at least 1")
    if analysis_workers == 0 or analysis_workers < -1:  # checked now, not after the last step
        raise ValueError(f"analysis_workers must be -1 or at least 1, got {analysis_workers}")
    if checkpoint_cost_factor < 0:
        raise ValueError(f"checkpoint_cost_factor must be >= 0, got {checkpoint_cost_factor}")

    def start() -> _Run:
        return _Run.start(
            settings,
            Hooks(on_batch, on_progress, on_checkpoint),
            batch_size=batch_size,
            checkpoint_every=checkpoint_every,
            cost_factor=checkpoint_cost_factor,
        )

    state = start()
    replaying = resume_stream(settings, resume)
    restored = False
    if resume is not None:
        restored = state.restore(resume, replaying)
        if not restored:
            state = start()  # a refused state may have been restored in part
    if not restored:
        state.evaluate_start()
        if resume is not None:
            state.replay(replaying, resume)
    complete = state.iterate(should_stop)
    state.finish(complete)
    analysis = state.analyse(analysis_workers) if complete else {}
    return RunOutput(
        complete=complete,
        iterations_done=state.done,
        seconds=time.perf_counter() - state.started,
        curves=state.curves.to_dict(),
        analysis=analysis,
        regions=state.learner.regions(),
    )


def step(learner: Learner, world: World) -> EpisodeRecord:
    """One iteration: the learner produces a plan, the world executes it, the learner perceives.

    The learner never executes the world itself (docs/architecture.md, "One run").
    """
    plan = learner.produce()
    return learner.perceive(plan, world.execute(plan.policy))


@dataclass(frozen=True)
class Hooks:
    """The caller's callbacks (the module's contract); ``None``: not called."""

    on_batch: Callable[[EpisodeBatch], None] | None = None
    on_progress: Callable[[Progress], None] | None = None
    on_checkpoint: Callable[[Checkpoint], None] | None = None


@dataclass
class _Run:
    """The state of one run between iterations, and the steps ``run`` takes with it.

    ``done`` iterations are done (replayed or executed); ``pending`` holds the records not yet
    handed to ``on_batch``; ``folded[i]`` counts the entries of space ``i`` already handed to the
    evaluator; ``latest`` is the last evaluation (one error per space), ``None`` before the first.
    """

    settings: RunSettings
    hooks: Hooks
    batch_size: int
    checkpoint_every: int
    started: float
    world: World
    learner: Learner
    evaluator: Evaluator
    curves: Curves
    schedule: frozenset[int]
    folded: list[int]
    layout: BatchLayout  # the run's batches' widths and record fields (its world, its learner)
    cost_factor: float = CHECKPOINT_COST_FACTOR
    clock: Callable[[], float] = field(default_factory=lambda: clock)
    not_before: float = 0.0  # no periodic checkpoint before this ``clock()`` (the schedule)
    stateless: str | None = None  # why checkpoints carry no state (None: they do)
    log_hash: LogHash = field(default_factory=LogHash)
    rate_clock: RateClock = field(default_factory=RateClock)
    pending: list[EpisodeRecord] = field(default_factory=list)
    latest: np.ndarray | None = None
    done: int = 0

    @classmethod
    def start(
        cls,
        settings: RunSettings,
        hooks: Hooks,
        *,
        batch_size: int,
        checkpoint_every: int,
        cost_factor: float = CHECKPOINT_COST_FACTOR,
    ) -> _Run:
        """The world, the learner and the evaluation of a fresh run (the clock starts now)."""
        from worker.evaluation.curves import Curves, Evaluator
        from worker.learners.factory import make_learner, make_world
        from worker.settings import run_shape

        started = time.perf_counter()
        world = make_world(settings)
        learner = make_learner(settings, world)
        spaces = run_shape(settings).spaces
        return cls(
            settings=settings,
            hooks=hooks,
            batch_size=batch_size,
            checkpoint_every=checkpoint_every,
            started=started,
            world=world,
            learner=learner,
            evaluator=Evaluator(
                spaces,
                settings.evaluation,
                points=settings.world_plugin().benchmark(settings.world),
            ),
            curves=Curves([s.name for s in spaces]),
            schedule=frozenset(settings.evaluation.schedule(settings.iterations)),
            folded=[0] * len(spaces),
            layout=layout_of(settings),
            cost_factor=cost_factor,
        )

    # -- the phases, in order --------------------------------------------------------------------

    def evaluate_start(self) -> None:
        """The evaluation before the first iteration, when the schedule has one."""
        if 0 in self.schedule:
            self.evaluate(0)
            self.report(0)

    def restore(self, resume: Resume, records: Iterator[EpisodeRecord]) -> bool:
        """Restore the checkpoint's state (``worker.run_state``) and prove the place: the
        generator is the checkpoint's, and the kept log's hash too (``CheckpointMismatch``
        otherwise, as a replay would find). False, logged, when the state cannot be used (none,
        refused, not the checkpoint's, a learner without one): then the log is replayed."""
        cp = resume.checkpoint
        why = self._restore_state(resume)
        if why is not None:
            log.warning("state not used (%s): replaying the log to iteration %s", why, cp.iteration)
            return False
        if resume.batches is not None:
            self.hash_batches(resume.batches, cp.iteration)
        else:
            for _ in range(cp.iteration):  # the kept log, checked for order and length as read
                self.log_hash.add(next(records).outcomes)
        if self.log_hash.hexdigest() != cp.log_sha256:
            raise CheckpointMismatch(
                f"checkpoint at iteration {cp.iteration}: "
                "the stored log is not the checkpointed one"
            )
        from worker.evaluation.curves import Curves

        self.curves = Curves.from_dict(cp.curves)
        names = self.curves.space_names
        self.latest = np.array([self.curves.spaces[n][-1] for n in names]) if self.curves else None
        self.done = cp.iteration
        log.info("resumed at iteration %s by restoring its state", cp.iteration)
        self.report(self.done)
        return True

    def hash_batches(self, batches: tuple[EpisodeBatch, ...], upto: int) -> None:
        """Hash the first ``upto`` records of the kept log's batches (the byte stream the
        records' would give), checking that they are iterations 1..upto in order."""
        n = 0
        for batch in batches:
            if n == upto:
                break
            k = min(len(batch), upto - n)
            part = batch if k == len(batch) else batch.part(0, k)
            if not np.array_equal(part.iteration, np.arange(n + 1, n + k + 1)):
                raise CheckpointMismatch(f"stored log: records {n + 1}..{n + k} out of order")
            self.log_hash.add(part.outcomes)
            n += k
        if n < upto:
            raise CheckpointMismatch(f"stored log: {n} records, the checkpoint needs {upto}")

    def _restore_state(self, resume: Resume) -> str | None:
        """Restore the learner and the evaluator from the resume's state; why not, or None."""
        from worker import run_state
        from worker.checkpoint import rng_state_to_json

        cp, data = resume.checkpoint, resume.state
        if not run_state.has_state(self.learner):
            return "the learner has no state()/restore()"
        if cp.state_sha256 is None:
            return "the checkpoint names none"
        if data is None:
            return "none was found"
        if len(data) != cp.state_bytes:
            return f"{len(data)} bytes where the checkpoint names {cp.state_bytes}"
        try:
            folded = run_state.restore(data, cp.state_sha256, self.learner, self.evaluator)
        except CheckpointError as exc:
            return str(exc)
        if rng_state_to_json(self.learner.rng_.bit_generator.state) != cp.rng:
            return "its generator is not the checkpoint's"
        if getattr(self.learner, "iteration_", cp.iteration) != cp.iteration:
            return f"it is of iteration {self.learner.iteration_}, not {cp.iteration}"
        if len(folded) != len(self.folded):
            return "its evaluation has another number of spaces"
        self.folded = folded
        return None

    def replay(self, records: Iterator[EpisodeRecord], resume: Resume) -> None:
        """Replay the log up to the checkpoint (no world execution), then check the state."""
        resume_at = resume.checkpoint.iteration
        while self.done < resume_at:
            record = replay_one(self.learner, records)
            self.log_hash.add(record.outcomes)
            self.done += 1
            self.evaluate_if_scheduled()
            if self.done % self.batch_size == 0 and self.done < resume_at:
                self.report(self.done, "replaying")
        if resume_at > 0:
            check_resumed(resume, self.learner.rng_, self.log_hash, self.curves)
            self.report(self.done)

    def iterate(self, should_stop: Callable[[], bool] | None) -> bool:
        """Iterate to the run's end; False when ``should_stop`` stopped it first."""
        every, last = self.checkpoint_every, self.settings.iterations
        while self.done < last:
            if should_stop is not None and should_stop():
                return False
            self.pending.append(step(self.learner, self.world))
            self.done += 1
            done = self.done
            if not self.rate_clock.marked:  # the first step compiled the kernels: warm now
                self.rate_clock.mark(done)
            evaluated = self.evaluate_if_scheduled()
            if every > 0 and done % every == 0 and done < last and self.clock() >= self.not_before:
                self.save()
                self.report(done)
            elif len(self.pending) >= self.batch_size:
                self.flush()
                self.report(done)
            elif evaluated:
                self.report(done)
        return True

    def finish(self, complete: bool) -> None:
        """The last batch, checkpoint (a stopped run) and evaluation, and the last heartbeat."""
        if not complete:
            self.save()  # on SIGTERM (should_stop): where a resumed attempt will start
        self.flush()
        iterations = self.curves.iterations
        if not complete and (not iterations or iterations[-1] != self.done):
            self.evaluate(self.done)  # a stopped run still says where it got to
        self.report(self.done)

    def analyse(self, workers: int) -> dict[str, Any]:
        """The analysis of a complete run ({} when it asks for no goals, or its learner keeps
        no memory).

        What it reads of the learner is its ``memory_``, the contract every learner that wants
        an evaluation and an analysis keeps (the core's, a plugin's alike):
        ``memory_.space_outcomes(i)`` is an ``(k, dim_i)`` array of the outcomes reached in the
        world's space ``i`` (raw units, as the world packs them; in the order reached, only
        growing), and
        ``memory_.space_sizes(i)`` the ``(k,)`` sizes of the policies that reached them. A
        learner without ``memory_`` is neither evaluated nor analysed. The shape and spaces are
        the run's world's (``run_shape``); a learner without a ``gamma`` or
        ``max_policy_size`` setting is analysed at gamma 1 and its world's ``policy.max_size``
        (``learner_gamma``, ``max_policy_size``)."""
        from worker.evaluation.analysis import analyse_readings
        from worker.settings import run_shape

        settings, ev = self.settings, self.settings.evaluation
        memory = getattr(self.learner, "memory_", None)
        if ev.analysis_goals <= 0 or memory is None:
            return {}
        self.report(self.done, "analysing")
        arrays = {i: (memory.space_outcomes(i), memory.space_sizes(i)) for i in ev.analysis_spaces}

        # Every reading on the same goals, in one search per space (docs/model.md, "Policy size
        # per task"): the run's gamma first, at the top of the stored analysis, the others under
        # "readings".
        gammas = [learner_gamma(settings), *analysis_readings(settings)]
        readings = analyse_readings(
            arrays,
            run_shape(settings).spaces,
            gammas=gammas,
            n_goals=ev.analysis_goals,
            rng=np.random.default_rng([settings.seed, ANALYSIS_STREAM]),
            space_indices=ev.analysis_spaces,
            max_size=max_policy_size(settings),
            workers=workers,
        )
        analysis = readings[0]
        if len(readings) > 1:
            analysis["readings"] = readings[1:]
        return analysis

    # -- the evaluation schedule -----------------------------------------------------------------

    def evaluate_if_scheduled(self) -> bool:
        """Evaluate after iteration ``done`` when the schedule says so; whether it did."""
        done = self.done
        if done not in self.schedule:
            return False
        if done == self.settings.iterations:
            self.report(done, "evaluating")
        self.evaluate(done)
        return True

    def evaluate(self, iteration: int) -> None:
        """Hand the evaluator the memory's new outcomes (none from a learner without
        ``memory_``: see ``analyse``), evaluate, and append a curve point."""
        memory = getattr(self.learner, "memory_", None)
        for i in range(len(self.folded)):
            if memory is None:
                break
            outcomes = memory.space_outcomes(i)
            if len(outcomes) > self.folded[i]:
                self.evaluator.add(i, outcomes[self.folded[i] :])
                self.folded[i] = len(outcomes)
        self.latest = self.evaluator.evaluate()
        self.curves.append(iteration, self.latest)

    # -- what the caller gets: heartbeats, batches, checkpoints ----------------------------------

    def report(self, done: int, phase: str = "iterating") -> None:
        """A heartbeat (``on_progress``)."""
        on_progress = self.hooks.on_progress
        if on_progress is None:
            return
        latest, names = self.latest, self.curves.space_names
        errors = None if latest is None else dict(zip(names, map(float, latest), strict=True))
        on_progress(
            Progress(
                iteration=done,
                iterations=self.settings.iterations,
                rate=self.rate_clock.rate(done),
                errors=errors,
                global_error=None if latest is None else float(latest.mean()),
                phase=phase,
                curves=self.curves.to_dict(),
            )
        )

    def flush(self) -> None:
        """Hand the pending records over as one batch (``on_batch``), hashing them."""
        hooks = self.hooks
        if self.pending and (hooks.on_batch is not None or hooks.on_checkpoint is not None):
            batch = EpisodeBatch.from_records(self.pending, self.layout)
            self.log_hash.add(batch.outcomes)  # one call per batch: the same stream as per record
            if hooks.on_batch is not None:
                hooks.on_batch(batch)
        self.pending.clear()

    def save(self) -> None:
        """Flush, then hand over a checkpoint of iteration ``done`` with the run's state
        (``on_checkpoint``); the next periodic one comes no sooner than ``cost_factor`` times
        this one's cost after it (a checkpoint of megabytes then costs under 1/(1 + factor) of
        the run, whatever its length)."""
        on_checkpoint = self.hooks.on_checkpoint
        if on_checkpoint is None or self.done == 0:
            return
        began = self.clock()
        self.flush()
        cp = make_checkpoint(
            self.settings,
            self.done,
            self.learner.rng_,
            self.log_hash,
            self.curves,
            self.take_state(),
        )
        on_checkpoint(cp)
        ended = self.clock()
        self.not_before = ended + self.cost_factor * (ended - began)

    def take_state(self) -> Any:
        """The run's state (``worker.run_state``), or None for a learner without one (said
        once in the log: its run resumes by replaying)."""
        from worker import run_state

        if self.stateless is None and not run_state.has_state(self.learner):
            self.stateless = "the learner has no state()/restore()"
        if self.stateless is not None:
            return None
        try:
            return run_state.take(self.learner, self.evaluator, self.folded)
        except (NotImplementedError, TypeError, ValueError) as exc:  # StateUnsupported, ...
            self.stateless = f"{type(exc).__name__}: {exc}"
            log.warning("checkpoints without the learner's state (%s): a resume replays", exc)
            return None


ANALYSIS_STREAM = 0x0A11  # tags the analysis' generator apart from the learner's


def analysis_readings(settings: RunSettings) -> list[float]:
    """The gammas of the analysis' further readings (``evaluation.analysis_gammas``), in order,
    without the run's own ``learner.gamma`` and without repeats (docs/model.md, "Policy size
    per task")."""
    out: list[float] = []
    own = learner_gamma(settings)
    for g in settings.evaluation.analysis_gammas:
        if float(g) != own and float(g) not in out:
            out.append(float(g))
    return out


def make_checkpoint(
    settings: RunSettings,
    done: int,
    rng: np.random.Generator,
    log_hash: LogHash,
    curves: Any,
    state: Any = None,
) -> Checkpoint:
    """The checkpoint of iteration ``done``; ``state``: the run's ``Encoded`` state, or None."""
    from worker.checkpoint import rng_state_to_json, settings_digest

    return Checkpoint(
        settings_sha256=settings_digest(settings),
        iteration=done,
        rng=rng_state_to_json(rng.bit_generator.state),
        log_sha256=log_hash.hexdigest(),
        curves=curves.to_dict(),
        state_sha256=None if state is None else state.sha256,
        state_bytes=None if state is None else state.size,
        state=state,
    )


def resume_stream(settings: RunSettings, resume: Resume | None) -> Iterator[EpisodeRecord]:
    """The records to replay, refused up front when the checkpoint is another run's."""
    from worker.checkpoint import CheckpointMismatch, settings_digest

    if resume is None:
        return iter(())
    cp = resume.checkpoint
    if cp.settings_sha256 != settings_digest(settings):
        raise CheckpointMismatch("checkpoint: it belongs to a run with other settings")
    if cp.iteration >= settings.iterations:
        raise CheckpointMismatch(f"checkpoint: iteration {cp.iteration} is past the run's end")

    def records() -> Iterator[EpisodeRecord]:
        n = 0
        for record in resume.records:
            if n == cp.iteration:
                return
            n += 1
            if record.iteration != n:
                raise CheckpointMismatch(f"stored log: record {n} is iteration {record.iteration}")
            yield record
        raise CheckpointMismatch(f"stored log: {n} records, the checkpoint needs {cp.iteration}")

    return records()


def check_resumed(
    resume: Resume | None, rng: np.random.Generator, log_hash: LogHash, curves: Any
) -> None:
    from worker.checkpoint import verify_resume

    assert resume is not None
    verify_resume(resume.checkpoint, rng, log_hash, curves.to_dict())


def replay_one(learner: Any, records: Iterator[EpisodeRecord]) -> EpisodeRecord:
    from worker.checkpoint import CheckpointMismatch

    try:
        record: EpisodeRecord = learner.replay(next(records))
        return record
    except CheckpointMismatch:
        raise
    except ValueError as exc:
        raise CheckpointMismatch(str(exc)) from None
