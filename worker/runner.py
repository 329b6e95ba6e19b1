"""Drives one run: learner steps, the evaluation schedule, batches of records, the analysis.

This is the one place that glues learners and evaluation together; ``impb run``, ``impb
reproduce`` and ``impb worker`` all call ``run``.

CONTRACT (fixed; the server and the worker loop are written against it):

    run(settings, *, on_batch=None, on_progress=None, should_stop=None, batch_size=500)
        -> RunOutput

- ``on_batch(batch: EpisodeBatch)`` is called with consecutive records, in order, at most
  ``batch_size`` at a time, and once more at the end with the rest.
- ``on_progress(progress: Progress)`` is called after every evaluation and at least every
  ``batch_size`` iterations, and when the phase changes (``evaluating`` the last point,
  ``analysing``); ``progress.curves`` is the curve points so far (the ``RunOutput.curves``
  format), so a worker can send the curves as they grow.
- ``should_stop()`` is polled between iterations; when it returns True the run stops early and
  ``RunOutput.complete`` is False.
- ``RunOutput.curves``, ``.analysis`` and ``.regions`` are JSON-ready dicts (formats below).

Checkpoints (``worker.checkpoint``): with ``checkpoint_every=k`` and ``on_checkpoint``, the run
flushes its pending records (``on_batch``) and then hands over a ``Checkpoint`` every ``k``
iterations and when ``should_stop`` stops it; the records it covers have all been passed to
``on_batch`` before. ``resume=Resume(checkpoint, records)`` replays those records through the
learner (no world execution), checks that it is back at the checkpoint (``CheckpointMismatch``
otherwise) and continues: ``on_batch`` then gets the records after the checkpoint only.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from worker.checkpoint import Checkpoint, LogHash, Resume
from worker.protocol import EpisodeBatch, EpisodeRecord
from worker.settings import RunSettings


@dataclass(frozen=True)
class Progress:
    """What a heartbeat carries."""

    iteration: int  # iterations done
    iterations: int  # iterations asked for
    rate: float  # iterations per second so far
    errors: dict[str, float] | None  # latest evaluation per space name, or None
    global_error: float | None  # latest global evaluation
    phase: str = "iterating"  # "iterating", "evaluating" (the last point), "analysing"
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
) -> RunOutput:
    """Execute one run to its end (or until ``should_stop``), see the module's contract.

    The analysis draws its goals from a generator of its own (seeded from the run's seed and a
    fixed tag) so that it never shifts the learner's random stream.
    """
    from worker.evaluation.analysis import analyse
    from worker.evaluation.curves import Curves, Evaluator
    from worker.learners.factory import make_learner
    from worker.world import World

    if batch_size < 1:
        raise ValueError("batch_size must be at least 1")
    if analysis_workers == 0 or analysis_workers < -1:  # checked now, not after the last step
        raise ValueError(f"analysis_workers must be -1 or at least 1, got {analysis_workers}")
    start = time.perf_counter()
    world = World(settings.world)
    learner = make_learner(settings, world)
    spaces = world.spaces
    names = [s.name for s in spaces]
    evaluator = Evaluator(spaces, settings.evaluation)
    curves = Curves(names)
    schedule = set(settings.evaluation.schedule(settings.iterations))
    folded = [0] * len(spaces)  # entries of each space already handed to the evaluator
    memory = learner.memory_
    pending: list[EpisodeRecord] = []
    latest: np.ndarray | None = None

    def evaluate(iteration: int) -> None:
        nonlocal latest
        for i in range(len(spaces)):
            outcomes = memory.space_outcomes(i)
            if len(outcomes) > folded[i]:
                evaluator.add(i, outcomes[folded[i] :])
                folded[i] = len(outcomes)
        latest = evaluator.evaluate()
        curves.append(iteration, latest)

    def report(done: int, phase: str = "iterating") -> None:
        if on_progress is None:
            return
        elapsed = time.perf_counter() - start
        errors = None if latest is None else dict(zip(names, map(float, latest), strict=True))
        on_progress(
            Progress(
                iteration=done,
                iterations=settings.iterations,
                rate=done / elapsed if elapsed > 0 else 0.0,
                errors=errors,
                global_error=None if latest is None else float(latest.mean()),
                phase=phase,
                curves=curves.to_dict(),
            )
        )

    log_hash = LogHash()

    def flush() -> None:
        if pending and (on_batch is not None or on_checkpoint is not None):
            batch = EpisodeBatch.from_records(pending)
            log_hash.add(batch.outcomes)  # one call per batch: the same stream as per record
            if on_batch is not None:
                on_batch(batch)
        pending.clear()

    replaying = resume_stream(settings, resume)
    resume_at = resume.checkpoint.iteration if resume is not None else 0

    def save(done: int) -> None:
        if on_checkpoint is not None and done > 0:
            flush()
            on_checkpoint(make_checkpoint(settings, done, learner.rng_, log_hash, curves))

    if 0 in schedule:
        evaluate(0)
        report(0)
    done = 0
    complete = True
    while done < settings.iterations:
        if done >= resume_at and should_stop is not None and should_stop():
            complete = False
            break
        if done >= resume_at:
            record = learner.step()
        else:
            record = replay_one(learner, replaying)
            log_hash.add(record.outcomes)
        done += 1
        evaluated = done in schedule
        if evaluated:
            if done == settings.iterations:
                report(done, "evaluating")
            evaluate(done)
        if done <= resume_at:
            if done == resume_at:
                check_resumed(resume, learner.rng_, log_hash, curves)
                report(done)
            continue
        pending.append(record)
        if checkpoint_every > 0 and done % checkpoint_every == 0 and done < settings.iterations:
            save(done)
            report(done)
        elif len(pending) >= batch_size:
            flush()
            report(done)
        elif evaluated:
            report(done)
    if not complete:
        save(done)  # on SIGTERM (should_stop): where a resumed attempt will start
    flush()
    if not complete and (not curves.iterations or curves.iterations[-1] != done):
        evaluate(done)  # a stopped run still says where it got to
    report(done)

    analysis: dict[str, Any] = {}
    ev = settings.evaluation
    if complete and ev.analysis_goals > 0:
        report(done, "analysing")
        arrays = {i: (memory.space_outcomes(i), memory.space_sizes(i)) for i in ev.analysis_spaces}

        def reading(gamma: float) -> dict[str, Any]:
            # Every reading draws the same goals: a generator of its own, seeded the same way.
            return analyse(
                arrays,
                spaces,
                gamma=gamma,
                n_goals=ev.analysis_goals,
                rng=np.random.default_rng([settings.seed, ANALYSIS_STREAM]),
                space_indices=ev.analysis_spaces,
                max_size=settings.learner.max_policy_size,
                workers=analysis_workers,
            )

        analysis = reading(settings.learner.gamma)
        further = analysis_readings(settings)
        if further:
            analysis["readings"] = [reading(g) for g in further]
    return RunOutput(
        complete=complete,
        iterations_done=done,
        seconds=time.perf_counter() - start,
        curves=curves.to_dict(),
        analysis=analysis,
        regions=learner.regions(),
    )


ANALYSIS_STREAM = 0x0A11  # tags the analysis' generator apart from the learner's


def analysis_readings(settings: RunSettings) -> list[float]:
    """The gammas of the analysis' further readings (``evaluation.analysis_gammas``), in order,
    without the run's own ``learner.gamma`` and without repeats (docs/model.md, "Policy size
    per task")."""
    out: list[float] = []
    for g in settings.evaluation.analysis_gammas:
        if float(g) != float(settings.learner.gamma) and float(g) not in out:
            out.append(float(g))
    return out


def make_checkpoint(
    settings: RunSettings, done: int, rng: np.random.Generator, log_hash: LogHash, curves: Any
) -> Checkpoint:
    from worker.checkpoint import rng_state_to_json, settings_digest

    return Checkpoint(
        settings_sha256=settings_digest(settings),
        iteration=done,
        rng=rng_state_to_json(rng.bit_generator.state),
        log_sha256=log_hash.hexdigest(),
        curves=curves.to_dict(),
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
        return learner.replay(next(records))
    except CheckpointMismatch:
        raise
    except ValueError as exc:
        raise CheckpointMismatch(str(exc)) from None
