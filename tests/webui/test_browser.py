"""The dashboard in a real browser, against a real server with real workers.

One small sweep (4 algorithms x 2 seeds x 1500 iterations) is launched from the form and
followed to its end; the later tests read its pages. Screenshots go to test-artifacts/screenshots/.
"""

from __future__ import annotations

import re
import time
from typing import Any

import pytest

from tests.helpers.browser import Server, screenshot, tick_algorithms

pytestmark = pytest.mark.timeout(240)

NAME = "Four learners, two seeds"  # an ordinary name: these pages are the README's screenshots
HOSTILE = (
    '<img src=x onerror="window.__xss=1"><b>sweep</b> & "quotes" <script>window.__xss=2</script>'
)
ITERATIONS = 1500
SEEDS = 2
ALGORITHMS = ["RandomPolicy", "SAGG-RIAC", "Random-PB", "IM-PB"]


@pytest.fixture(scope="module")
def state() -> dict[str, Any]:
    return {}


def _fill(page: Any, path: str, value: str) -> None:
    page.locator(f'[data-path="{path}"]').fill(value)


def test_bad_values_show_their_errors(page: Any, server: Server) -> None:
    with server.api() as api:
        before = api.get("/api/experiments").json()["total"]  # the server is shared by the module
    page.goto(f"{server.url}/launch")
    _fill(page, "name", "bad values")
    _fill(page, "settings.learner.gamma", "-1")
    _fill(page, "settings.iterations", "2.5")
    page.get_by_role("button", name="Launch").click()
    gamma = page.locator("#err-settings-learner-gamma")
    gamma.wait_for(state="visible")
    # Plain words, naming the field (not pydantic's "Input should be greater than 0").
    assert gamma.inner_text() == "gamma must be greater than 0"
    assert page.locator("#f-settings-learner-gamma").get_attribute("aria-invalid") == "true"
    iterations = page.locator("#err-settings-iterations").inner_text()
    assert iterations.startswith("iterations must be a whole number"), iterations
    # Number fields take one number or a list of them (a grid's factor, issue 13): text inputs
    # with a numeric keyboard, their range from the model as data and in the hint.
    field = page.locator("#f-settings-iterations")
    assert field.get_attribute("inputmode") == "numeric"
    assert field.get_attribute("data-min") is not None
    assert "≥ " in page.locator("#f-settings-iterations-h").inner_text()
    assert page.locator("#f-settings-learner-gamma").get_attribute("inputmode") == "decimal"
    # A setting's model-level rule (the modes' probabilities sum to 1) lands on its group.
    _fill(page, "settings.learner.gamma", "1.2")
    _fill(page, "settings.iterations", "100")
    _fill(page, "settings.learner.p_mode1", "0.5")
    page.get_by_role("button", name="Launch").click()
    group = page.locator("#err-settings-learner")
    group.wait_for(state="visible")
    assert "sum to 1" in group.inner_text()
    # Seeds are checked in the page before anything is sent.
    _fill(page, "settings.learner.p_mode1", "0.25")
    _fill(page, "seeds", "1, two")
    page.get_by_role("button", name="Launch").click()
    assert "two" in page.locator("#err-seeds").inner_text()
    screenshot(page, "launch-errors")
    with server.api() as api:
        assert api.get("/api/experiments").json()["total"] == before  # nothing was created


def test_launch_sweep_and_follow_it(
    page: Any, server: Server, workers: Any, state: dict[str, Any]
) -> None:
    page.goto(f"{server.url}/launch")
    screenshot(page, "launch")
    _fill(page, "name", NAME)
    tick_algorithms(page, ALGORITHMS)
    _fill(page, "seeds", str(SEEDS))
    _fill(page, "settings.iterations", str(ITERATIONS))
    _fill(page, "settings.evaluation.every", "250")
    _fill(page, "settings.evaluation.analysis_goals", "2000")
    page.get_by_role("button", name="Launch").click()
    page.wait_for_url(re.compile(r"/runs\?experiment_id=\d+"))
    exp_id = int(page.url.rsplit("=", 1)[1])
    state["experiment_id"] = exp_id
    page.goto(f"{server.url}/runs?experiment_id={exp_id}&poll_ms=250")
    rows = page.locator("#runs tbody tr")
    rows.first.wait_for()
    assert rows.count() == len(ALGORITHMS) * SEEDS

    # The page updates by itself: watch the bars move until every run has finished.
    seen: dict[str, set[int]] = {}
    deadline = time.monotonic() + 180
    while True:
        snap = page.evaluate(
            """() => [...document.querySelectorAll('#runs tbody tr')].map(tr => [
                tr.dataset.id, tr.dataset.status, Number(tr.querySelector('progress').value)])"""
        )
        for run_id, _status, value in snap:
            seen.setdefault(run_id, set()).add(int(value))
        if all(status == "succeeded" for _, status, _ in snap):
            break
        failed = [r for r in snap if r[1] in ("failed", "cancelled")]
        assert not failed, f"runs did not succeed: {failed}"
        assert time.monotonic() < deadline, f"runs still going: {snap}"
        if any(0 < v < ITERATIONS for vs in seen.values() for v in vs) and "running" not in state:
            state["running"] = True
            screenshot(page, "runs")
        time.sleep(0.2)
    moving = [r for r, vs in seen.items() if any(0 < v < ITERATIONS for v in vs)]
    assert moving, f"no progress bar was seen between 0 and the end: {seen}"
    assert all(ITERATIONS in vs for vs in seen.values())
    assert page.locator("#runs tbody tr .status.succeeded").count() == len(ALGORITHMS) * SEEDS

    state["runs"] = {
        tr[0]: tr[1]
        for tr in page.evaluate(
            """() => [...document.querySelectorAll('#runs tbody tr')].map(tr => [
                tr.querySelector('td[data-col=algorithm]').textContent, Number(tr.dataset.id)])"""
        )
    }
    page.goto(f"{server.url}/")
    page.get_by_role("link", name=NAME).wait_for()
    screenshot(page, "experiments")


def test_experiment_page_draws_the_data(page: Any, server: Server, state: dict[str, Any]) -> None:
    if "experiment_id" not in state:
        pytest.skip("the sweep was not launched")
    exp_id = state["experiment_id"]
    page.goto(f"{server.url}/experiments/{exp_id}")  # its load time: bench/bench_dashboard.py
    page.wait_for_selector("#experiment[data-loaded=true]")
    assert page.locator("#exp-name").inner_text() == NAME
    with server.api() as api:
        curves = api.get(f"/api/experiments/{exp_id}/curves").json()
        hists = api.get(f"/api/experiments/{exp_id}/histograms").json()
    charts = page.evaluate(
        """() => Object.fromEntries(Object.entries(window.impbTest.charts).map(([k, u]) => [k, {
            labels: u.series.map(s => s.label), data: u.data, x: u.impbX || u.data[0],
            axes: u.axes.map(a => a.label)}]))"""
    )
    glob = charts["curve-global"]
    assert glob["x"] == curves["iterations"]  # (drawn on a log axis: data[0] is log10)
    assert len(curves["iterations"]) >= 3
    for algo in ALGORITHMS:
        label = f"{algo} ({SEEDS})"
        i = glob["labels"].index(label)
        mean = curves["algorithms"][algo]["global"]["mean"]
        std = curves["algorithms"][algo]["global"]["std"]
        assert glob["data"][i] == pytest.approx(mean)
        # The band: mean + std and mean - std follow the line, clipped to the possible [0, 5].
        hi = [min(5.0, m + s) for m, s in zip(mean, std, strict=True)]
        lo = [max(0.0, m - s) for m, s in zip(mean, std, strict=True)]
        assert glob["data"][i + 1] == pytest.approx(hi)
        assert glob["data"][i + 2] == pytest.approx(lo)
    for space in ("Omega0", "Omega1", "Omega2", "Omega3", "Omega4", "Omega5"):
        c = charts[f"curve-{space}"]
        i = c["labels"].index("IM-PB (2)")
        assert c["data"][i] == pytest.approx(curves["algorithms"]["IM-PB"]["spaces"][space]["mean"])
        assert all(c["axes"]), "every axis has a label"
    for space in ("Omega0", "Omega1", "Omega2"):
        h = charts[f"hist-{space}"]
        assert h["labels"][1:] == list(hists["algorithms"])
        for j, algo in enumerate(hists["algorithms"], start=1):
            drawn = [v for v in h["data"][j] if v is not None]
            assert drawn == pytest.approx(hists["algorithms"][algo]["spaces"][space]["fraction"])
            assert sum(drawn) == pytest.approx(1.0)
    rows = page.locator("#final-table tbody tr")
    assert rows.count() == len(ALGORITHMS)
    # The one number format (numbers.js: 3 significant digits, an exponent below 0.001) and the
    # lowest final mean of each column marked.
    assert page.locator("#final-table td.best").count() == 7
    value = r"(\d+(\.\d+)?|\d\.\d\de-\d+)"
    for text in page.locator("#final-table tbody td.num:not(:first-of-type)").all_inner_texts():
        assert re.fullmatch(rf"{value} ± {value}(\s*\(best\))?", text.strip()), text
    last = len(curves["iterations"]) - 1
    glob_means = {a: curves["algorithms"][a]["global"]["mean"][last] for a in ALGORITHMS}
    best = min(glob_means, key=glob_means.get)
    marked = page.locator(f'#final-table tr[data-algorithm="{best}"] td.best').count()
    assert marked >= 1
    csv = page.locator("#csv-link").get_attribute("href")
    with server.api() as api:
        text = api.get(csv).text
    assert text.startswith("run_id,algorithm,seed,iteration")
    screenshot(page, "experiment")


def test_run_page_and_the_arm(page: Any, server: Server, state: dict[str, Any]) -> None:
    if "runs" not in state:
        pytest.skip("the sweep did not finish")
    run_id = state["runs"]["IM-PB"]
    page.goto(f"{server.url}/runs/{run_id}")
    page.wait_for_selector("#run[data-loaded=true]")
    info = page.evaluate(
        """() => { const c = window.impbTest.charts; return {
            curves: c['run-curves'].series.length,
            goals: c['run-goals'].impbLayers.map(l => l.values),
            strategies: c['run-strategies'].impbLayers.map(l => l.label),
            points: c['run-scatter'].data[0].length, rects: c['run-scatter'].impbRects.length,
            hist: Object.keys(c).filter(k => k.startsWith('run-hist-')) }; }"""
    )
    assert info["curves"] == 1 + 6 + 1  # x, six spaces, global
    for j in range(len(info["goals"][0])):
        assert sum(layer[j] for layer in info["goals"]) == pytest.approx(1.0, abs=1e-3)
    assert info["strategies"] == ["random", "policy", "procedure"]
    assert info["points"] > 50
    assert info["rects"] >= 1
    assert sorted(info["hist"]) == ["run-hist-Omega0", "run-hist-Omega1", "run-hist-Omega2"]
    # The "Ran on" box: the worker (on this machine) reported its CPU and library versions.
    from worker.platform_info import collect

    here = collect()
    ran_on = page.locator("#ran-on")
    assert ran_on.is_visible()
    text = ran_on.inner_text()
    assert all(here[k] in text for k in ("cpu", "numpy", "numba", "openblas", "python")), text

    # Click a point of the tip's view: the arm executes the chosen entry.
    over = page.locator("#chart-scatter .u-over")
    box = over.bounding_box()
    over.click(position={"x": box["width"] * 0.7, "y": box["height"] * 0.35})
    page.wait_for_function(
        "() => window.impbTest.arm && window.impbTest.arm.frame > 0", timeout=15000
    )
    page.wait_for_function("() => window.impbTest.arm.done", timeout=15000)
    arm = page.evaluate(
        """() => { const a = window.impbTest.arm, r = a.result; return {
            steps: a.steps, frame: a.frame, goal: r.goal, reached: r.reached,
            tip: a.trajectory.tip.at(-1), size: r.entry.size }; }"""
    )
    assert arm["steps"] == 50 * arm["size"]
    assert arm["frame"] == arm["steps"] - 1
    assert arm["reached"] == pytest.approx(arm["tip"])  # the tip's outcome is where the arm ends
    assert arm["goal"][2] is None  # z was not given: ignored
    outcome = page.locator("#reach-outcome").inner_text()
    assert outcome.startswith("Goal (") and "reached (" in outcome
    # The same, from the keyboard: type a goal for the character and submit.
    page.select_option("#scatter-space", "Omega5")
    page.wait_for_function("() => window.impbTest.charts['run-scatter']?.impbSpace === 'Omega5'")
    page.fill("input[name=g0]", "0.2")
    page.fill("input[name=g1]", "-0.1")
    page.locator("input[name=g1]").press("Enter")
    page.wait_for_function(
        "() => window.impbTest.arm.done && window.impbTest.arm.result.space.name === 'Omega5'"
    )
    assert "reached" in page.locator("#reach-outcome").inner_text()
    screenshot(page, "run")


def test_hostile_names_are_text_never_markup(page: Any, server: Server) -> None:
    with server.api() as api:
        exp = api.post(
            "/api/experiments",
            json={
                "name": HOSTILE,
                "algorithms": ["RandomPolicy"],
                "seeds": [0],
                "settings": {"iterations": 1_000_000},
            },
        ).json()
        api.post(f"/api/runs/{exp['runs'][0]['id']}/cancel")
    page.goto(f"{server.url}/runs?experiment_id={exp['id']}")
    cell = page.locator("#runs tbody tr td[data-col=experiment] a").first
    cell.wait_for()
    assert cell.inner_text() == HOSTILE
    assert cell.locator("img, b, script").count() == 0
    page.goto(f"{server.url}/experiments/{exp['id']}")
    page.wait_for_selector("#experiment[data-loaded=true]")
    assert page.locator("#exp-name").inner_text() == HOSTILE
    page.goto(f"{server.url}/")
    page.get_by_role("link", name=HOSTILE).wait_for()
    assert page.evaluate("window.__xss") is None


def test_cancel_and_requeue_from_the_runs_page(
    page: Any, server: Server, state: dict[str, Any]
) -> None:
    questions: list[str] = []

    def answer(dialog: Any) -> None:
        questions.append(dialog.message)
        dialog.accept()

    page.on("dialog", answer)
    with server.api() as api:
        settings = {"algorithm": "RandomPolicy", "iterations": 1_000_000}
        run = api.post("/api/runs", json={"settings": settings}).json()
    page.goto(f"{server.url}/runs?poll_ms=250")
    row = page.locator(f'#runs tbody tr[data-id="{run["id"]}"]')
    row.wait_for()
    cancel = row.get_by_role("button", name=f"Cancel run {run['id']}")
    requeue = row.get_by_role("button", name=f"Re-queue run {run['id']}")
    assert requeue.is_hidden()  # only failed or cancelled runs re-queue
    cancel.click()
    page.wait_for_selector(f'#runs tbody tr[data-id="{run["id"]}"][data-status=cancelled]')
    assert cancel.is_hidden()
    requeue.focus()  # the keyboard reaches it
    page.keyboard.press("Enter")
    page.wait_for_selector(
        f'#runs tbody tr[data-id="{run["id"]}"]:is([data-status=queued], [data-status=running])'
    )
    cancel.click()
    page.wait_for_selector(f'#runs tbody tr[data-id="{run["id"]}"][data-status=cancelled]')
    # Each was asked first, in words saying what happens.
    assert [q.split("?")[0] for q in questions] == [
        f"Cancel run {run['id']}",
        f"Re-queue run {run['id']}",
        f"Cancel run {run['id']}",
    ]
    # Filters narrow the table and live in the address bar.
    page.select_option("#f-status", "cancelled")
    page.wait_for_function(
        "() => [...document.querySelectorAll('#runs tbody tr')]"
        ".every(tr => tr.dataset.status === 'cancelled')"
    )
    assert "status=cancelled" in page.url


def test_a_hundred_runs_are_listed(page: Any, server: Server) -> None:
    with server.api() as api:
        exp = api.post(
            "/api/experiments",
            json={
                "name": "a hundred runs",
                "algorithms": ALGORITHMS,
                "seeds": list(range(25)),
                "settings": {"iterations": 1_000_000},
            },
        ).json()
        for run in exp["runs"]:  # nobody runs them: cancelled as soon as made
            api.post(f"/api/runs/{run['id']}/cancel")
    # How fast this loads is measured by bench/bench_dashboard.py, not asserted here.
    page.goto(f"{server.url}/runs?experiment_id={exp['id']}")
    page.wait_for_function("() => document.querySelectorAll('#runs tbody tr').length === 100")
