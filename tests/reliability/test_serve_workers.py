"""``impb serve``'s local workers, with real processes: the server as a subprocess on a free
loopback port, its workers found in ``/proc``.

- They hold a worker-scope token made for this start (never the admin token); the printed login
  link carries a one-time code, not a token.
- A worker SIGKILLed is reaped (no zombie), its run re-queued at once (not a lease later), and
  it is started again, at most ``--worker-restarts`` times in 10 minutes, then given up.
- SIGKILL of the server ends its workers too (parent-death signal), so none is left working
  against the next server on that port.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import socket
import subprocess
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from bench import loopback
from server.app import open_database
from server.errors import Unauthorized
from server.settings import Settings
from server.stores.auth import authenticate, list_tokens, token_state
from tests.helpers import process_tree as pt
from tests.helpers.procs import ROOT, Procs, run_of, wait_for
from tests.helpers.worker_with import SYNTHETIC, impb_command

SLOW_SYNTH = "--batch-size 20"  # the local workers' arguments, with run_fn=SYNTHETIC


@dataclass
class Serve:
    proc: subprocess.Popen[bytes]
    url: str
    data_dir: Path
    log: Path

    @property
    def prefix(self) -> str:
        return f"{socket.gethostname()}-serve{self.proc.pid}-"

    def output(self) -> str:
        return self.log.read_text(errors="replace")

    def admin(self) -> httpx.Client:
        token = (self.data_dir / "token").read_text().strip()
        return httpx.Client(
            base_url=self.url, headers={"Authorization": f"Bearer {token}"}, timeout=30
        )

    def workers(self) -> dict[int, str]:
        return pt.workers_named(self.prefix)


def serve(
    procs: Procs,
    data_dir: Path,
    *args: str,
    port: int | None = None,
    delay: str = "0",
    run_fn: str | None = None,
) -> Serve:
    port = port or loopback.free_port()
    log = procs.tmp / f"serve-{port}-{len(procs.started)}.log"
    out = open(log, "ab")  # noqa: SIM115 - the process owns it
    cmd = [*impb_command(run_fn), "serve", "--data-dir", str(data_dir)]
    cmd += ["--port", str(port), *args]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "IMPB_SYNTHETIC_DELAY": delay}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT)
    out.close()
    procs.started.append(proc)
    s = Serve(proc, f"http://127.0.0.1:{port}", data_dir, log)
    wait_for(
        lambda: "Press Ctrl-C" in s.output() or proc.poll() is not None, 60, "impb serve to start"
    )
    assert proc.poll() is None, s.output()
    return s


def kill_leftovers(s: Serve) -> None:
    """Whatever a failed test leaves: no stray worker outlives it."""
    for pid in s.workers():
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)


def test_local_workers_get_a_worker_token_and_the_link_a_one_time_code(
    procs: Procs, tmp_path: Path
) -> None:
    s = serve(procs, tmp_path / "data", "--workers", "2")
    try:
        admin_token = (s.data_dir / "token").read_text().strip()
        assert admin_token not in s.output()  # the token file's token is never printed
        link = re.search(r"Open the dashboard: (\S+)", s.output()).group(1)  # type: ignore[union-attr]
        assert link.startswith(f"{s.url}/login?code=impbl_")
        with httpx.Client(timeout=30) as browser:
            assert browser.get(link).status_code == 303
            assert browser.get(link).status_code == 401  # once
        pids = wait_for(lambda: len(w := s.workers()) == 2 and w, 60, "two local workers")
        tokens = {pt.environ(pid)["IMPB_TOKEN"] for pid in pids}
        assert len(tokens) == 1 and admin_token not in tokens
        worker_token = tokens.pop()
        r = httpx.post(
            f"{s.url}/api/runs",
            json={"settings": {"algorithm": "RandomPolicy"}},
            headers={"Authorization": f"Bearer {worker_token}"},
        )
        assert r.status_code == 403 and "scope 'worker'" in r.json()["detail"]
        listed = [t for t in s.admin().get("/api/tokens").json() if t["scope"] == "worker"]
        assert len(listed) == 1 and listed[0]["name"].startswith("local workers of impb serve")
        # A clean stop ends the workers and revokes their token.
        s.proc.send_signal(signal.SIGTERM)
        assert s.proc.wait(timeout=60) == 0
        assert all(pt.gone(pid) for pid in pids)
        database = open_database(Settings(data_dir=s.data_dir))
        try:
            states = {t.name: token_state(t) for t in list_tokens(database)}
            with pytest.raises(Unauthorized, match="revoked"):
                authenticate(database, worker_token)  # it was the workers' token
        finally:
            database.dispose()
        assert states[listed[0]["name"]] == "revoked" and states["first"] == "active"
    finally:
        kill_leftovers(s)


def test_a_killed_local_worker_is_reaped_its_run_requeued_and_it_is_replaced(
    procs: Procs, tmp_path: Path
) -> None:
    # A lease far longer than the test: the run comes back because serve saw its worker die.
    s = serve(
        procs,
        tmp_path / "data",
        "--workers",
        "1",
        "--lease-seconds",
        "600",
        "--worker-args",
        SLOW_SYNTH,
        delay="0.02",
        run_fn=SYNTHETIC,
    )
    try:
        api = s.admin()
        body = {"settings": {"algorithm": "RandomPolicy", "seed": 4, "iterations": 200}}
        run_id = api.post("/api/runs", json=body).json()["id"]
        wait_for(lambda: run_of(api, run_id)["records"] >= 20, 60, "the worker's first uploads")
        ((victim, name),) = s.workers().items()
        os.kill(victim, signal.SIGKILL)
        wait_for(lambda: pt.gone(victim), 30, "the dead worker to be reaped (not a zombie)")
        new = wait_for(
            lambda: [p for p, n in s.workers().items() if n == name and p != victim],
            60,
            "a replacement under the same name",
        )
        assert "exited (killed by SIGKILL): starting it again" in s.output()
        wait_for(lambda: run_of(api, run_id)["status"] == "succeeded", 120, "the run to finish")
        final = run_of(api, run_id)
        assert final["attempts"] == 2 and final["worker"] == name and final["records"] == 200
        assert s.workers() == {new[0]: name}
    finally:
        kill_leftovers(s)


def test_a_local_worker_that_keeps_dying_is_given_up_after_the_bound(
    procs: Procs, tmp_path: Path
) -> None:
    s = serve(procs, tmp_path / "data", "--workers", "1", "--worker-restarts", "2")
    try:
        for _ in range(3):
            pid = next(iter(wait_for(s.workers, 60, "a local worker")))
            os.kill(pid, signal.SIGKILL)
            wait_for(lambda p=pid: pt.gone(p), 30, "the dead worker to be reaped")
        wait_for(lambda: "giving up on it" in s.output(), 30, "serve to give up")
        assert "after 2 restarts in 600 s" in s.output()
        assert s.workers() == {}
        assert s.proc.poll() is None  # the server itself goes on
        assert s.admin().get("/api/health").status_code == 200
    finally:
        kill_leftovers(s)


def test_local_workers_end_when_the_server_is_sigkilled(procs: Procs, tmp_path: Path) -> None:
    data = tmp_path / "data"
    s = serve(
        procs,
        data,
        "--workers",
        "2",
        "--lease-seconds",
        "3",
        "--worker-args",
        SLOW_SYNTH,
        delay="0.05",
        run_fn=SYNTHETIC,
    )
    try:
        api = s.admin()
        body = {"settings": {"algorithm": "RandomPolicy", "seed": 1, "iterations": 200}}
        run_id = api.post("/api/runs", json=body).json()["id"]
        wait_for(lambda: run_of(api, run_id)["records"] >= 20, 60, "a worker in mid-run")
        pids = list(s.workers())
        assert len(pids) == 2
        ended: dict[int, int] = {}

        def every_worker_ended() -> bool:
            for pid in pids:
                if pid not in ended and (code := pt.reap(pid)) is not None:
                    ended[pid] = code
            return len(ended) == len(pids)

        with pt.adopting_orphans():  # the orphans become ours to reap, whatever PID 1 does
            s.proc.send_signal(signal.SIGKILL)
            s.proc.wait(timeout=10)
            try:
                wait_for(every_worker_ended, 60, "every local worker to end")
            except AssertionError as exc:
                states = {p: pt.state(p) for p in pids}
                raise AssertionError(f"{exc}; ended {ended}, states {states}") from None
        # Each stopped on the parent-death SIGTERM (its run given back or let go), not by the
        # watchdog's exit (3). The signal can land more than once (the log shows it several
        # times a worker); one landing after Python restored the default handlers at exit
        # ends the process by that signal: ended either way, which is the claim.
        assert set(ended.values()) <= {0, -signal.SIGTERM}, ended
        # The next server on the same port and data directory finishes the run with its own
        # workers; none of the old ones is there to work against it.
        port = int(s.url.rsplit(":", 1)[1])
        t = serve(procs, data, "--workers", "1", "--lease-seconds", "3", port=port)
        try:
            api2 = t.admin()
            wait_for(lambda: run_of(api2, run_id)["status"] == "succeeded", 120, "the rerun")
            assert run_of(api2, run_id)["worker"].startswith(t.prefix)
            assert pt.workers_named(s.prefix) == {}
        finally:
            kill_leftovers(t)
    finally:
        kill_leftovers(s)
