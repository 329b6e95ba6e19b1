"""The worker loop: claim a run, run it, heartbeat, upload its episode log in batches, report.

A compute node runs ``impb worker --server URL --token TOKEN``; it needs only HTTP(S) to the
server. While a run executes, a heartbeat thread renews the lease (with the latest progress) and
learns whether the run was cancelled; episode batches are uploaded in order with their sequence
numbers, buffered while the server is away and re-sent (the server stores a re-sent batch once).
Every call that fails because the server is away is retried with exponential backoff. SIGINT or
SIGTERM stops the current run and gives it back to the queue, so nothing is left ``running``.

Checkpoints: every ``checkpoint_every`` iterations (the runner's adaptive schedule) and when
stopped (SIGTERM: a batch system's preemption or time limit), the worker uploads its pending
batches, then the run's state (streamed) and then the checkpoint naming it; the server keeps the
stored log up to it. A later attempt (``Assignment.resume_from > 0``) downloads the checkpoint,
the kept log and the state, restores the state (or replays the log, no world execution, when
the state is missing or does not verify) and continues; a checkpoint that cannot be used (it
does not verify, another format version, or the log does not lead back to it) is discarded on
the server and the run given back to start over, said in the log. A state that is not stored
costs only the replay: the checkpoint is still uploaded.
"""

from __future__ import annotations

import argparse
import inspect
import logging
import os
import random
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from pydantic import ValidationError

from worker.checkpoint import (
    CHECKPOINT_COST_FACTOR,
    DEFAULT_CHECKPOINT_EVERY,
    Checkpoint,
    CheckpointError,
    CheckpointMismatch,
    Resume,
)
from worker.errors import one_line, one_line_validation
from worker.journal import parse_entries
from worker.protocol import EpisodeBatch
from worker.remote.client import (
    Assignment,
    AuthError,
    LeaseLost,
    ProtocolMismatch,
    RequestRejected,
    ServerUnavailable,
    WorkerBusy,
    WorkerClient,
)
from worker.remote.run_log import RunLog
from worker.settings import RunSettings

if TYPE_CHECKING:
    from worker.runner import RunOutput

log = logging.getLogger("impb.worker")
T = TypeVar("T")
RunFn = Callable[..., Any]  # worker.runner.run's signature


def default_run_fn(*args: Any, **kwargs: Any) -> Any:
    from worker.runner import run  # imported late: the learners load only when a run starts

    return run(*args, **kwargs)


@dataclass(frozen=True)
class AgentConfig:
    max_runs: int | None = None  # exit after this many runs
    idle_exit: float | None = None  # exit after this many seconds without a run
    poll: float = 2.0  # longest wait between claims while the queue is empty
    batch_size: int = 500  # records per upload
    max_pending: int = 50  # batches buffered while the server is away, then the run waits
    retry_for: float = 900.0  # give up a call (and the run's lease) after this long
    backoff_max: float = 30.0
    checkpoint_every: int = DEFAULT_CHECKPOINT_EVERY  # iterations between checkpoints; 0: none
    checkpoint_cost_factor: float = CHECKPOINT_COST_FACTOR  # worker.runner.run's


def backoff(limit: float, start: float = 0.5, rng: random.Random | None = None) -> Iterator[float]:
    """Exponential delays with jitter: 0.5, 1, 2, ... up to ``limit`` seconds.

    The jitter (which keeps a cluster's workers from retrying in step) has a generator of its
    own, never the global one: nothing here may shift another component's random stream.
    """
    rng = rng if rng is not None else random.Random()
    delay = start
    while True:
        yield delay * (0.5 + rng.random() / 2)
        delay = min(delay * 2, limit)


class _Abort(Exception):  # noqa: N818 - named as the HTTP condition
    """The run must stop now: its lease is gone or the worker is shutting down."""


class _Reported(Exception):  # noqa: N818 - a condition, not an error
    """The attempt's end is already reported to the server: nothing more to do with it."""


class _RunState:
    def __init__(self) -> None:
        self.stop = threading.Event()
        self.wake = threading.Event()  # something worth a heartbeat now: a phase, a curve point
        self.lost = False
        self.cancelled = False
        self.progress: dict[str, Any] = {}
        self.curves: dict[str, Any] | None = None  # the points so far
        self.curves_sent = 0  # points the server has
        self.lock = threading.Lock()
        self.log = RunLog()
        self.log_sent = -1  # the log version the server has

    def set_phase(self, phase: str) -> None:
        with self.lock:
            changed = self.progress.get("phase") != phase
            self.progress["phase"] = phase
            if phase != "iterating":
                self.progress["eta_seconds"] = None
        if changed:
            self.wake.set()


MIN_BEAT_GAP = 1.0  # seconds: the most often a phase change or a new curve point is sent


def failure_text(exc: BaseException) -> tuple[str, str]:
    """(kind, text) of a run's failure: one line saying why (``worker.errors.one_line``: the
    exception, its message and where), then the full traceback.

    A ``ValidationError`` is a settings error: the run's settings were refused by a model's
    checks, so running it again would fail again (the server does not re-queue it)."""
    if isinstance(exc, ValidationError):
        kind, line = "settings", one_line_validation("settings rejected", exc)
    else:
        kind, line = "error", one_line(exc)
    tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    return kind, f"{line}\n\n{tb}"


class Agent:
    """One worker process's loop; ``shutdown`` (an event) stops it cleanly from outside."""

    def __init__(
        self,
        client: WorkerClient,
        config: AgentConfig | None = None,
        run_fn: RunFn | None = None,
        shutdown: threading.Event | None = None,
    ) -> None:
        self.client = client
        self.config = config or AgentConfig()
        self.run_fn = run_fn or default_run_fn
        self.shutdown = shutdown or threading.Event()
        self.runs_done = 0

    # -- the loop ---------------------------------------------------------------------------
    def serve(self) -> int:
        """Claim and execute runs until told to stop; returns the process exit code."""
        cfg = self.config
        idle_since = time.monotonic()
        waits = backoff(cfg.backoff_max)
        poll_delay = 0.2
        while not self.shutdown.is_set():
            if cfg.max_runs is not None and self.runs_done >= cfg.max_runs:
                break
            try:
                assignment = self.client.claim()
                waits = backoff(cfg.backoff_max)
            except ServerUnavailable as exc:
                # Idle means "the server has no run for us": time spent waiting for a server
                # that is away does not count, or an outage would end a cluster's workers.
                idle_since = time.monotonic()
                delay = next(waits)
                log.warning("server unavailable (%s); retrying in %.1fs", exc, delay)
                self.shutdown.wait(delay)
                continue
            except AuthError as exc:
                log.error("the server refused the token: %s", exc)
                return 2
            except ProtocolMismatch as exc:  # retrying cannot help: this worker is out of date
                log.error("the server refused this worker's protocol version: %s", exc)
                print(f"impb worker: {exc}", file=sys.stderr)
                return 2
            except WorkerBusy as exc:  # an earlier run's report was lost: wait for its lease
                log.warning("%s; retrying in %.1fs", exc, cfg.poll)
                self.shutdown.wait(cfg.poll)
                continue
            except RequestRejected as exc:  # e.g. a worker name the server does not accept
                log.error("the server refused to give this worker a run: %s", exc)
                return 2
            if assignment is None:
                if self._idle_expired(idle_since):
                    log.info("idle for %ss: exiting", cfg.idle_exit)
                    break
                self.shutdown.wait(poll_delay)
                poll_delay = min(poll_delay * 1.5, cfg.poll)
                continue
            poll_delay = 0.2
            self.execute(assignment)
            self.runs_done += 1
            idle_since = time.monotonic()
        return 0

    def _idle_expired(self, since: float) -> bool:
        idle = self.config.idle_exit
        return idle is not None and time.monotonic() - since >= idle

    # -- one run ----------------------------------------------------------------------------
    def execute(self, a: Assignment) -> None:
        """Run ``a`` to the end (complete), or fail it, or give it back on shutdown."""
        state = _RunState()
        with state.log:
            self._execute(a, state)

    def _execute(self, a: Assignment, state: _RunState) -> None:
        log.info(
            "run %s: claimed (attempt %s) by worker %s on %s",
            a.run_id,
            a.attempt,
            self.client.worker,
            self.client.host or "?",
        )
        settings = self._settings(a, state)
        if settings is None:
            return
        if a.resume_from:
            log.info("run %s: the server keeps iterations 1..%s", a.run_id, a.resume_from)
        beat = threading.Thread(
            target=self._heartbeats, args=(a, state), daemon=True, name=f"heartbeat-{a.run_id}"
        )
        beat.start()
        uploader = _Uploader(self, a, state)
        try:
            out = self._run(a, settings, state, uploader)
            self._hand_over(a, state, uploader, out)
        except _Reported:
            pass
        finally:
            state.stop.set()
            beat.join(timeout=5)

    def _settings(self, a: Assignment, state: _RunState) -> RunSettings | None:
        """The assignment's settings; None when they are invalid (the run is then failed)."""
        try:
            return RunSettings.model_validate(a.settings)
        except ValidationError as exc:
            kind, text = failure_text(exc)
            log.error("run %s: %s", a.run_id, text)
            self._send_log(a, state)
            self._report(lambda: self.client.fail(a, text, kind))
            return None

    def _run(
        self, a: Assignment, settings: RunSettings, state: _RunState, uploader: _Uploader
    ) -> RunOutput | None:
        """The run function's output; None when it was stopped (shutdown, lease lost, cancel).

        Raises ``_Reported`` when the attempt is already reported: failed, or given back to
        start over (a checkpoint that cannot be used).
        """
        extra = self._checkpoint_options(a, state, uploader)
        try:
            out: RunOutput | None = self.run_fn(
                settings,
                on_batch=uploader.add,
                on_progress=lambda p: self._progress(state, p, a.resume_from),
                should_stop=lambda: state.stop.is_set() or self.shutdown.is_set(),
                batch_size=self.config.batch_size,
                **extra,
            )
            return out
        except _Abort:
            return None
        except CheckpointMismatch as exc:
            self._start_over(a, str(exc))
            raise _Reported from None
        except Exception as exc:
            if not (state.lost or state.cancelled or self.shutdown.is_set()):
                kind, text = failure_text(exc)
                log.error("run %s failed: %s", a.run_id, text)
                self._send_curves(a, state)  # the points it made are kept with it
                self._send_log(a, state)
                self._report(lambda: self.client.fail(a, text, kind))
                raise _Reported from None
            return None

    def _checkpoint_options(
        self, a: Assignment, state: _RunState, uploader: _Uploader
    ) -> dict[str, Any]:
        """The run function's checkpoint arguments, with the resume of a resumed attempt ({}
        for a run function that takes none). Raises ``_Reported`` when the resume cannot be."""
        extra: dict[str, Any] = {}
        if _takes_checkpoints(self.run_fn):
            extra = {
                "checkpoint_every": self.config.checkpoint_every,
                "checkpoint_cost_factor": self.config.checkpoint_cost_factor,
            }
            extra["on_checkpoint"] = uploader.checkpoint
            if a.resume_from > 0:
                got = self._resume(a, uploader)
                if got is None:
                    raise _Reported
                extra["resume"] = got
                with state.lock:  # heartbeats during the replay: the kept progress
                    state.progress = {"iteration": a.resume_from}
        return extra

    def _hand_over(
        self, a: Assignment, state: _RunState, uploader: _Uploader, out: RunOutput | None
    ) -> None:
        """After the run function: report the run complete, or give it back, or let it go."""
        if state.lost or state.cancelled:
            log.info("run %s: %s", a.run_id, "cancelled" if state.cancelled else "lease lost")
            return
        if self.shutdown.is_set() or out is None or not out.complete:
            log.info("run %s: stopping, giving it back to the queue", a.run_id)
            self._report(lambda: self.client.release(a), patient=False)
            return
        state.set_phase("uploading")
        if not self._upload_rest(a, state, uploader):
            return
        log.info("run %s: %s records uploaded; reporting", a.run_id, out.iterations_done)
        self._send_log(a, state)
        self._report(
            lambda: self.client.complete(
                a,
                iterations_done=out.iterations_done,
                seconds=out.seconds,
                curves=out.curves,
                analysis=out.analysis,
                regions=out.regions,
            )
        )
        log.info("run %s: complete (%.1fs)", a.run_id, out.seconds)

    def _upload_rest(self, a: Assignment, state: _RunState, uploader: _Uploader) -> bool:
        """Wait for the last uploads; False when they stopped (the run then reported or let go)."""
        try:
            uploader.flush(block=True)
        except _Abort as exc:
            log.info("run %s: the last uploads stopped (%s)", a.run_id, exc)
            if self.shutdown.is_set() and not state.lost:
                self._report(lambda: self.client.release(a), patient=False)
            return False
        except RequestRejected as exc:  # the server refused a batch (409, 413, 422, ...)
            text = f"an upload was refused by the server: {exc}"
            log.error("run %s failed: %s", a.run_id, text)
            self._send_log(a, state)
            self._report(lambda: self.client.fail(a, text))
            return False
        return True

    def _resume(self, a: Assignment, uploader: _Uploader) -> Resume | None:
        """The checkpoint and kept log of a resumed attempt; None when they cannot be used
        (the run is then given back to start over)."""
        try:
            cp = Checkpoint.from_bytes(self._retry(lambda: self.client.download_checkpoint(a)))
            data, next_seq = self._retry(lambda: self.client.download_kept_log(a))
            batches = parse_entries(data)
            kept = sum(len(batch) for batch in batches)
        except (CheckpointError, ValueError) as exc:
            self._start_over(a, str(exc))
            return None
        except RequestRejected as exc:  # includes LeaseLost: nothing to give back then
            log.warning("run %s: cannot resume (%s)", a.run_id, exc)
            if not isinstance(exc, LeaseLost):
                self._start_over(a, str(exc))
            return None
        if cp.iteration != a.resume_from or kept != a.resume_from:
            self._start_over(
                a,
                f"checkpoint at {cp.iteration}, {kept} kept records, resume_from {a.resume_from}",
            )
            return None
        log.info("run %s: resuming from the checkpoint at iteration %s", a.run_id, cp.iteration)
        uploader.seq = next_seq if next_seq > 0 else len(batches)
        return Resume.of_batches(cp, batches, self._download_state(a, cp))

    def _download_state(self, a: Assignment, cp: Checkpoint) -> bytes | None:
        """The state the checkpoint names, or None (none, or it could not be fetched: logged,
        and the run replays its log instead)."""
        if cp.state_sha256 is None:
            return None
        try:
            data: bytes = self._retry(lambda: self.client.download_state(a))
        except (RequestRejected, ServerUnavailable) as exc:  # a lost lease shows at the next call
            log.warning("run %s: its state could not be fetched (%s)", a.run_id, exc)
            return None
        return data

    def _start_over(self, a: Assignment, why: str) -> None:
        log.warning(
            "run %s: checkpoint refused (%s): starting over from iteration 1", a.run_id, why
        )
        self._report(lambda: self.client.discard_checkpoint(a), patient=False)
        self._report(lambda: self.client.release(a), patient=False)

    def _progress(self, state: _RunState, p: Any, resume_from: int = 0) -> None:
        if int(p.iteration) < resume_from:  # recomputing the kept part: nothing new to report
            return
        rate = None if p.rate is None else max(0.0, float(p.rate))
        phase = getattr(p, "phase", "iterating")
        left = max(0, int(p.iterations) - int(p.iteration)) if hasattr(p, "iterations") else 0
        eta = left / rate if phase == "iterating" and rate and left else None
        curves = getattr(p, "curves", None)
        with state.lock:
            old_phase = state.progress.get("phase")
            state.progress = {
                "iteration": int(p.iteration),
                "rate": rate,
                "errors": None if p.errors is None else {k: float(v) for k, v in p.errors.items()},
                "global_error": None if p.global_error is None else float(p.global_error),
                "phase": phase,
                "eta_seconds": None if eta is None else min(float(eta), 1e9),
            }
            grew = curves is not None and len(curves.get("iterations", ())) > state.curves_sent
            if curves is not None:
                state.curves = curves
        if grew or phase != old_phase:
            state.wake.set()

    def _wait_beat(self, state: _RunState, interval: float, last: float) -> bool:
        """Wait until the next heartbeat is due (``interval``) or something new is worth one
        (at most every ``MIN_BEAT_GAP``); False once the run stops."""
        deadline = last + interval
        while not state.stop.is_set():
            now = time.monotonic()
            if now >= deadline or (state.wake.is_set() and now >= last + MIN_BEAT_GAP):
                state.wake.clear()
                return True
            state.stop.wait(min(0.1, max(0.0, deadline - now)))
        return False

    def _heartbeats(self, a: Assignment, state: _RunState) -> None:
        interval = max(0.2, min(a.lease_seconds / 3.0, 10.0))
        last = time.monotonic()
        while self._wait_beat(state, interval, last):
            last = time.monotonic()
            with state.lock:
                progress = dict(state.progress)
                curves = state.curves
                points = 0 if curves is None else len(curves.get("iterations", ()))
                if points > state.curves_sent:
                    progress["curves"] = curves
            try:
                answer = self.client.heartbeat(a, **progress)
            except ServerUnavailable as exc:
                log.warning("run %s: heartbeat failed (%s)", a.run_id, exc)
                continue
            except LeaseLost:
                state.lost = True
                state.stop.set()
                return
            except RequestRejected as exc:
                log.error("run %s: heartbeat rejected: %s", a.run_id, exc)
                continue
            if answer.cancelled:
                state.cancelled = True
                state.stop.set()
                return
            if "curves" in progress:
                state.curves_sent = points
            self._send_log(a, state, quiet=True)

    def _send_curves(self, a: Assignment, state: _RunState) -> None:
        """One last heartbeat carrying the curve points the server does not have yet."""
        with state.lock:
            progress = dict(state.progress)
            curves = state.curves
        if curves is None or len(curves.get("iterations", ())) <= state.curves_sent:
            return
        try:
            self._retry(lambda: self.client.heartbeat(a, **progress, curves=curves), patient=False)
        except (ServerUnavailable, RequestRejected) as exc:
            log.warning("run %s: its last curve points were not stored: %s", a.run_id, exc)

    def _send_log(self, a: Assignment, state: _RunState, quiet: bool = False) -> None:
        """Upload the run's log if it has new lines; a failure is not the run's (it is retried
        at the next heartbeat, or given up at the end)."""
        version = state.log.version
        if version == state.log_sent:
            return
        try:
            if quiet:
                self.client.put_log(a, state.log.text())
            else:
                self._retry(lambda: self.client.put_log(a, state.log.text()), patient=False)
            state.log_sent = version
        except LeaseLost:
            state.lost = True
            state.stop.set()
        except (ServerUnavailable, RequestRejected):
            pass  # logged nowhere: a line here would be a new line to send

    def _retry(self, call: Callable[[], T], patient: bool = True) -> T:
        """``call()``, retried with backoff while the server is away (``retry_for`` at most)."""
        deadline = time.monotonic() + (self.config.retry_for if patient else 10.0)
        waits = backoff(self.config.backoff_max)
        while True:
            try:
                return call()
            except ServerUnavailable as exc:
                delay = next(waits)
                if time.monotonic() + delay > deadline:
                    raise
                log.warning("server unavailable (%s); retrying in %.1fs", exc, delay)
                time.sleep(delay)

    def _report(self, call: Callable[[], Any], patient: bool = True) -> None:
        """A final report (complete, fail, release): lost leases and a gone server are logged."""
        try:
            self._retry(call, patient)
        except LeaseLost as exc:
            log.warning("report dropped, lease lost: %s", exc)
        except (ServerUnavailable, RequestRejected) as exc:
            log.error("report failed: %s", exc)


class _Uploader:
    """Uploads batches in order, each with its sequence number; buffers while the server is away.

    An attempt that resumes (``Assignment.resume_from``) numbers its uploads from the
    assignment's ``next_seq`` and sends only the iterations after ``resume_from``: a run that
    recomputes the kept iterations (it has no checkpoint) drops them, as the server has them."""

    def __init__(self, agent: Agent, a: Assignment, state: _RunState) -> None:
        self.agent = agent
        self.a = a
        self.state = state
        self.seq = a.next_seq
        self.pending: list[tuple[int, bytes]] = []

    def checkpoint(self, cp: Checkpoint) -> None:
        """Upload the batches it covers, then the checkpoint (a refused one is only logged:
        the run goes on, and a later checkpoint may be stored)."""
        self.flush(block=True)
        try:
            if cp.state is not None:
                self._upload_state(cp)
            self.agent._retry(lambda: self.agent.client.upload_checkpoint(self.a, cp.to_bytes()))
        except LeaseLost as exc:
            self.state.lost = True
            self.state.stop.set()
            raise _Abort(str(exc)) from exc
        except (RequestRejected, ServerUnavailable) as exc:
            log.warning("run %s: checkpoint %s not stored: %s", self.a.run_id, cp.iteration, exc)

    def _upload_state(self, cp: Checkpoint) -> None:
        """The state the checkpoint names, before it; one that is not stored is only logged
        (the checkpoint still is: a resume then replays the log)."""
        try:
            self.agent._retry(lambda: self.agent.client.upload_state(self.a, cp.state))
        except LeaseLost:
            raise
        except (RequestRejected, ServerUnavailable) as exc:
            log.warning(
                "run %s: state of checkpoint %s not stored: %s", self.a.run_id, cp.iteration, exc
            )

    def add(self, batch: EpisodeBatch) -> None:
        if len(batch) and int(batch.iteration[0]) <= self.a.resume_from:
            batch = batch.part(int(self.a.resume_from - batch.iteration[0]) + 1, len(batch))
        if len(batch) == 0:
            return
        self.pending.append((self.seq, batch.to_bytes()))
        self.seq += 1
        self.flush(block=len(self.pending) >= self.agent.config.max_pending)

    def flush(self, block: bool) -> None:
        cfg = self.agent.config
        waits = backoff(cfg.backoff_max)
        deadline = time.monotonic() + cfg.retry_for
        while self.pending:
            seq, data = self.pending[0]
            try:
                self.agent.client.upload(self.a, seq, data)
            except ServerUnavailable as exc:
                if not block:
                    return
                delay = next(waits)
                if time.monotonic() + delay > deadline:
                    raise _Abort(f"upload {seq}: server away too long") from exc
                log.warning("upload %s: server unavailable; retrying in %.1fs", seq, delay)
                if self.agent.shutdown.wait(delay):
                    raise _Abort("shutting down") from exc
                continue
            except LeaseLost as exc:
                self.state.lost = True
                self.state.stop.set()
                raise _Abort(str(exc)) from exc
            self.pending.pop(0)


# -- command line (its options: worker/cli/worker.py) -----------------------------------------
def _takes_checkpoints(fn: RunFn) -> bool:
    """Whether a run function takes the checkpoint arguments (test doubles may not)."""
    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False
    if "on_checkpoint" in params:
        return True
    return fn is default_run_fn or any(p.kind is p.VAR_KEYWORD for p in params.values())


def run_from_args(args: argparse.Namespace) -> int:
    if getattr(args, "token_file", None) and not args.token:
        try:
            args.token = Path(args.token_file).read_text().strip()
        except OSError as exc:
            print(f"impb worker: --token-file {args.token_file}: {exc.strerror}", file=sys.stderr)
            return 2
    if not args.server or not args.token:
        print(
            "impb worker: --server and --token (or IMPB_SERVER, IMPB_TOKEN) are needed",
            file=sys.stderr,
        )
        return 2
    if not logging.getLogger().handlers:
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
        logging.getLogger("httpx").setLevel(logging.WARNING)
    host = socket.gethostname()
    name = args.name or f"{host}-{os.getpid()}"
    shutdown = threading.Event()

    def _stop(signum: int, _frame: Any) -> None:
        log.info("signal %s: finishing up", signum)
        shutdown.set()

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    if getattr(args, "parent_pid", None):
        from worker.remote.parent_watch import exit_with_parent

        exit_with_parent(args.parent_pid, shutdown)
    config = AgentConfig(
        max_runs=args.max_runs,
        idle_exit=args.idle_exit,
        batch_size=args.batch_size,
        checkpoint_every=max(0, args.checkpoint_every),
        checkpoint_cost_factor=getattr(args, "checkpoint_cost_factor", CHECKPOINT_COST_FACTOR),
    )
    with WorkerClient(args.server, args.token, name, host=host) as client:
        return Agent(client, config, shutdown=shutdown).serve()
