"""Real processes for the fault tests: a uvicorn server on a loopback port, ``impb worker``s.

The server is ``uvicorn --factory server.app:app_from_env`` in a process of its own (so it can be
SIGKILLed and started again on the same data directory and port); its settings come from the
``IMPB_*`` environment. Workers are ``python -m worker.cli worker`` processes. Every process is
registered with a ``Procs`` and killed at the end of its test.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sqlite3
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx

from bench import loopback
from tests.helpers.worker_with import impb_command

ROOT = Path(__file__).resolve().parents[2]
SMALL_EVAL = {"early": [0, 10, 50, 100], "every": 50, "analysis_goals": 100}
# How long a server may take to answer after its start before the test gives up: a bound, not a
# verdict on speed; generous because the suite's xdist processes start servers side by side.
START_TIMEOUT = 120.0


def wait_for(cond: Callable[[], Any], timeout: float, what: str, every: float = 0.05) -> Any:
    """Poll ``cond`` until it returns something truthy (returned), at most ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while True:
        got = cond()
        if got:
            return got
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(every)


def integrity_check(path: Path) -> str:
    con = sqlite3.connect(path)
    try:
        return str(con.execute("PRAGMA integrity_check").fetchone()[0])
    finally:
        con.close()


@dataclass
class ServerProc:
    """One uvicorn server process over ``data_dir``; ``start`` again after ``kill`` reuses both
    the data directory and the port."""

    data_dir: Path
    port: int
    env: dict[str, str]
    log: Path
    proc: subprocess.Popen[bytes] | None = None
    token: str = ""
    starts: int = 0

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self, timeout: float = START_TIMEOUT) -> ServerProc:
        self.proc = loopback.start_server(self.port, self.data_dir, self.log, env=self.env)
        self.starts += 1
        self.token = loopback.wait_serving(self.url, self.proc, self.data_dir, self.log, timeout)
        return self

    def kill(self) -> None:
        """SIGKILL: no shutdown handler, no flush, no goodbye."""
        assert self.proc is not None
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=10)

    def api(self, token: str | None = None) -> httpx.Client:
        return httpx.Client(
            base_url=self.url,
            headers={"Authorization": f"Bearer {token or self.token}"},
            timeout=30,
        )


@dataclass
class Procs:
    """Starts servers and workers for one test and kills whatever is left at its end."""

    tmp: Path
    started: list[subprocess.Popen[bytes]] = field(default_factory=list)
    servers: list[ServerProc] = field(default_factory=list)

    def server(self, data_dir: Path | None = None, **env: Any) -> ServerProc:
        data_dir = data_dir or self.tmp / "data"
        data_dir.mkdir(parents=True, exist_ok=True)
        srv = ServerProc(
            data_dir=data_dir,
            port=loopback.free_port(),
            env={k: str(v) for k, v in env.items()},
            log=self.tmp / f"server{len(self.servers)}.log",
        )
        self.servers.append(srv)
        return srv.start()

    def worker(
        self,
        url: str,
        token: str,
        name: str,
        *args: str,
        env: dict[str, str] | None = None,
        run_fn: str | None = None,
    ) -> subprocess.Popen[bytes]:
        """An ``impb worker`` process; ``run_fn`` (``MODULE:FUNCTION``): it runs that instead of
        the runner (``tests.helpers.worker_with``)."""
        out = open(self.tmp / f"{name}.log", "ab")  # noqa: SIM115 - the process owns it
        proc = subprocess.Popen(
            [
                *impb_command(run_fn),
                "worker",
                "--server",
                url,
                "--name",
                name,
                *args,
            ],
            cwd=ROOT,
            env={**os.environ, "IMPB_TOKEN": token, "OMP_NUM_THREADS": "1", **(env or {})},
            stdout=out,
            stderr=subprocess.STDOUT,
        )
        out.close()
        self.started.append(proc)
        return proc

    def worker_log(self, name: str) -> str:
        path = self.tmp / f"{name}.log"
        return path.read_text() if path.exists() else ""

    def logs(self) -> str:
        return "\n".join(
            f"--- {p.name}\n{p.read_text()[-4000:]}" for p in sorted(self.tmp.glob("*.log"))
        )

    def close(self) -> None:
        for p in self.started:
            if p.poll() is None:
                with_cont(p)
                p.kill()
            p.wait(timeout=10)
        for srv in self.servers:
            if srv.proc is not None and srv.proc.poll() is None:
                srv.proc.kill()
                srv.proc.wait(timeout=10)


def with_cont(p: subprocess.Popen[bytes]) -> None:
    """A stopped (SIGSTOP) process is resumed first so that it can be killed and reaped."""
    with contextlib.suppress(ProcessLookupError):
        os.kill(p.pid, signal.SIGCONT)


def run_of(api: httpx.Client, run_id: int) -> dict[str, Any]:
    r = api.get(f"/api/runs/{run_id}")
    r.raise_for_status()
    return r.json()
