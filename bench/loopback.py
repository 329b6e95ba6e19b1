"""A real impb-lab server process on a loopback port, for the benchmarks and the tests.

One definition of how to start it (``uvicorn --factory server.app:app_from_env``, settings from
the ``IMPB_*`` environment), how to know it is serving (health answers and the data directory's
first token is written), and how to stop it, so that every benchmark and fixture that needs a
live server runs the same thing.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (the OS picks it)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_server(
    port: int,
    data_dir: Path,
    log: Path,
    *,
    env: dict[str, str] | None = None,
    processes: int = 1,
) -> subprocess.Popen[bytes]:
    """Start the server on ``127.0.0.1:port`` over ``data_dir``; its output is appended to
    ``log``. ``processes > 1`` runs that many uvicorn workers behind the one port."""
    cmd = [sys.executable, "-m", "uvicorn", "--factory", "server.app:app_from_env"]
    cmd += ["--host", "127.0.0.1", "--port", str(port), "--log-level", "warning"]
    if processes > 1:
        cmd += ["--workers", str(processes)]
    out = open(log, "ab")  # noqa: SIM115 - the process owns it
    try:
        return subprocess.Popen(
            cmd,
            cwd=ROOT,
            env={**os.environ, "IMPB_DATA_DIR": str(data_dir), **(env or {})},
            stdout=out,
            stderr=subprocess.STDOUT,
        )
    finally:
        out.close()


def wait_serving(
    url: str,
    proc: subprocess.Popen[bytes],
    data_dir: Path,
    log: Path,
    timeout: float = 60.0,
    settle: float = 0.0,
) -> str:
    """Wait until the server answers its health check; return the data directory's token.

    ``settle`` waits a little more once it answers (with several processes, until each has
    read the token). Raises ``RuntimeError`` with the end of the log if it exits or never
    answers.
    """
    token_file = data_dir / "token"
    deadline = time.monotonic() + timeout
    while True:
        if proc.poll() is not None:
            raise RuntimeError(f"the server exited at start:\n{log.read_text()[-3000:]}")
        try:
            if token_file.exists() and httpx.get(f"{url}/api/health", timeout=1).is_success:
                time.sleep(settle)
                return token_file.read_text().strip()
        except httpx.HTTPError:
            pass
        if time.monotonic() > deadline:
            raise RuntimeError(f"the server did not answer in {timeout:.0f} s")
        time.sleep(0.1)


def stop(proc: subprocess.Popen[bytes], grace: float = 10.0) -> None:
    """SIGTERM (a clean shutdown), then SIGKILL after ``grace`` seconds."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)


def login_link(url: str, token: str) -> str:
    """A one-time dashboard login link from the server (``POST /api/login-codes``, an admin
    token): the dashboard takes no token in its addresses."""
    resp = httpx.post(
        f"{url}/api/login-codes", headers={"Authorization": f"Bearer {token}"}, timeout=30
    )
    resp.raise_for_status()
    return str(resp.json()["url"])
