"""Dark mode (the system's choice, the header's switch, the charts with it), the one number
format (numbers.js, and no page script formatting numbers its own way), the spaces' labels in
legends and headers, and the grid table's global column in view at a laptop's width."""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from typing import Any

import pytest

from tests.helpers.browser import ROOT, Server, login_link
from webui.assets import VERSIONED_URL

pytestmark = pytest.mark.timeout(240)

JS = ROOT / "webui" / "static" / "js"
SMALL = {"iterations": 30, "evaluation": {"early": [0, 10], "every": 10, "analysis_goals": 5}}


def _luminance(css: str) -> float:
    r, g, b = (int(v) for v in re.findall(r"\d+", css)[:3])
    return (0.2126 * r + 0.7152 * g + 0.0722 * b) / 255


@pytest.fixture
def dark_page(browser: Any, server: Server) -> Iterator[Any]:
    """A logged-in page whose system prefers dark."""
    context = browser.new_context(viewport={"width": 1280, "height": 860}, color_scheme="dark")
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda exc: errors.append(str(exc)))
    pg.goto(login_link(server))
    try:
        yield pg
        assert not errors, f"JavaScript errors: {errors}"
    finally:
        context.close()


def test_dark_mode_follows_the_system_and_the_switch_charts_included(
    dark_page: Any, server: Server, workers: list[Any]
) -> None:
    page = dark_page
    with server.api() as api:
        run = api.post(
            "/api/runs", json={"settings": {**SMALL, "algorithm": "RandomPolicy", "seed": 3}}
        ).json()
        deadline = time.monotonic() + 180
        while api.get(f"/api/runs/{run['id']}").json()["status"] != "succeeded":
            assert time.monotonic() < deadline, "the run did not finish"
            time.sleep(0.3)
    page.goto(f"{server.url}/runs/{run['id']}")
    page.wait_for_selector("#run[data-loaded=true]")
    page.wait_for_function("() => window.impbTest.charts['run-curves']")
    chart = """() => { const u = window.impbTest.charts['run-curves'];
        const g = u.series.findIndex(s => s.label === 'global');
        return { axis: u.axes[1].stroke(u, 1), global: u.series[g].stroke(u, g),
                 labels: u.series.slice(1).map(s => s.label),
                 bg: getComputedStyle(document.documentElement).backgroundColor,
                 fg: getComputedStyle(document.body).color }; }"""
    dark = page.evaluate(chart)
    # The system says dark: the page and its chart are dark, the global line light.
    assert _luminance(dark["bg"]) < 0.2 and _luminance(dark["fg"]) > 0.7, dark
    assert dark["axis"] == "#c9d1de" and dark["global"] == "#e3e8f1"
    # The legend names the spaces by their labels (arm tip, pen, ...), not Omega0..5.
    assert dark["labels"][:2] == ["arm tip", "pen"] and not any(
        lb.startswith("Omega") for lb in dark["labels"]
    )
    assert page.locator("#theme").input_value() == "system"
    # The switch pins light: the page and the chart follow at once, and after a reload.
    page.locator("#theme").select_option("light")
    light = page.evaluate(chart)
    assert _luminance(light["bg"]) > 0.9 and light["axis"] == "#1d2330"
    assert light["global"] == "#000000"
    page.reload()
    page.wait_for_function("() => window.impbTest.charts['run-curves']")
    assert page.locator("#theme").input_value() == "light"
    assert _luminance(page.evaluate(chart)["bg"]) > 0.9
    # And dark again, on another page too (the choice is the browser's, not the page's).
    page.locator("#theme").select_option("dark")
    page.goto(f"{server.url}/runs")
    page.locator("#runs tbody tr").first.wait_for()
    assert page.evaluate("document.documentElement.dataset.theme") == "dark"
    bg = page.evaluate("getComputedStyle(document.documentElement).backgroundColor")
    cell = page.locator("#runs tbody td").first.evaluate("n => getComputedStyle(n).color")
    assert _luminance(bg) < 0.2 and _luminance(cell) > 0.6


def test_one_number_format(page: Any, server: Server) -> None:
    """numbers.js formats every value and count the same way on every page."""
    page.goto(f"{server.url}/runs")
    got = page.evaluate(
        f"""async () => {{ const n = await import('{VERSIONED_URL}/js/numbers.js');
            return [n.fmt(0.012345), n.fmt(2.5e-4), n.fmt(123456), n.fmt(1.5), n.fmt(null),
                    n.count(25000), n.count(3), n.percent(0.125)]; }}"""
    )
    assert got == ["0.0123", "2.50e-4", "1.23e+5", "1.5", "–", "25,000", "3", "12.5 %"]
    # No page script formats a number its own way (a date's local time is not a number).
    own = re.compile(r"\.(toFixed|toPrecision|toExponential)\(|toLocaleString\(")
    for path in sorted(JS.glob("*.js")):
        if path.name == "numbers.js":
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if own.search(line) and not re.search(r"\bd\.toLocaleString\(\)|new Date\(\)", line):
                pytest.fail(f"{path.name}:{n} formats a number itself: {line.strip()}")


def test_the_grid_tables_global_column_in_view_with_the_spaces_labels(
    page: Any, server: Server, workers: list[Any]
) -> None:
    """Finished cells write "mean ± std" in every space's column: the table is at its widest."""
    with server.api() as api:
        exp = api.post(
            "/api/experiments",
            json={
                "name": "wide grid",
                "algorithms": ["IM-PB"],
                "seeds": [0],
                "settings": SMALL,
                "grid": {"learner.gamma": [1.2, 1.5], "learner.local_noise": [0.02]},
            },
        ).json()
    page.goto(f"{server.url}/experiments/{exp['id']}?poll_ms=300")
    page.wait_for_function(
        """() => { const rows = [...document.querySelectorAll('#cell-table tbody tr')];
            return rows.length === 2 && rows.every(r => r.textContent.includes('1 / 1')); }""",
        timeout=180_000,
    )
    head = page.locator('#cell-table th[data-key="c:global"]')
    box = head.bounding_box()
    assert box["x"] + box["width"] <= 1280, box  # in view without scrolling the table
    value = page.locator("#cell-table tbody tr").first.locator("td.num").nth(1)
    assert "±" in value.inner_text()  # the global column's value, beside the runs done
    arm = page.locator('#cell-table th[data-key="c:Omega0"]')
    assert arm.inner_text() == "arm tip" and arm.get_attribute("title") == "Omega0"
