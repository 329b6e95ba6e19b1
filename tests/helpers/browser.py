"""The browser tests' shared parts: the server they drive, its one-time login links, screenshots
(the fixtures that start them are in ``tests/webui/conftest.py``)."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = os.environ.get("IMPB_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
SCREENSHOTS = ROOT / "test-artifacts" / "screenshots"
DOCS_SCREENSHOTS = ROOT / "docs" / "screenshots"
LEASE_SECONDS = "3"  # workers heartbeat every second: the progress bars move visibly
WORKERS = 2


@dataclass(frozen=True)
class Server:
    url: str
    token: str
    data_dir: Path

    def api(self) -> httpx.Client:
        return httpx.Client(
            base_url=self.url, headers={"Authorization": f"Bearer {self.token}"}, timeout=30
        )


def login_link(server: Server) -> str:
    """A fresh one-time login link, as ``impb token login`` prints it."""
    from server.app import open_database
    from server.settings import Settings
    from server.stores.auth import create_login_code

    # The server's own database: its data dir's SQLite, or $IMPB_DATABASE_URL's (the browser
    # tests run on PostgreSQL too with IMPB_DATABASE_URL set to a database `impb db upgrade` made).
    settings = Settings.from_env(data_dir=server.data_dir, auto_upgrade=False)
    db = open_database(settings)
    try:
        return f"{server.url}/login?code={create_login_code(db, settings.login_code_seconds)}"
    finally:
        db.dispose()


def screenshot(page: object, name: str, of: object | None = None) -> Path:
    """Save a full-page screenshot (or of the locator ``of`` alone) under test-artifacts/
    (gitignored); with ``IMPB_UPDATE_SCREENSHOTS=1`` also refresh the README's copy in
    docs/screenshots/."""
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOTS / f"{name}.png"
    if of is not None:
        of.screenshot(path=str(path))  # type: ignore[attr-defined]
    else:
        page.screenshot(path=str(path), full_page=True)  # type: ignore[attr-defined]
    if os.environ.get("IMPB_UPDATE_SCREENSHOTS") == "1":
        DOCS_SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, DOCS_SCREENSHOTS / f"{name}.png")
    return path


def tick_algorithms(page: Any, names: list[str]) -> None:
    """On the launch form, tick exactly ``names``: every installed learner is offered (the
    example plugin too), and a test launching the paper's experiment asks for its four."""
    for box in page.locator('input[name="algorithms"]').all():
        box.set_checked(box.get_attribute("value") in names)


class _SharedChromium:
    """One Playwright and one Chromium per test process, counted in and out: a plugin's tests
    register the dashboard's session fixtures again from their own conftest (a second fixture
    definition), and a second ``sync_playwright()`` in a process whose first one is running
    refuses to start ("Sync API inside the asyncio loop")."""

    def __init__(self) -> None:
        self.users = 0
        self.playwright: Any = None
        self.browser: Any = None

    @contextmanager
    def __call__(self, sync_api: Any) -> Iterator[Any]:
        if self.users == 0:
            self.playwright = sync_api.sync_playwright().start()
            self.browser = self.playwright.chromium.launch(
                executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS
            )
        self.users += 1
        try:
            yield self.browser
        finally:
            self.users -= 1
            if self.users == 0:
                self.browser.close()
                self.playwright.stop()
                self.browser = self.playwright = None


shared_chromium = _SharedChromium()
