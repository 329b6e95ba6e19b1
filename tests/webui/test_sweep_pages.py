"""The grid, the experiment by cell, comparison and the run list's tools in Chromium, against
a real server with real workers.

A 2 x 3 grid x 4 algorithms x 3 seeds experiment (72 short runs) is launched from the form and
followed to its end; its page by cell is read, two of its runs compared. Screenshots go to
test-artifacts/screenshots/ (docs/screenshots/ with IMPB_UPDATE_SCREENSHOTS=1).
"""

from __future__ import annotations

import re
import time
from typing import Any

import pytest
from scipy import stats

from tests.helpers.browser import Server, screenshot, tick_algorithms

pytestmark = pytest.mark.timeout(600)

ALGORITHMS = ["RandomPolicy", "SAGG-RIAC", "Random-PB", "IM-PB"]
GRID = {"learner.gamma": [1.2, 1.5], "learner.max_random_size": [3, 4, 5]}


@pytest.fixture(scope="module")
def state() -> dict[str, Any]:
    return {}


def _fill(page: Any, path: str, value: str) -> None:
    page.locator(f'[data-path="{path}"]').fill(value)


def test_a_bad_grid_value_shows_at_its_field(page: Any, server: Server) -> None:
    page.goto(f"{server.url}/launch")
    _fill(page, "name", "bad grid")
    _fill(page, "settings.learner.gamma", "1.2, -1")
    assert "2 cells" in page.locator("#grid-preview").inner_text()
    # A list setting's alternatives are separated by |.
    _fill(page, "settings.evaluation.analysis_spaces", "0, 1 | 0, 1, 2")
    preview = page.locator("#grid-preview").inner_text()
    assert "evaluation.analysis_spaces (2)" in preview and "4 cells" in preview
    page.get_by_role("button", name="Launch").click()
    err = page.locator("#err-settings-learner-gamma")
    err.wait_for(state="visible")
    assert "greater than 0" in err.inner_text()
    with server.api() as api:
        assert api.get("/api/experiments", params={"q": "bad grid"}).json()["total"] == 0


def test_launch_a_grid_from_the_form_and_read_it_by_cell(
    page: Any, server: Server, workers: Any, state: dict[str, Any]
) -> None:
    page.goto(f"{server.url}/launch")
    _fill(page, "name", "gamma x random sizes")
    tick_algorithms(page, ALGORITHMS)
    _fill(page, "seeds", "3")
    _fill(page, "settings.iterations", "120")
    _fill(page, "settings.evaluation.early", "0, 30")
    _fill(page, "settings.evaluation.every", "60")
    _fill(page, "settings.evaluation.analysis_goals", "500")
    _fill(page, "settings.learner.gamma", "1.2, 1.5")
    _fill(page, "settings.learner.max_random_size", "3, 4, 5")
    preview = page.locator("#grid-preview").inner_text()
    assert "6 cells" in preview and "72 runs" in preview
    screenshot(page, "grid-launch")
    # From the keyboard: after a full-page screenshot Playwright's mouse clicks land nowhere
    # in this Chromium (the page itself takes clicks, as the other tests show).
    page.get_by_role("button", name="Launch").press("Enter")
    page.wait_for_url(re.compile(r"/experiments/\d+$"))
    exp_id = int(page.url.rsplit("/", 1)[1])
    state["experiment_id"] = exp_id
    with server.api() as api:
        exp = api.get(f"/api/experiments/{exp_id}").json()
        assert exp["grid"] == GRID
        assert api.get("/api/runs", params={"experiment_id": exp_id}).json()["total"] == 72
    deadline = time.monotonic() + 480
    progress = page.locator("#exp-progress")
    while progress.get_attribute("data-done") != "72":
        assert time.monotonic() < deadline, progress.inner_text()
        time.sleep(1)
    with server.api() as api:
        runs = api.get("/api/runs", params={"experiment_id": exp_id, "limit": 100}).json()
        assert {r["status"] for r in runs["items"]} == {"succeeded"}
        table = api.get(f"/api/experiments/{exp_id}/cells").json()
    # The page catches up (it polls every 3 s): 24 rows, all done.
    page.wait_for_function(
        "() => window.impbTest.cells && window.impbTest.cells.table.rows.every(r => r.done === 3)",
        timeout=20000,
    )
    rows = page.locator("#cell-table tbody tr")
    assert rows.count() == 4 * 6
    assert page.locator("#exp-progress").inner_text().startswith("72 of 72 runs done")
    # Best per column marked, where the API says.
    best_key = table["best"]["global"][0]
    marked = page.evaluate(
        """(key) => [...document.querySelectorAll('#cell-table tbody tr')]
            .find(tr => tr.dataset.key === key).querySelectorAll('td.best').length""",
        best_key,
    )
    assert marked >= 1
    # The chart shows the best cell of each algorithm; ticking a row adds its line.
    lines = lambda: page.evaluate(  # noqa: E731
        "window.impbTest.charts.cells.series"
        ".filter(s => s.label && !/ band (high|low)$/.test(s.label)).length - 1"
    )
    assert lines() == 4
    data = page.evaluate("window.impbTest.charts.cells.data")
    group = next(iter(v for k, v in page.evaluate("window.impbTest.cells.curves.groups").items()))
    assert data[0] == sorted(set(data[0])) and group["iterations"][-1] == 120
    unticked = page.locator("#cell-table tbody tr input[type=checkbox]:not(:checked)").first
    unticked.check()
    page.wait_for_function(
        "() => (window.impbTest.charts.cells?.series ?? [])"
        ".filter(s => s.label && !/ band (high|low)$/.test(s.label))"
        ".length - 1 === 5"
    )
    # Sort by the global column: ascending means.
    page.locator('#cell-table th[data-key="c:global"] button').click()
    means = page.evaluate(
        """() => [...document.querySelectorAll('#cell-table tbody tr')].map(tr =>
            window.impbTest.cells.table.rows
                .find(r => r.key === tr.dataset.key).final.global.mean)"""
    )
    assert means == sorted(means)
    assert page.locator('#cell-table th[data-key="c:global"]').get_attribute("aria-sort") == (
        "ascending"
    )
    # Two factors: the settings-vs-error view draws one chart per factor.
    assert page.locator("#factors-section").is_visible()
    assert page.evaluate("['factor-0', 'factor-1'].every(k => window.impbTest.charts[k])")
    # Key settings: every setting the grid varies, with its values.
    key = lambda path: page.locator(f'#exp-key-settings [data-path="{path}"] dd').inner_text()  # noqa: E731
    assert key("learner.gamma") == "1.2 | 1.5"
    assert key("learner.max_random_size") == "3 | 4 | 5"
    assert key("iterations") == "120"
    assert key("design") == "every combination of the values"
    # The paper's figures follow the cells ticked: one line per (algorithm, cell), never one
    # per algorithm pooling the grid's settings; the same lines as the cells' chart.
    cell_lines = (
        "window.impbTest.charts.cells.series.slice(1).map(s => s.label)"
        ".filter(l => l && !/ band (high|low)$/.test(l))"
    )
    glob_lines = cell_lines.replace("impbTest.charts.cells", "impbTest.charts['curve-global']")
    # Either chart may still be absent (drawn after the page's data): wait for both as well.
    both_drawn = "window.impbTest.charts.cells && window.impbTest.charts['curve-global']"
    page.wait_for_function(f"() => {both_drawn} && {glob_lines}.length === 5")
    assert page.evaluate(glob_lines) == page.evaluate(cell_lines)
    assert all(" · gamma=" in label for label in page.evaluate(glob_lines))
    drawn = page.evaluate("window.impbTest.charts['curve-global'].data")
    shown_key = page.evaluate("window.impbTest.cellsShown.keys[0]")
    group = page.evaluate("(k) => window.impbTest.cells.curves.groups[k]", shown_key)
    assert len(drawn[0]) == len(group["iterations"])  # the cells share their schedule here
    assert drawn[1] == pytest.approx(group["global"]["mean"])
    hist = page.evaluate("window.impbTest.charts['hist-Omega0'].series.slice(1).map(s => s.label)")
    assert len(hist) == 5 and all(" · gamma=" in label for label in hist)
    assert page.locator("#final-table").is_hidden() and page.locator("#final-note").is_visible()
    page.locator("#cells-none").click()
    page.wait_for_function("() => !window.impbTest.charts['curve-global']")
    assert "No cell chosen" in page.locator("#chart-global").inner_text()
    page.locator("#cells-best").click()
    # The chart is drawn again after the click: until then it is absent, not yet of 4 lines.
    page.wait_for_function(
        f"() => window.impbTest.charts['curve-global'] && {glob_lines}.length === 4"
    )
    csv_href = page.locator("#cells-csv").get_attribute("href")
    with server.api() as api:
        text = api.get(csv_href).text
    assert text.splitlines()[0].startswith("algorithm,learner.gamma,learner.max_random_size,runs")
    assert len(text.splitlines()) == 1 + 24
    page.locator('#cell-table th[data-key="algorithm"] button').click()
    screenshot(page, "experiment-cells")


def test_compare_two_runs_of_the_grid(page: Any, server: Server, state: dict[str, Any]) -> None:
    if "experiment_id" not in state:
        pytest.skip("the grid was not launched")
    exp_id = state["experiment_id"]
    page.goto(f"{server.url}/runs?experiment_id={exp_id}&algorithm=IM-PB&sort=seed")
    page.wait_for_function("() => document.querySelectorAll('#runs tbody tr').length === 18")
    boxes = page.locator("#runs tbody tr input[type=checkbox]")
    picked = [int(page.locator("#runs tbody tr").nth(i).get_attribute("data-id")) for i in (0, 7)]
    boxes.nth(0).check()
    boxes.nth(7).check()
    page.get_by_role("button", name="Compare selected (2)").click()
    page.wait_for_url(re.compile(r"/compare\?runs=\d+,\d+$"))
    assert page.url.endswith(f"runs={picked[0]},{picked[1]}")
    page.wait_for_selector("#compare[data-loaded=true]")
    chart = page.evaluate("window.impbTest.charts.compare.series.map(s => s.label)")
    assert len(chart) == 3
    with server.api() as api:
        a, b = (api.get(f"/api/runs/{i}/curves").json() for i in picked)
    drawn = page.evaluate("window.impbTest.charts.compare.data")
    assert drawn[1] == pytest.approx(a["global"]) and drawn[2] == pytest.approx(b["global"])
    differing = page.evaluate(
        "[...document.querySelectorAll('#cmp-settings tr.differs')].map(tr => tr.dataset.path)"
    )
    assert ("seed" in differing and "learner.gamma" not in differing) or "seed" in differing
    assert "algorithm" not in differing
    same = page.locator('#cmp-settings tr[data-path="algorithm"]')
    assert same.get_attribute("class") is None
    screenshot(page, "compare")
    # A run's page shows the grid's settings among its key settings.
    with server.api() as api:
        run = api.get(f"/api/runs/{picked[1]}").json()
    rpage = page.context.new_page()
    rpage.goto(f"{server.url}/runs/{picked[1]}")
    rpage.wait_for_selector('#run-key-settings [data-path="learner.gamma"]')
    rkey = lambda path: rpage.locator(f'#run-key-settings [data-path="{path}"] dd').inner_text()  # noqa: E731
    assert rkey("learner.gamma") == str(run["cell"]["learner.gamma"])
    assert rkey("learner.max_random_size") == str(run["cell"]["learner.max_random_size"])
    assert rkey("seed") == str(run["seed"]) and rkey("algorithm") == "IM-PB"
    screenshot(rpage, "run-key-settings")
    rpage.close()
    page.locator("#only-diff").check()
    shown = page.locator("#cmp-settings tbody tr").count()
    assert shown == len(differing)
    # The address is the link: opened afresh, the same comparison.
    page.goto(page.url)
    page.wait_for_selector("#compare[data-loaded=true]")
    assert page.locator("#cmp-items li").count() == 2


def test_parallel_coordinates_of_the_grid_brush_the_table(
    page: Any, server: Server, state: dict[str, Any]
) -> None:
    if "experiment_id" not in state:
        pytest.skip("the grid was not launched")
    exp_id = state["experiment_id"]
    with server.api() as api:
        table = api.get(f"/api/experiments/{exp_id}/cells").json()
    page.goto(f"{server.url}/experiments/{exp_id}")
    page.wait_for_selector("#parallel svg.parallel")
    link = page.locator("#compare-cells-link").get_attribute("href")
    assert link == f"/compare?experiments={exp_id}"  # its cells side by side
    # An axis per setting the grid varies and per final error; a line per (algorithm, cell).
    axes = page.evaluate(
        "[...document.querySelectorAll('#parallel g.axis')].map(g => g.dataset.axis)"
    )
    assert axes == [*(f"f:{f}" for f in GRID), *(f"c:{c}" for c in table["columns"])]
    lines = page.locator("#parallel polyline")
    assert lines.count() == len(table["rows"]) == 24
    assert {lines.nth(i).get_attribute("data-key") for i in range(24)} == {
        r["key"] for r in table["rows"]
    }
    # A setting's axis has a tick per value of the grid, in order from the bottom.
    for path, values in GRID.items():
        ticks = page.evaluate(
            "(k) => [...document.querySelector(`#parallel g.axis[data-axis='${k}']`)"
            ".querySelectorAll('text.tick-label')].map(t => [t.textContent, +t.getAttribute('y')])",
            f"f:{path}",
        )
        assert [t for t, _ in sorted(ticks, key=lambda t: -t[1])] == [f"{v:g}" for v in values]
    # Drag along the global error's axis, from its top (the largest errors) to its middle.
    page.locator("#parallel-figure").scroll_into_view_if_needed()
    hit = page.locator('#parallel rect.hit[data-axis="c:global"]').bounding_box()
    x = hit["x"] + hit["width"] / 2
    page.mouse.move(x, hit["y"] + 6)
    page.mouse.down()
    page.mouse.move(x, hit["y"] + hit["height"] * 0.45, steps=6)
    page.mouse.up()
    page.wait_for_function("() => window.impbTest.parallel && window.impbTest.parallel.keys")
    brush = page.evaluate("window.impbTest.parallel.ranges['c:global']")
    assert brush["lo"] < brush["hi"]
    lo, hi = brush["lo"], brush["hi"]
    want = {r["key"] for r in table["rows"] if lo <= r["final"]["global"]["mean"] <= hi}
    assert 0 < len(want) < 24
    shown = lambda: {  # noqa: E731
        k
        for k in page.evaluate(
            "[...document.querySelectorAll('#cell-table tbody tr')].map(tr => tr.dataset.key)"
        )
    }
    assert shown() == want
    assert page.locator("#parallel polyline.dimmed").count() == 24 - len(want)
    assert f"{len(want)} of 24 rows" in page.locator("#parallel-status").inner_text()
    # A second range, on gamma, keeps the rows inside both.
    hit = page.locator('#parallel rect.hit[data-axis="f:learner.gamma"]').bounding_box()
    x = hit["x"] + hit["width"] / 2
    page.mouse.move(x, hit["y"] + 1)
    page.mouse.down()
    page.mouse.move(x, hit["y"] + 14, steps=4)  # around the top value only
    page.mouse.up()
    page.wait_for_function("() => 'f:learner.gamma' in window.impbTest.parallel.ranges")
    top_gamma = page.evaluate("window.impbTest.parallel.ranges['f:learner.gamma'].values")
    assert top_gamma == [max(GRID["learner.gamma"])]
    both = {
        r["key"]
        for r in table["rows"]
        if r["key"] in want and r["cell"].get("learner.gamma") == top_gamma[0]
    }
    assert shown() == both
    screenshot(page, "parallel-coordinates", of=page.locator("#cells-section"))
    # A click on an axis clears its range; the button clears them all.
    page.locator('#parallel rect.hit[data-axis="f:learner.gamma"]').click()
    page.wait_for_function("() => !('f:learner.gamma' in window.impbTest.parallel.ranges)")
    assert shown() == want
    page.locator("#parallel-clear").click()
    page.wait_for_function("() => window.impbTest.parallel.keys === null")
    assert len(shown()) == 24 and page.locator("#parallel polyline.dimmed").count() == 0
    assert page.locator("#parallel-clear").is_hidden()


def test_compare_experiments_by_cell_every_space_and_welch(
    page: Any, server: Server, workers: Any, state: dict[str, Any]
) -> None:
    if "experiment_id" not in state:
        pytest.skip("the grid was not launched")
    grid_id = state["experiment_id"]
    with server.api() as api:
        other = api.post(
            "/api/experiments",
            json={
                "name": "IM-PB alone",
                "algorithms": ["IM-PB"],
                "seeds": [0, 1, 2],
                "settings": {
                    "iterations": 120,
                    "evaluation": {"early": [0, 30], "every": 60, "analysis_goals": 500},
                },
            },
        ).json()
        deadline = time.monotonic() + 300
        while api.get(f"/api/experiments/{other['id']}").json()["status_counts"].get(
            "succeeded", 0
        ) < len(other["runs"]):
            assert time.monotonic() < deadline
            time.sleep(1)
        want = api.get("/api/compare", params={"experiments": f"{grid_id},{other['id']}"}).json()
        cell_curves = api.get(f"/api/experiments/{grid_id}/cell-curves").json()["groups"]
    page.goto(f"{server.url}/compare?experiments={grid_id},{other['id']}")
    page.wait_for_selector("#compare[data-loaded=true]")
    # One line per (experiment, algorithm, cell): the grid's 24 cells and the other's one.
    lines = page.evaluate("window.impbTest.compare.lines")
    assert len(lines) == 24 + 1 and page.locator("#cmp-final tbody tr").count() == 25
    grid_lines = [ln for ln in lines if ln["experiment_id"] == grid_id]
    assert all(" · gamma=" in ln["label"] for ln in grid_lines)  # never pooled
    # Every space at once: a chart per space and global, each drawing the lines ticked.
    columns = want["columns"]
    assert len(columns) > 2 and columns[-1] == "global"
    drawn_lines = (
        "(k) => window.impbTest.charts[k].series.slice(1).map(s => s.label)"
        ".filter(l => l && !/ band (high|low)$/.test(l))"
    )
    ticked = page.locator("#cmp-final tbody tr input[type=checkbox]:checked").count()
    assert 5 <= ticked < 25  # many lines: the best cell per (experiment, algorithm) at first
    keys = ["compare", *[f"compare-{c}" for c in columns[:-1]]]
    first = page.evaluate(drawn_lines, "compare")
    assert len(first) == ticked
    for key in keys:
        assert page.evaluate(drawn_lines, key) == first
    assert page.locator("#cmp-charts figure").count() == len(columns)
    # A grid line's curve is its cell's mean over seeds, as the experiment page draws it.
    shown = next(ln for ln in grid_lines if f"{ln['label']} ({ln['runs']})" in first)
    group = cell_curves[shown["key"].split(" ", 2)[2]]
    data = page.evaluate("window.impbTest.charts.compare.data")
    x = page.evaluate("window.impbTest.charts.compare.impbX")  # data[0] may be on a log scale
    series = page.evaluate("window.impbTest.charts.compare.series.map(s => s.label)")
    at = series.index(f"{shown['label']} ({shown['runs']})")
    assert x == group["iterations"] and data[at] == pytest.approx(group["global"]["mean"])
    # The table of final errors: mean ± std, Δ from the reference (the first line) and p.
    ref = want["reference"]
    assert ref == lines[0]["key"]
    rows = page.locator("#cmp-final tbody tr")  # in the lines' order (keys hold quotes)
    assert rows.nth(1).get_attribute("data-key") == lines[1]["key"]
    row = rows.nth(1).locator('td[data-column="global"]')
    d = want["differences"][lines[1]["key"]]["global"]
    text = row.inner_text()
    a, b = lines[1]["final"]["global"], lines[0]["final"]["global"]
    assert d["difference"] == pytest.approx(a["mean"] - b["mean"])
    p = stats.ttest_ind(a["values"], b["values"], equal_var=False).pvalue
    assert d["p"] == pytest.approx(p, rel=1e-9)
    assert "Δ " in text and "p = " in text
    assert rows.nth(0).get_attribute("class") == "reference"
    # Another reference: the address keeps it, the differences are taken from it.
    other_key = lines[-1]["key"]
    page.locator("#cmp-reference").select_option(other_key)
    page.wait_for_function(
        "(k) => window.impbTest.compare.reference === k && "
        "document.querySelector('#compare').dataset.loaded === 'true'",
        arg=other_key,
    )
    assert "reference=" in page.url
    got = page.evaluate("window.impbTest.compare.differences")
    assert set(got) == {ln["key"] for ln in lines} - {other_key}
    a, b = lines[1]["final"]["global"], lines[-1]["final"]["global"]
    p = stats.ttest_ind(a["values"], b["values"], equal_var=False).pvalue
    assert got[lines[1]["key"]]["global"]["p"] == pytest.approx(p, rel=1e-9)
    assert rows.nth(24).get_attribute("class") == "reference"
    assert rows.nth(0).get_attribute("class") is None
    # Ticking a line draws it on every chart.
    boxes = page.locator("#cmp-final tbody tr input[type=checkbox]")
    off = next(i for i in range(25) if not boxes.nth(i).is_checked())
    boxes.nth(off).click()  # the table is drawn anew: the row's new box is ticked
    assert boxes.nth(off).is_checked()
    for key in keys:
        assert len(page.evaluate(drawn_lines, key)) == ticked + 1
    screenshot(page, "compare-cells", of=page.locator("section[aria-labelledby=h-cmp-final]"))
    page.goto(page.url)
    page.wait_for_selector("#compare[data-loaded=true]")
    assert page.evaluate("window.impbTest.compare.reference") == other_key


def test_run_list_sorts_searches_tags_and_deletes(page: Any, server: Server) -> None:
    with server.api() as api:
        exp = api.post(
            "/api/experiments",
            json={
                "name": "list tools",
                "algorithms": ["RandomPolicy"],
                "seeds": list(range(130)),
                "settings": {"iterations": 1_000_000},
            },
        ).json()
        api.post(f"/api/experiments/{exp['id']}/cancel")
    page.goto(f"{server.url}/runs?experiment_id={exp['id']}")
    page.wait_for_function("() => document.querySelector('#runs tbody').dataset.total === '130'")
    assert page.locator("#runs tbody tr").count() == 100
    # Newest first by default (the page's order, not the API's).
    newest = max(r["id"] for r in exp["runs"])
    assert page.locator("#runs tbody tr").first.get_attribute("data-id") == str(newest)
    assert "1–100 of 130" in page.locator("#page-info").inner_text()
    page.get_by_role("button", name="Next").click()
    page.wait_for_function("() => document.querySelectorAll('#runs tbody tr').length === 30")
    assert "offset=100" in page.url
    # Sort by seed, then down.
    page.locator('#runs th[data-sort="seed"] button').click()
    page.wait_for_function(
        "() => document.querySelector('#runs tbody tr td[data-col=seed]').textContent === '0'"
    )
    page.locator('#runs th[data-sort="seed"] button').click()
    page.wait_for_function(
        "() => document.querySelector('#runs tbody tr td[data-col=seed]').textContent === '129'"
    )
    assert "sort=-seed" in page.url
    # Tag and annotate a run from its Edit dialog; then find it by search and by tag.
    first = page.locator("#runs tbody tr").first
    run_id = first.get_attribute("data-id")
    first.get_by_role("button", name=f"Edit run {run_id}").click()
    page.fill("#ed-name", "the keeper")
    page.fill("#ed-tags", "keep, paper")
    page.fill("#ed-notes", "look at seed 129 again")
    page.get_by_role("button", name="Save", exact=True).click()  # not "Save view"
    page.wait_for_selector(f'#runs tbody tr[data-id="{run_id}"] .tag')
    page.fill("#f-q", "look at seed")
    page.wait_for_function("() => document.querySelectorAll('#runs tbody tr').length === 1")
    page.fill("#f-q", "")
    page.fill("#f-tag", "paper")
    page.wait_for_function("() => document.querySelectorAll('#runs tbody tr').length === 1")
    assert page.locator("#runs tbody tr").first.get_attribute("data-id") == run_id
    page.fill("#f-tag", "")
    # A list setting filters as the whole list, in brackets beside other settings.
    page.fill("#f-settings", "world.reset_angles=[0, 0, 0], evaluation.early=[0, 1000]")
    # The list answers and the address follows (both debounced: wait for the two together, not
    # for a total of 0 that an earlier filter may have shown for a moment).
    page.wait_for_function(
        "() => document.querySelector('#runs tbody').dataset.total === '0' && "
        "decodeURIComponent(location.search.replace(/\\+/g, ' '))"
        ".includes('world.reset_angles=[0, 0, 0]&evaluation.early=[0, 1000]')"
    )
    search = page.evaluate("() => decodeURIComponent(location.search.replace(/\\+/g, ' '))")
    assert "world.reset_angles=[0, 0, 0]&evaluation.early=[0, 1000]" in search, search
    with server.api() as api:
        early = api.get(f"/api/runs/{run_id}").json()["settings"]["evaluation"]["early"]
    page.fill(
        "#f-settings",
        f"world.reset_angles=[0, 0, 0], evaluation.early=[{', '.join(map(str, early))}]",
    )
    page.wait_for_function("() => document.querySelector('#runs tbody').dataset.total === '130'")
    # A setting filter that is not one answers in the page.
    page.fill("#f-settings", "learner.nope=1")
    page.locator("#filter-error").wait_for(state="visible")
    assert "learner.nope" in page.locator("#filter-error").inner_text()
    page.fill("#f-settings", "")
    page.locator("#filter-error").wait_for(state="hidden")
    # Delete asks first; dismissed, nothing happens; accepted, the run is gone.
    page.once("dialog", lambda d: d.dismiss())
    row = page.locator(f'#runs tbody tr[data-id="{run_id}"]')
    row.get_by_role("button", name=f"Delete run {run_id}").click()
    time.sleep(0.5)
    with server.api() as api:
        assert api.get(f"/api/runs/{run_id}").status_code == 200
    page.once("dialog", lambda d: d.accept())
    row.get_by_role("button", name=f"Delete run {run_id}").click()
    row.wait_for(state="detached")
    with server.api() as api:
        assert api.get(f"/api/runs/{run_id}").status_code == 404


def test_experiment_edit_cancel_and_delete(page: Any, server: Server) -> None:
    with server.api() as api:
        exp = api.post(
            "/api/experiments",
            json={
                "name": "to delete",
                "algorithms": ["RandomPolicy"],
                "seeds": [0, 1],
                "settings": {"iterations": 1_000_000},
            },
        ).json()
    page.goto(f"{server.url}/experiments/{exp['id']}")
    page.wait_for_selector("#experiment[data-loaded=true]")
    page.get_by_role("button", name="Edit name, tags, notes").click()
    page.fill("#ed-name", "renamed")
    page.fill("#ed-tags", "old")
    page.get_by_role("button", name="Save").click()
    page.wait_for_function("() => document.getElementById('exp-name').textContent === 'renamed'")
    assert page.locator("#exp-tags .tag").inner_text() == "old"
    page.once("dialog", lambda d: d.accept())
    page.get_by_role("button", name="Cancel all runs").click()
    page.wait_for_function(
        "() => document.getElementById('exp-progress').dataset.done === '2'", timeout=15000
    )
    page.once("dialog", lambda d: d.accept())
    page.get_by_role("button", name="Delete experiment").click()
    page.wait_for_url(f"{server.url}/")
    with server.api() as api:
        assert api.get(f"/api/experiments/{exp['id']}").status_code == 404


def test_extend_a_grid_from_its_page(page: Any, server: Server) -> None:
    """More seeds and more values from the experiment page: only the missing runs are queued,
    the key settings and the table by cell follow; a bad value answers in the page."""
    with server.api() as api:
        exp = api.post(
            "/api/experiments",
            json={
                "name": "to extend",
                "algorithms": ["RandomPolicy"],
                "seeds": [0],
                "settings": {"iterations": 1_000_000},
                "grid": {"learner.gamma": [1.2]},
            },
        ).json()
        api.post(f"/api/experiments/{exp['id']}/cancel")  # no worker spends time on these
    page.goto(f"{server.url}/experiments/{exp['id']}")
    page.wait_for_selector("#experiment[data-loaded=true]")
    page.locator("#extend summary").click()
    page.fill("#x-seeds", "1")
    page.locator('#x-factors input[data-path="learner.gamma"]').fill("1.5")
    page.get_by_role("button", name="Queue the missing runs").click()
    page.wait_for_function(
        "() => document.getElementById('extend-status').textContent === '3 runs added.'"
    )
    with server.api() as api:
        api.post(f"/api/experiments/{exp['id']}/cancel")
        got = api.get(f"/api/experiments/{exp['id']}").json()
        runs = api.get("/api/runs", params={"experiment_id": exp["id"]}).json()
    assert got["grid"] == {"learner.gamma": [1.2, 1.5]} and got["seeds"] == [0, 1]
    assert runs["total"] == 4
    key = '#exp-key-settings [data-path="learner.gamma"] dd'
    page.wait_for_function(f"() => document.querySelector('{key}').textContent === '1.2 | 1.5'")
    page.wait_for_function("() => document.querySelectorAll('#cell-table tbody tr').length === 2")
    page.locator('#x-factors input[data-path="learner.gamma"]').fill("-1")
    page.get_by_role("button", name="Queue the missing runs").click()
    page.wait_for_function(
        "() => document.getElementById('extend-status').textContent.startsWith('Not extended')"
    )
    assert "learner.gamma" in page.locator("#extend-status").inner_text()


def test_a_one_at_a_time_experiment_says_so_on_its_page(page: Any, server: Server) -> None:
    with server.api() as api:
        exp = api.post(
            "/api/experiments",
            json={
                "name": "one at a time",
                "algorithms": ["IM-PB"],
                "seeds": [0],
                "settings": {"iterations": 1_000_000},
                "grid": {"learner.gamma": [1.2, 1.5, 2.0], "learner.cost_procedure": [1, 2]},
                "design": "one-at-a-time",
            },
        ).json()
        api.post(f"/api/experiments/{exp['id']}/cancel")  # no worker spends time on these
        assert api.get("/api/runs", params={"experiment_id": exp["id"]}).json()["total"] == 4
    page.goto(f"{server.url}/experiments/{exp['id']}")
    page.wait_for_selector("#experiment[data-loaded=true]")
    key = lambda path: page.locator(f'#exp-key-settings [data-path="{path}"] dd').inner_text()  # noqa: E731
    assert key("design") == "one at a time from the first values"
    assert key("learner.gamma") == "1.2 | 1.5 | 2"
