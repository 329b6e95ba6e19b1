"""The README's "Five minutes with impb-lab", step by step, as a newcomer does it: ``impb serve``
started as ``./dev serve`` starts it (a data directory of its own, one local worker), the login
link it prints opened in Chromium, a small experiment launched from the form, its runs followed
to the end, its page and a run's page read, then the notebook client and ``impb export`` with
the token from the data directory's ``token`` file. The README's pictures of it are this
test's screenshots (``IMPB_UPDATE_SCREENSHOTS=1`` refreshes them), and the README shows each.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from bench import loopback
from tests.helpers.browser import ROOT, screenshot, tick_algorithms
from tests.helpers.procs import STARTUP_S

pytestmark = pytest.mark.timeout(420)

SHOTS = ("walkthrough-home", "walkthrough-launch", "walkthrough-runs", "walkthrough-experiment",
         "walkthrough-run")  # fmt: skip
LINK = re.compile(r"Open the dashboard: (http://\S+/login\?code=\S+)")


class Serve:
    """``impb serve`` running: its address, data directory and the login link it printed."""

    def __init__(self, url: str, data_dir: Path, link: str) -> None:
        self.url, self.data_dir, self.link = url, data_dir, link


@pytest.fixture(scope="module")
def serve(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Serve]:
    data_dir = tmp_path_factory.mktemp("impb-readme") / "data"
    port = loopback.free_port()
    log = data_dir.parent / "serve.log"
    cmd = [sys.executable, "-m", "worker.cli", "serve", "--data-dir", str(data_dir)]
    cmd += ["--port", str(port), "--workers", "1"]
    with open(log, "wb") as out:
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + STARTUP_S
        while not (found := LINK.search(log.read_text(errors="replace"))):
            assert proc.poll() is None, f"impb serve exited: {log.read_text()[-2000:]}"
            assert time.monotonic() < deadline, f"no login link: {log.read_text()[-2000:]}"
            time.sleep(0.2)
        yield Serve(f"http://127.0.0.1:{port}", data_dir, found.group(1))
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)  # Ctrl-C, as the README's user stops it
            try:
                proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)


def test_the_readme_walkthrough(browser: Any, serve: Serve, tmp_path: Path) -> None:
    context = browser.new_context(viewport={"width": 1280, "height": 860})
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    try:
        # 1. Log in with the printed link: the home page, no experiment yet.
        page.goto(serve.link)
        assert page.url == f"{serve.url}/", page.url
        screenshot(page, "walkthrough-home")

        # 2. Launch "first look": IM-PB and RandomPolicy, one seed, 300 iterations.
        page.get_by_role("link", name="Launch", exact=True).first.click()
        page.wait_for_url(f"{serve.url}/launch")
        page.locator('[data-path="name"]').fill("first look")
        tick_algorithms(page, ["IM-PB", "RandomPolicy"])
        page.locator('[data-path="seeds"]').fill("1")
        page.locator('[data-path="settings.iterations"]').fill("300")
        screenshot(page, "walkthrough-launch")
        page.get_by_role("button", name="Launch").click()
        page.wait_for_url(re.compile(r"/runs\?experiment_id=\d+"))
        exp_id = int(page.url.rsplit("=", 1)[1])

        # 3. The run list follows the runs to the end.
        rows = page.locator("#runs tbody tr")
        rows.first.wait_for()
        assert rows.count() == 2
        page.locator("#runs tbody tr .status.succeeded").nth(1).wait_for(timeout=300_000)
        screenshot(page, "walkthrough-runs")
        shown = page.evaluate("() => [...document.querySelectorAll('#runs tbody tr')].length")
        assert shown == 2

        # 4. The experiment's page: a curve per algorithm, the final errors, the claims.
        page.goto(f"{serve.url}/experiments/{exp_id}")
        page.wait_for_selector("#experiment[data-loaded=true]")
        assert page.locator("#exp-name").inner_text() == "first look"
        labels = page.evaluate(
            "() => window.impbTest.charts['curve-global'].series.map(s => s.label)"
        )
        for algorithm in ("IM-PB", "RandomPolicy"):  # a line each, labelled with its run count
            assert f"{algorithm} (1)" in labels, labels
        page.wait_for_function("() => window.impbTest.claims !== undefined")  # checked, drawn
        screenshot(page, "walkthrough-experiment")

        # 5. IM-PB's run.
        token = (serve.data_dir / "token").read_text().strip()
        runs = httpx.get(
            f"{serve.url}/api/runs",
            params={"experiment_id": exp_id, "algorithm": "IM-PB"},
            headers={"Authorization": f"Bearer {token}"},
        ).json()["items"]
        im_pb = runs[0]["id"]
        page.goto(f"{serve.url}/runs/{im_pb}")
        page.wait_for_selector("#run[data-loaded=true]")
        screenshot(page, "walkthrough-run")
        assert not errors, f"JavaScript errors: {errors}"
    finally:
        context.close()

    # 6. From a terminal: the token from data/token, the notebook client, impb export.
    env = {**os.environ, "IMPB_SERVER": serve.url, "IMPB_TOKEN": token}
    code = f"from worker import Lab; print(Lab().experiment({exp_id}).summary().to_csv())"
    summary = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False
    )
    assert summary.returncode == 0, summary.stderr
    header, *body = summary.stdout.strip().splitlines()
    assert "error_global_mean" in header and "error_Omega0_mean" in header and len(body) == 2
    out = tmp_path / "first-look"
    export = subprocess.run(
        [sys.executable, "-m", "worker.cli", "export", str(exp_id), "--out", str(out)],
        env=env, capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert export.returncode == 0, export.stderr
    assert len(list((out / "runs").iterdir())) == 2

    readme = (ROOT / "README.md").read_text()
    for name in SHOTS:
        assert f"(docs/screenshots/{name}.png)" in readme, name
    assert f"{Path(__file__).relative_to(ROOT)}" in readme
