"""The Runs page in Chromium: chosen columns (a setting, a space's final error) kept in the
address, a name column, bulk tag, cancel and delete asked first, saved views, and a phone's
width without the page overflowing."""

from __future__ import annotations

import re
import time
from typing import Any

import pytest

from tests.helpers.browser import Server

pytestmark = pytest.mark.timeout(240)

SMALL = {"iterations": 30, "evaluation": {"early": [0, 10], "every": 10, "analysis_goals": 5}}


def _finished(server: Server, exp_id: int) -> list[dict[str, Any]]:
    """The experiment's runs once every one has succeeded (real workers run them)."""
    deadline = time.monotonic() + 180
    with server.api() as api:
        while True:
            runs = api.get("/api/runs", params={"experiment_id": exp_id}).json()["items"]
            if all(r["status"] == "succeeded" for r in runs):
                return runs
            assert not [r for r in runs if r["status"] in ("failed", "cancelled")], runs
            assert time.monotonic() < deadline, [r["status"] for r in runs]
            time.sleep(0.3)


def test_columns_names_bulk_actions_views_and_a_phone(
    page: Any, server: Server, workers: list[Any]
) -> None:
    asked: list[str] = []
    answers = {"prompt": ["kept view", "bulk-a, bulk-b"]}

    def answer(dialog: Any) -> None:
        asked.append(dialog.message)
        if dialog.type == "prompt":
            dialog.accept(answers["prompt"].pop(0))
        else:
            dialog.accept()

    page.on("dialog", answer)
    with server.api() as api:
        exp = api.post(
            "/api/experiments",
            json={
                "name": "columns study",
                "algorithms": ["SAGG-RIAC"],
                "seeds": [0],
                "settings": SMALL,
                "grid": {"learner.local_noise": [0.02, 0.1]},
            },
        ).json()
    runs = _finished(server, exp["id"])
    named = runs[0]["id"]
    with server.api() as api:
        api.patch(f"/api/runs/{named}", json={"name": "the baseline", "tags": ["paper"]})

    page.goto(f"{server.url}/runs?experiment_id={exp['id']}&poll_ms=250")
    page.locator("#runs tbody tr").nth(1).wait_for()
    # A name column of its own: the name (a link to the run) and its tags.
    name = page.locator(f'#runs tr[data-id="{named}"] td[data-col=name]')
    name.get_by_role("link", name="the baseline").wait_for()
    assert "paper" in name.inner_text()

    # Columns: the arm tip's final error (its label, its code in the tooltip) and a setting.
    page.locator("#columns-chooser summary").click()
    page.locator('#cols-errors input[data-col="error:Omega0"]').check()
    page.locator("#col-setting").fill("learner.nosuch")
    page.locator("#col-add").click()
    assert "not a setting" in page.locator("#col-setting-error").inner_text()
    page.locator("#col-setting").fill("learner.local_noise")
    page.locator("#col-setting").press("Enter")
    page.locator("#columns-chooser summary").click()
    header = page.locator('#runs th[data-col="error:Omega0"]')
    assert header.inner_text() == "arm tip error"
    assert header.get_attribute("title").startswith("Omega0")
    page.locator('#runs th[data-col="learner.local_noise"]').wait_for()
    assert re.search(r"cols=[^&]*error%3AOmega0", page.url) and "learner.local_noise" in page.url
    by_id = {r["id"]: r for r in runs}
    page.wait_for_function(
        "() => [...document.querySelectorAll('#runs td[data-col=\"learner.local_noise\"]')]"
        ".every(td => td.textContent !== '–' && td.textContent !== '')"
    )
    for tr in page.locator("#runs tbody tr").all():
        run = by_id[int(tr.get_attribute("data-id"))]
        noise = tr.locator('td[data-col="learner.local_noise"]').inner_text()
        assert float(noise) == run["cell"]["learner.local_noise"]
        error = tr.locator('td[data-col="error:Omega0"]').inner_text()
        assert float(error) == pytest.approx(run["progress"]["errors"]["Omega0"], rel=5e-3)
    # A setting column sorts; the view survives a reload (it is all in the address).
    page.locator('#runs th[data-col="learner.local_noise"] button').click()
    page.wait_for_url(re.compile(r"sort=learner.local_noise"))
    page.wait_for_function(
        "() => [...document.querySelectorAll('#runs td[data-col=\"learner.local_noise\"]')]"
        ".map(td => td.textContent).join() === '0.02,0.1'"
    )
    page.goto(page.url)
    page.locator('#runs th[data-col="error:Omega0"]').wait_for()
    view_url = page.url

    # Saved views: named (the first prompt), listed, and opened from a plain list.
    page.locator("#view-save").click()
    page.wait_for_function("() => document.querySelector('#views').value === 'kept view'")
    page.goto(f"{server.url}/runs")
    page.locator("#views").select_option("kept view")
    page.locator('#runs th[data-col="learner.local_noise"]').wait_for()
    assert page.url == view_url

    # Bulk tag: both runs ticked, the tags asked for, then the question naming the runs.
    page.locator('#runs thead input[type="checkbox"]').check()
    page.get_by_role("button", name="Tag (2)…").click()
    page.wait_for_function(
        "() => [...document.querySelectorAll('#runs td[data-col=name]')]"
        ".every(td => td.textContent.includes('bulk-a') && td.textContent.includes('bulk-b'))"
    )
    with server.api() as api:
        for r in runs:
            tags = api.get(f"/api/runs/{r['id']}").json()["tags"]
            assert {"bulk-a", "bulk-b"} <= set(tags)
        assert "paper" in api.get(f"/api/runs/{named}").json()["tags"]  # added, not replaced
    assert asked[-1].startswith("Add the tags bulk-a, bulk-b to 2 runs:")
    assert all(f"#{r['id']}" in asked[-1] for r in runs)

    # Bulk cancel and delete of two long runs, each asked first in words naming them.
    with server.api() as api:
        long = [
            api.post(
                "/api/runs",
                json={
                    "settings": {"algorithm": "RandomPolicy", "iterations": 1_000_000, "seed": s}
                },
            ).json()
            for s in (1, 2)
        ]
    page.goto(f"{server.url}/runs?algorithm=RandomPolicy&status=&poll_ms=250")
    for r in long:
        page.locator(f'#runs tr[data-id="{r["id"]}"] input[type=checkbox]').check()
    page.get_by_role("button", name="Cancel (2)").click()
    for r in long:
        page.wait_for_selector(f'#runs tr[data-id="{r["id"]}"][data-status=cancelled]')
    assert asked[-1].startswith("Cancel 2 runs:") and f"#{long[0]['id']}" in asked[-1]
    page.get_by_role("button", name="Delete (2)").click()
    for r in long:
        page.locator(f'#runs tr[data-id="{r["id"]}"]').wait_for(state="detached")
    assert asked[-1].startswith("Delete 2 runs:") and "removed for good" in asked[-1]
    with server.api() as api:
        assert all(api.get(f"/api/runs/{r['id']}").status_code == 404 for r in long)

    # A phone: the page is no wider than the screen (the table scrolls inside its frame).
    page.set_viewport_size({"width": 390, "height": 844})
    page.goto(view_url)
    page.locator("#runs tbody tr").nth(1).wait_for()
    width = page.evaluate("() => document.documentElement.scrollWidth")
    assert width <= 390, f"the page is {width} px wide at 390 px"
    assert page.locator(".table-wrap").evaluate("n => n.scrollWidth > n.clientWidth")
