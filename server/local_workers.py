"""The local workers of ``impb serve``: worker-scope token, replaced when they die, ended with it.

- They get a worker-scope token made for this start (never the admin token), revoked when
  ``impb serve`` stops cleanly.
- A worker that dies (a crash, an OOM kill, SIGKILL) is reaped at the next check (no zombie), its
  run's lease is ended at once (the run is re-queued, the attempt counted, as a lost lease: the
  run may be what killed it), and it is started again under the same name, at most
  ``RestartPolicy.max_restarts`` times in ``window_seconds``; past that it is logged and given up.
- They end when the server ends, however it ends: each is started with ``--parent-pid`` (Linux's
  ``PR_SET_PDEATHSIG`` plus a watch of the parent pid, ``worker/remote/parent_watch.py``). Workers
  are started from the main thread only: the parent-death signal follows the forking thread.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import time
from collections import deque
from dataclasses import dataclass, field
from datetime import timedelta

from sqlalchemy import update

from server.db.models import Run
from server.db.session import Database, utcnow
from server.errors import ServiceError
from server.settings import RestartPolicy
from server.stores import queue
from server.stores.run_status import RunStatus

log = logging.getLogger("impb.server")

IMPB = (sys.executable, "-m", "worker.cli")
"""The ``impb`` command a local worker runs (``impb worker`` in this Python, as
``worker.remote.slurm.ArraySpec.impb`` for a Slurm task)."""


@dataclass
class _Slot:
    name: str
    proc: subprocess.Popen[bytes] | _Failed | None = None
    restarts: deque[float] = field(default_factory=deque)
    given_up: bool = False


def end_leases_of(db: Database, names: list[str]) -> int:
    """The runs held by ``names`` (workers known dead) lose their lease now, not a lease later."""
    with db.transaction() as s:
        s.execute(
            update(Run)
            .where(Run.status == RunStatus.RUNNING, Run.worker.in_(names))
            .values(lease_expires_at=utcnow() - timedelta(seconds=1))
            .execution_options(synchronize_session=False)
        )
    return queue.reap(db)


class LocalWorkers:
    """``impb worker`` processes of one ``impb serve``, supervised from its main thread."""

    def __init__(
        self,
        db: Database,
        url: str,
        token: str,
        names: list[str],
        policy: RestartPolicy | None = None,
        extra_args: tuple[str, ...] = (),
    ) -> None:
        self.db = db
        self.url = url
        self.token = token
        self.policy = policy or RestartPolicy()
        self.extra_args = extra_args
        self.slots = [_Slot(n) for n in names]

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.slots]

    def _spawn(self, slot: _Slot) -> None:
        cmd = [*IMPB, "worker", "--server", self.url]
        cmd += ["--name", slot.name, "--parent-pid", str(os.getpid()), *self.extra_args]
        slot.proc = subprocess.Popen(
            cmd,
            env={**os.environ, "IMPB_TOKEN": self.token},
            start_new_session=True,  # Ctrl-C reaches us; we stop the workers in order
        )

    def start(self) -> None:
        for slot in self.slots:
            self._spawn(slot)

    def check(self) -> None:
        """Reap dead workers, end their leases, and start them again within the policy."""
        dead = [s for s in self.slots if s.proc is not None and s.proc.poll() is not None]
        if not dead:
            return
        try:
            end_leases_of(self.db, [s.name for s in dead])
        except ServiceError as exc:  # the lease then ends on its own
            log.warning("local workers: could not re-queue their runs: %s", exc.message)
        now = time.monotonic()
        for slot in dead:
            code = slot.proc.returncode if slot.proc is not None else None
            slot.proc = None
            while slot.restarts and now - slot.restarts[0] > self.policy.window_seconds:
                slot.restarts.popleft()
            if len(slot.restarts) >= self.policy.max_restarts:
                slot.given_up = True
                print(
                    f"impb: local worker {slot.name} exited ({_how(code)}) after "
                    f"{len(slot.restarts)} restarts in {self.policy.window_seconds:.0f} s: "
                    "giving up on it",
                    file=sys.stderr,
                    flush=True,
                )
                continue
            slot.restarts.append(now)
            print(
                f"impb: local worker {slot.name} exited ({_how(code)}): starting it again",
                file=sys.stderr,
                flush=True,
            )
            try:
                self._spawn(slot)
            except OSError as exc:  # no memory or pids left to fork: counted, tried next round
                print(f"impb: cannot start {slot.name}: {exc}", file=sys.stderr, flush=True)
                slot.proc = _Failed()

    def stop(self, grace: float) -> None:
        """SIGTERM (each gives its run back), SIGKILL whatever is left after ``grace`` seconds."""
        procs = [s.proc for s in self.slots if isinstance(s.proc, subprocess.Popen)]
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + grace
        for p in procs:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


class _Failed:
    """A start that failed: looks like a process that exited at once, so the next check counts
    it against the restart bound and tries again."""

    returncode = 1

    def poll(self) -> int:
        return self.returncode


def _how(code: int | None) -> str:
    if code is None:
        return "unknown status"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"signal {-code}"
    return f"exit code {code}"
