"""The experiment page's "Claims" section in Chromium, against a real server and real workers:
a small grid of the four algorithms runs to its end, and the section shows, per IM-PB cell,
the verdicts ``/api/experiments/{id}/claims`` gives, with their p values."""

from __future__ import annotations

import time
from typing import Any

import pytest

from tests.helpers.browser import SCREENSHOTS, Server, screenshot

pytestmark = pytest.mark.timeout(600)

VERDICT = {True: "holds", False: "does not hold", None: "not judged"}


def test_the_claims_section_shows_the_verdicts_per_impb_cell(
    page: Any, server: Server, workers: Any
) -> None:
    with server.api() as api:
        r = api.post(
            "/api/experiments",
            json={
                "name": "claims section",
                "algorithms": ["RandomPolicy", "SAGG-RIAC", "Random-PB", "IM-PB"],
                "seeds": [0, 1],
                "settings": {
                    "iterations": 60,
                    "evaluation": {"early": [0, 10], "every": 20, "analysis_goals": 200},
                },
                "grid": {"learner.cost_procedure": [1.0, 0.5]},
            },
        )
        assert r.status_code == 201, r.text
        exp = r.json()
        total = len(exp["runs"])
        assert total == 2 * (1 + 1 + 1 + 2)  # only IM-PB reads cost_procedure
        page.goto(f"{server.url}/experiments/{exp['id']}")
        deadline = time.monotonic() + 480
        while (
            api.get(f"/api/experiments/{exp['id']}").json()["status_counts"].get("succeeded", 0)
            < total
        ):
            assert time.monotonic() < deadline
            time.sleep(1)
        want = api.get(f"/api/experiments/{exp['id']}/claims").json()
    assert len(want["cells"]) == 2
    # The section polls every 5 s: it catches up with the finished experiment.
    page.wait_for_function(
        "() => window.impbTest.claims && window.impbTest.claims.cells.length === 2"
        " && window.impbTest.claims.cells.every(c => c.runs === 2)",
        timeout=30000,
    )
    assert page.locator("#claims-status").inner_text() == "2 IM-PB cells judged."
    # The parallel coordinates: only IM-PB reads cost_procedure, the others sit in "not read".
    axis = page.locator('#parallel g.axis[data-axis="f:learner.cost_procedure"]')
    assert "not read" in (axis.text_content() or "")
    assert page.locator("#parallel polyline").count() == 3 + 2
    # Claims in context: this experiment's size against the paper's, and a word on power.
    context = page.locator("#claims-context")
    text = context.inner_text()
    assert "This experiment: 60 iterations × 2 seeds; the paper's: 25,000 × 5." in text
    two_seeds = f"{want['context']['smallest_detectable']:.2g}"
    assert "With 2 seeds a side, Welch's test can reach p < 0.05 only for a" in text
    assert f"at least {two_seeds} standard deviations" in text
    assert f"the paper's 5: {want['context']['paper_smallest_detectable']:.2g})" in text
    assert "too small to tell" in text and "warn" in (context.get_attribute("class") or "")
    cells = page.locator("#claims-cells details.claims-cell")
    assert cells.count() == 2
    for i, cell in enumerate(want["cells"]):
        node = cells.nth(i)
        assert node.get_attribute("data-cell-key") == cell["cell_key"]
        if node.get_attribute("open") is None:  # the first cell is open, the others folded
            node.locator("summary").click()
        summary = node.locator("summary").inner_text()
        assert f"cost_procedure={cell['cell']['learner.cost_procedure']:g}" in summary
        assert "(2 runs)" in summary
        for claim in cell["claims"]:
            assert f"{claim['claim']} {VERDICT[claim['holds']]}" in summary
        compared = node.locator("p.compared").inner_text()
        assert "SAGG-RIAC (its one cell, 2 runs)" in compared
        rows = node.locator("table.claims tbody tr")
        assert rows.count() == 5
        for k, claim in enumerate(cell["claims"]):
            row = rows.nth(k)
            assert row.locator("td.verdict").inner_text() == VERDICT[claim["holds"]]
            assert row.locator("td.num").inner_text() == str(claim["comparisons"])
            assert row.locator("td.detail").inner_text() == claim["detail"]
        # Claim 2's matrix: every pair's verdict with its p (or why there is none).
        two = cell["claims"][1]
        for space, got in two["per_space"].items():
            for pair in got["pairs"]:
                text = node.locator(
                    f'table.claim2 tr[data-space="{space}"] td[data-b="{pair["b"]}"]'
                ).inner_text()
                assert text.startswith(pair["verdict"])
                if pair["p"] is not None:
                    assert "p = " in text
                else:
                    assert "exact" in text or "p n/a" in text
        # Claim 2's two readings, each with its verdict, its spaces and every pair's p.
        readings = node.locator("table.claim2-readings tbody tr")
        assert readings.count() == 2
        for k, reading in enumerate(two["readings"]):
            row = readings.nth(k)
            assert row.get_attribute("data-reading") == reading["name"]
            assert row.locator("td.verdict").inner_text() == VERDICT[reading["holds"]]
            assert row.locator("td").nth(1).inner_text() == ", ".join(reading["spaces"])
            shown = row.locator("td.p-values").inner_text()
            for key, ps in reading["p"].items():
                assert f"{key}: " in shown
                for b, p in ps.items():
                    assert (f"{b} p = " if p is not None else f"{b} p n/a") in shown
        assert [r["name"] for r in two["readings"]] == ["strict", "without Omega0"]
        assert "Omega0" not in two["readings"][1]["spaces"]
        assert "gamma=1:" in node.locator('tr[data-claim="5"] td.detail').inner_text()
    screenshot(page, "experiment-claims")
    page.locator("#claims-section").screenshot(path=str(SCREENSHOTS / "claims-section.png"))
