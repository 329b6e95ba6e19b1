"""Fixtures of the dashboard's browser tests: a real server (uvicorn, a temporary SQLite data
directory), real worker processes (``impb worker``), and Debian's Chromium driven by Playwright.

Chromium comes from ``apt-get install chromium`` (``./dev test`` installs it); Playwright's own
browser download cannot work here, so it is never used.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from bench import loopback
from tests.helpers.browser import (
    CHROMIUM,
    LEASE_SECONDS,
    ROOT,
    WORKERS,
    Server,
    login_link,
    shared_chromium,
)
from tests.helpers.procs import STARTUP_S


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    data_dir = tmp_path_factory.mktemp("impb-data")
    port = loopback.free_port()
    log = data_dir / "server.log"
    proc = loopback.start_server(port, data_dir, log, env={"IMPB_LEASE_SECONDS": LEASE_SECONDS})
    url = f"http://127.0.0.1:{port}"
    try:
        token = loopback.wait_serving(url, proc, data_dir, log, timeout=STARTUP_S)
        yield Server(url, token, data_dir)
    finally:
        loopback.stop(proc)


@pytest.fixture(scope="session")
def workers(server: Server) -> Iterator[list[subprocess.Popen[bytes]]]:
    """Real ``impb worker`` processes claiming runs from the server."""
    impb = shutil.which("impb", path=str(Path(sys.executable).parent)) or "impb"
    procs = []
    logs = []
    for i in range(WORKERS):
        log = open(server.data_dir / f"worker{i}.log", "wb")  # noqa: SIM115 - closed below
        logs.append(log)
        procs.append(
            subprocess.Popen(
                [
                    impb,
                    "worker",
                    "--server",
                    server.url,
                    "--token",
                    server.token,
                    "--name",
                    f"browser-test-{i}",
                    "--batch-size",
                    "100",
                ],
                cwd=ROOT,
                stdout=log,
                stderr=subprocess.STDOUT,
            )
        )
    try:
        yield procs
    finally:
        for p in procs:
            loopback.stop(p)
        for log in logs:
            log.close()


@pytest.fixture(scope="session")
def browser() -> Iterator[object]:
    sync_api = pytest.importorskip("playwright.sync_api", reason="pip install playwright")
    if not Path(CHROMIUM).exists():
        pytest.skip(f"{CHROMIUM} missing: apt-get install chromium")
    with shared_chromium(sync_api) as b:
        yield b


@pytest.fixture
def page(browser: object, server: Server) -> Iterator[object]:
    """A logged-in page (a login link's one-time code sets the cookie) at a laptop's width."""
    context = browser.new_context(viewport={"width": 1280, "height": 860})  # type: ignore[attr-defined]
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda exc: errors.append(str(exc)))
    pg.goto(login_link(server))
    assert pg.url == f"{server.url}/", pg.url  # the code spent, the address clean
    pg.impb_errors = errors  # type: ignore[attr-defined]
    try:
        yield pg
        assert not errors, f"JavaScript errors: {errors}"
    finally:
        context.close()
