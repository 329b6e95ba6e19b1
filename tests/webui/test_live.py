"""Live runs and a dashboard that explains itself (issue 15), in a real browser.

A server of its own (a fresh data directory, so its home page is a new user's) and one real
worker process (``python -m worker.cli worker``) whose run function fails two chosen seeds the
ways a real run can (``tests/helpers/run_fns.py``). Waits have generous timeouts; nothing asserts a
duration.
"""

from __future__ import annotations

import subprocess
from collections.abc import Iterator
from typing import Any

import pytest

from bench import loopback
from tests.helpers.browser import ROOT, Server, login_link, screenshot
from tests.helpers.procs import STARTUP_S
from tests.helpers.run_fns import CRASH_MESSAGE, CRASH_SEED, SETTINGS_SEED
from tests.helpers.worker_with import BY_SEED, impb_command

pytestmark = pytest.mark.timeout(300)


@pytest.fixture(scope="module")
def fresh(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    data_dir = tmp_path_factory.mktemp("impb-live")
    port = loopback.free_port()
    log = data_dir / "server.log"
    proc = loopback.start_server(port, data_dir, log, env={"IMPB_LEASE_SECONDS": "3"})
    url = f"http://127.0.0.1:{port}"
    try:
        token = loopback.wait_serving(url, proc, data_dir, log, timeout=STARTUP_S)
        yield Server(url, token, data_dir)
    finally:
        loopback.stop(proc)


@pytest.fixture(scope="module")
def worker(fresh: Server) -> Iterator[subprocess.Popen[bytes]]:
    with open(fresh.data_dir / "worker.log", "wb") as log:
        proc = subprocess.Popen(
            [
                *impb_command(BY_SEED),
                "worker",
                "--server",
                fresh.url,
                "--token",
                fresh.token,
                "--name",
                "live-test",
                "--batch-size",
                "100",
            ],
            cwd=ROOT,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        try:
            yield proc
        finally:
            loopback.stop(proc)


@pytest.fixture
def lpage(browser: Any, fresh: Server) -> Iterator[Any]:
    """A page logged in to this module's server, failing the test on a JavaScript error."""
    context = browser.new_context(viewport={"width": 1280, "height": 860})
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda exc: errors.append(str(exc)))
    pg.goto(login_link(fresh))
    try:
        yield pg
        assert not errors, f"JavaScript errors: {errors}"
    finally:
        context.close()


def _wait_status(fresh: Server, run_id: int, statuses: tuple[str, ...], timeout: float = 240):
    import time

    deadline = time.monotonic() + timeout
    with fresh.api() as api:
        while True:
            run = api.get(f"/api/runs/{run_id}").json()
            if run["status"] in statuses:
                return run
            assert time.monotonic() < deadline, f"run {run_id} still {run['status']}"
            time.sleep(0.25)


def test_fresh_home_page_says_what_to_do(lpage: Any, fresh: Server) -> None:
    lpage.goto(f"{fresh.url}/")
    box = lpage.locator("#empty-state")
    box.wait_for(state="visible")
    assert "No experiment yet" in box.inner_text()
    assert box.get_by_role("link", name="Launch a sweep").get_attribute("href") == "/launch"
    assert lpage.locator("#experiments").is_hidden()


def test_unknown_runs_and_experiments_get_a_not_found_page(lpage: Any, fresh: Server) -> None:
    for path, what in [
        ("/runs/999", "run 999"),
        ("/experiments/abc", "experiment abc"),
        ("/experiments/12345", "experiment 12345"),
        ("/no/such/page", "the page /no/such/page"),
    ]:
        resp = lpage.goto(f"{fresh.url}{path}")
        assert resp.status == 404, path
        assert lpage.locator("h1").inner_text() == f"Not found: {what}"
        assert lpage.locator("#not-found a.button").count() == 2  # the way back
    # The API keeps answering JSON.
    with fresh.api() as api:
        for path in ("/api/runs/999", "/api/experiments/999", "/api/nothing"):
            got = api.get(path)
            assert got.status_code == 404
            assert got.headers["content-type"].startswith("application/json")
            assert "detail" in got.json()


def test_api_docs_render_from_vendored_files(lpage: Any, fresh: Server) -> None:
    outside: list[str] = []
    local = (fresh.url, f"blob:{fresh.url}", "data:")  # ReDoc runs a web worker from a blob

    def seen(request: Any) -> None:
        if not request.url.startswith(local):
            outside.append(request.url)

    lpage.on("request", seen)
    lpage.goto(f"{fresh.url}/docs")
    lpage.wait_for_selector("#api-docs[data-loaded=true]")
    lpage.locator(".swagger-ui .opblock").first.wait_for()
    assert lpage.locator(".swagger-ui .opblock").count() > 20
    assert "/api/runs/{run_id}/log" in lpage.locator(".swagger-ui").inner_text()
    screenshot(lpage, "api-docs")
    lpage.goto(f"{fresh.url}/redoc")
    lpage.wait_for_selector("#api-docs[data-loaded=true]", timeout=30000)
    lpage.locator("h2", has_text="Create Run").first.wait_for()
    assert outside == [], f"requests off the server: {outside}"
    scripts = lpage.evaluate("[...document.scripts].map(s => s.src)")
    assert all(src.startswith(f"{fresh.url}/static/") for src in scripts if src)


def _try_it_out(page: Any, method: str, path: str, body: str | None = None) -> str:
    """Swagger UI's "Try it out" of one operation, as a user clicks it; the status it got."""
    op = page.locator(f".opblock-{method}", has=page.locator(f'[data-path="{path}"]')).first
    op.locator(".opblock-summary").first.click()
    op.locator(".try-out__btn").click()
    if body is not None:
        op.locator("textarea.body-param__text").fill(body)
    op.locator(".execute").click()
    status = op.locator(".live-responses-table tr.response .response-col_status").first
    status.wait_for()
    return status.inner_text().strip()


def test_swagger_authorizes_and_its_writes_work(lpage: Any, fresh: Server) -> None:
    """openapi.json declares the bearer scheme (Swagger UI's Authorize button), and a write
    tried out from the page with the login cookie carries X-Requested-With, so it is done."""
    spec = lpage.request.get(f"{fresh.url}/openapi.json").json()
    schemes = spec["components"]["securitySchemes"]
    assert [s["scheme"].lower() for s in schemes.values()] == ["bearer"]
    assert spec["paths"]["/api/tokens"]["post"]["security"]
    lpage.goto(f"{fresh.url}/docs")
    lpage.wait_for_selector("#api-docs[data-loaded=true]")
    lpage.locator(".swagger-ui .opblock").first.wait_for()
    body = '{"name": "from swagger", "scope": "worker"}'
    assert _try_it_out(lpage, "post", "/api/tokens", body) == "201"
    with fresh.api() as api:
        assert "from swagger" in [t["name"] for t in api.get("/api/tokens").json()]
    lpage.locator(".swagger-ui .btn.authorize").first.click()
    modal = lpage.locator(".swagger-ui .modal-ux")
    modal.locator("input").first.fill(fresh.token)
    modal.locator("button.authorize").click()
    modal.locator("button.close-modal").click()
    lpage.locator(".swagger-ui .btn.authorize.locked").first.wait_for()  # authorized
    # A read tried out now sends the token (the curl line Swagger UI shows says so).
    assert _try_it_out(lpage, "get", "/api/tokens") == "200"
    curl = lpage.locator(".opblock-get", has=lpage.locator('[data-path="/api/tokens"]')).first
    assert f"Bearer {fresh.token}" in curl.locator(".curl-command").inner_text()


def test_a_wrong_token_says_so(browser: Any, fresh: Server) -> None:
    context = browser.new_context()
    try:
        # A browser holding a token the server does not know (wrong, revoked or expired).
        context.add_cookies([{"name": "impb_token", "value": "not-a-real-token", "url": fresh.url}])
        pg = context.new_page()
        pg.goto(f"{fresh.url}/runs")
        banner = pg.locator("#banner")
        banner.wait_for(state="visible")
        assert "refused" in banner.inner_text() and "wrong" in banner.inner_text()
        assert "Not logged in" not in banner.inner_text()
    finally:
        context.close()


def test_live_curves_grow_while_the_run_runs(
    lpage: Any, fresh: Server, worker: Any, tmp_path: Any
) -> None:
    with fresh.api() as api:
        exp = api.post(
            "/api/experiments",
            json={
                "name": "Long IM-PB run",
                "algorithms": ["IM-PB"],
                "seeds": [0],
                "settings": {"iterations": 200_000, "evaluation": {"every": 250}},
            },
        ).json()
    run_id = exp["runs"][0]["id"]
    lpage.goto(f"{fresh.url}/runs/{run_id}?poll_ms=500")
    chart = lpage.locator("#chart-curves[data-running=true]")
    chart.wait_for(timeout=120000)
    first = int(chart.get_attribute("data-points"))
    lpage.wait_for_function(
        f"() => Number(document.getElementById('chart-curves').dataset.points) > {first}",
        timeout=120000,
    )
    drawn = lpage.evaluate(
        """() => { const u = window.impbTest.charts['run-curves']; return {
            labels: u.series.map(s => s.label), dash: u.series[1].dash, n: u.data[0].length }; }"""
    )
    assert drawn["n"] > first
    assert "global (running)" in drawn["labels"]
    assert drawn["dash"], "a running run's line is dashed"
    text = lpage.locator("#run-progress-text").inner_text()
    assert "iterating" in text and "it/s" in text and "left" in text, text
    # The iteration shown is never behind the records stored.
    with fresh.api() as api:
        run = api.get(f"/api/runs/{run_id}").json()
    assert run["progress"]["iteration"] >= run["records"]
    assert run["progress"]["phase"] == "iterating"
    screenshot(lpage, "run-running")

    # The experiment page draws the running run's own line as it grows.
    lpage.goto(f"{fresh.url}/experiments/{exp['id']}")
    lpage.wait_for_selector("#experiment[data-live='1']")
    labels = lpage.evaluate("window.impbTest.charts['curve-global'].series.map(s => s.label)")
    assert f"IM-PB seed 0 #{run_id} (running)" in labels
    screenshot(lpage, "experiment-running")

    # Cancel asks first; the answer is obeyed.
    lpage.goto(f"{fresh.url}/runs/{run_id}")
    lpage.wait_for_selector("#run[data-loaded=true]")
    asked: list[str] = []
    lpage.once("dialog", lambda d: (asked.append(d.message), d.dismiss()))
    lpage.locator("#run-cancel").click()
    assert asked and asked[0].startswith(f"Cancel run {run_id}?")
    assert _wait_status(fresh, run_id, ("running",))["status"] == "running"  # dismissed: kept
    lpage.once("dialog", lambda d: d.accept())
    lpage.locator("#run-cancel").click()
    lpage.wait_for_selector("#run[data-status=cancelled]")


def test_a_failed_run_says_why_and_shows_its_traceback(
    lpage: Any, fresh: Server, worker: Any
) -> None:
    with fresh.api() as api:
        settings = {"algorithm": "RandomPolicy", "iterations": 2000, "seed": CRASH_SEED}
        run = api.post("/api/runs", json={"settings": settings}).json()
    _wait_status(fresh, run["id"], ("failed", "succeeded"))
    lpage.goto(f"{fresh.url}/runs/{run['id']}")
    lpage.wait_for_selector("#run[data-status=failed]")
    summary_line = lpage.locator("#failure-summary").inner_text()  # the reason, and where
    assert summary_line.startswith(f"RuntimeError: {CRASH_MESSAGE} (at run_fns.py:"), summary_line
    tb = lpage.locator("#failure-traceback").inner_text()
    assert "Traceback (most recent call last):" in tb and "run_fns.py" in tb
    assert lpage.locator("#failure-box").get_attribute("data-kind") == "error"
    assert lpage.locator("#run-requeue").is_visible()  # an error may be worth another try
    # The worker log: its own lines, the warning, the traceback, stored with the run.
    log = lpage.locator("#run-log")
    lpage.wait_for_function(
        "() => document.getElementById('run-log').textContent.includes('Traceback')"
    )
    text = log.inner_text()
    assert "claimed (attempt 1)" in text
    assert "out of its tested range" in text  # the warning
    assert CRASH_MESSAGE in text
    # The curves it made before failing are kept and drawn (as finished, not running).
    assert lpage.locator("#chart-curves").get_attribute("data-running") == "false"
    screenshot(lpage, "run-failed")

    # A window of 0: a message at the field, no banner, and it clears once corrected.
    lpage.fill("#choices-window", "0")
    lpage.locator("#choices-form button[type=submit]").click()
    err = lpage.locator("#choices-error")
    err.wait_for(state="visible")
    assert "whole number" in err.inner_text()
    assert lpage.locator("#banner").is_hidden()
    lpage.fill("#choices-window", "100")
    lpage.locator("#choices-form button[type=submit]").click()
    err.wait_for(state="hidden")
    xs = lpage.evaluate("window.impbTest.charts['run-goals'].data[0]")
    assert xs[1] - xs[0] == 100


def test_a_settings_failure_is_marked_and_not_requeued(
    lpage: Any, fresh: Server, worker: Any
) -> None:
    with fresh.api() as api:
        settings = {"algorithm": "RandomPolicy", "iterations": 500, "seed": SETTINGS_SEED}
        run = api.post("/api/runs", json={"settings": settings}).json()
        _wait_status(fresh, run["id"], ("failed", "succeeded"))
        got = api.post(f"/api/runs/{run['id']}/requeue")
        assert got.status_code == 409
        assert "settings" in got.json()["detail"]
    lpage.goto(f"{fresh.url}/runs/{run['id']}")
    lpage.wait_for_selector("#run[data-status=failed]")
    summary = lpage.locator("#failure-summary").inner_text()
    assert summary.startswith("settings rejected: learner.gamma:"), summary
    assert lpage.locator("#failure-box").get_attribute("data-kind") == "settings"
    assert "settings error" in lpage.locator("#failure-kind").inner_text()
    assert lpage.locator("#run-requeue").is_hidden()
    lpage.goto(f"{fresh.url}/runs?poll_ms=250")
    row = lpage.locator(f'#runs tbody tr[data-id="{run["id"]}"][data-status=failed]')
    row.wait_for()
    assert row.get_by_role("button", name=f"Re-queue run {run['id']}").is_hidden()
    assert "settings rejected" in row.locator(".ptext").inner_text()


def test_learning_curves_log_x_spread_and_bars(lpage: Any, fresh: Server, worker: Any) -> None:
    with fresh.api() as api:
        exp = api.post(
            "/api/experiments",
            json={
                "name": "Random policy against IM-PB",
                "algorithms": ["RandomPolicy", "IM-PB"],
                "seeds": [0, 1],
                "settings": {
                    "iterations": 600,
                    "evaluation": {"every": 100, "analysis_goals": 200},
                },
            },
        ).json()
        for r in exp["runs"]:
            assert _wait_status(fresh, r["id"], ("succeeded", "failed"))["status"] == "succeeded"
        curves = api.get(f"/api/experiments/{exp['id']}/curves").json()
    lpage.goto(f"{fresh.url}/experiments/{exp['id']}")
    lpage.wait_for_selector("#experiment[data-loaded=true]")
    get = """(key) => { const u = window.impbTest.charts[key]; return { log: u.impbLogX,
        x: u.data[0], ticks: u.impbTicks, labels: u.series.map(s => s.label), data: u.data,
        spread: u.impbSpread }; }"""
    g = lpage.evaluate(get, "curve-global")
    # Log-x by default for learning curves; iteration 0 at the left edge, labelled.
    assert g["log"] is True
    assert curves["iterations"][0] == 0
    assert g["x"][0] < g["x"][1] and g["ticks"][0] == "0 (empty)"
    # The toggle switches every curve chart of the page back to a linear axis.
    lpage.locator("#chart-global .chart-tools input.logx").uncheck()
    for key in ("curve-global", "curve-Omega3"):
        lin = lpage.evaluate(get, key)
        assert lin["log"] is False and lin["x"] == curves["iterations"]
    # The spread: min-max shades between the seeds' extremes, within [0, 5].
    lpage.locator("#chart-global select.spread").select_option("minmax")
    mm = lpage.evaluate(get, "curve-global")
    assert mm["spread"] == "minmax"
    i = mm["labels"].index("IM-PB (2)")
    ms = curves["algorithms"]["IM-PB"]["global"]
    assert mm["data"][i + 1] == pytest.approx([min(5.0, v) for v in ms["max"]])
    assert mm["data"][i + 2] == pytest.approx([max(0.0, v) for v in ms["min"]])
    for values in mm["data"][1:]:
        assert all(v is None or 0.0 <= v <= 5.0 for v in values)
    # Hover shows the value with its spread; on bars, every group's value.
    glob_over = lpage.locator("#chart-global .u-over")
    glob_over.scroll_into_view_if_needed()
    box = glob_over.bounding_box()
    lpage.mouse.move(box["x"] + box["width"] * 0.99, box["y"] + box["height"] / 2)
    legend = lpage.locator("#chart-global .u-legend").inner_text()
    assert "–" in legend and "IM-PB (2)" in legend
    assert any(ch.isdigit() for ch in legend.split("IM-PB (2)")[1][:30])
    bars_over = lpage.locator("#hist-Omega0 .u-over")
    bars_over.scroll_into_view_if_needed()
    hist = bars_over.bounding_box()
    lpage.mouse.move(hist["x"] + hist["width"] * 0.08, hist["y"] + hist["height"] / 2)
    bars = lpage.locator("#hist-Omega0 .u-legend").inner_text()
    assert "%" in bars
    # Zoom, then the visible reset brings the whole range back.
    over = lpage.locator("#chart-global .u-over")
    over.scroll_into_view_if_needed()
    box = over.bounding_box()
    lpage.mouse.move(box["x"] + box["width"] * 0.3, box["y"] + 40)
    lpage.mouse.down()
    lpage.mouse.move(box["x"] + box["width"] * 0.5, box["y"] + 40)
    lpage.mouse.up()
    zoomed = lpage.evaluate("window.impbTest.charts['curve-global'].scales.x.max")
    assert zoomed < curves["iterations"][-1]
    lpage.locator("#chart-global .reset-zoom").click()
    full = lpage.evaluate("window.impbTest.charts['curve-global'].scales.x.max")
    assert full == pytest.approx(curves["iterations"][-1])
    assert over.count() == 1
    screenshot(lpage, "experiment-small")


CSP = "default-src 'self'; script-src 'self'; img-src 'self' data:; object-src 'none'"


def test_the_pages_work_under_a_strict_script_policy(lpage: Any, fresh: Server) -> None:
    """No inline script or handler anywhere: every page works under ``script-src 'self'``
    (the header itself is the security middleware's; here the browser is handed it)."""

    def with_csp(route: Any) -> None:
        if route.request.resource_type != "document":
            route.continue_()
            return
        resp = route.fetch()
        route.fulfill(response=resp, headers={**resp.headers, "content-security-policy": CSP})

    lpage.route("**/*", with_csp)
    lpage.add_init_script(
        "window.__csp = []; document.addEventListener('securitypolicyviolation',"
        " e => window.__csp.push(e.violatedDirective + ' ' + e.blockedURI));"
    )
    with fresh.api() as api:
        runs = api.get("/api/runs", params={"status": "failed"}).json()["items"]
        exps = api.get("/api/experiments").json()["items"]
    ready = {
        "/": "#summary",
        "/runs": "#runs tbody tr",
        "/launch": "#f-settings-iterations",
        f"/runs/{runs[0]['id']}": "#run[data-loaded=true]",
        f"/experiments/{exps[0]['id']}": "#experiment[data-loaded=true]",
        "/docs": "#api-docs[data-loaded=true]",
        "/runs/999": "#not-found",
    }
    for path, selector in ready.items():
        lpage.goto(f"{fresh.url}{path}")
        lpage.wait_for_selector(selector)
        assert lpage.evaluate("window.__csp") == [], path
