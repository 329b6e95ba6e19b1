"""Plugins in the dashboard, in Chromium: every installed learner appears in the launch form with
its colour and its settings (on the suite's server, whatever is installed; and on a server of its
own whose process finds a test world and learner through a distribution's metadata on its
``PYTHONPATH``, as an installed plugin package is found), the world is a choice there, the form
sends only the settings of what is chosen, and the claims panel is the arm's alone."""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Any

import pytest

from bench import loopback
from tests.helpers import registered_plugins as test_plugins
from tests.helpers.browser import ROOT, Server, login_link
from tests.helpers.procs import STARTUP_S
from webui.assets import VERSIONED_URL
from worker.learners.declarations import ALGORITHMS
from worker.plugins import registry

pytestmark = pytest.mark.timeout(240)


@pytest.fixture(scope="module")
def plugin_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A server whose process has the test world and learner installed (no workers)."""
    data_dir = tmp_path_factory.mktemp("impb-plugins")
    plugins = test_plugins.write_distribution(tmp_path_factory.mktemp("site"))
    paths = [str(plugins), str(ROOT), os.environ.get("PYTHONPATH")]
    port = loopback.free_port()
    log = data_dir / "server.log"
    proc = loopback.start_server(
        port, data_dir, log, env={"PYTHONPATH": os.pathsep.join(filter(None, paths))}
    )
    url = f"http://127.0.0.1:{port}"
    try:
        token = loopback.wait_serving(url, proc, data_dir, log, timeout=STARTUP_S)
        yield Server(url, token, data_dir)
    finally:
        loopback.stop(proc)


@pytest.fixture
def plugin_page(browser: Any, plugin_server: Server) -> Iterator[Any]:
    context = browser.new_context(viewport={"width": 1280, "height": 860})
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda exc: errors.append(str(exc)))
    pg.goto(login_link(plugin_server))
    try:
        yield pg
        assert not errors, f"JavaScript errors: {errors}"
    finally:
        context.close()


def _rgb(hex_colour: str) -> str:
    r, g, b = (int(hex_colour[i : i + 2], 16) for i in (1, 3, 5))
    return f"rgb({r}, {g}, {b})"


def check_every_learner_in_the_form(page: Any, server: Server) -> list[dict[str, Any]]:
    """Each learner of ``/api/plugins`` has its box (ticked), its colour from colours.js (its
    declared one when it declares one), a field for each of its settings, and its reads listed;
    a learner setting that not every learner reads names those that do."""
    with server.api() as api:
        learners = api.get("/api/plugins").json()["learners"]
        schema = api.get("/api/ui/settings-schema").json()
    page.goto(f"{server.url}/launch")
    colours = page.evaluate(
        f"async () => (await import('{VERSIONED_URL}/js/colours.js')).ALGORITHM_COLOURS"
    )
    boxes = page.locator('input[name="algorithms"]')
    assert boxes.evaluate_all("bs => bs.map(b => b.value)") == [lr["name"] for lr in learners]
    for lr in learners:
        label = page.locator(f'label[data-algorithm="{lr["name"]}"]')
        assert label.locator("input").is_checked()
        swatch = label.locator(".swatch")
        assert swatch.get_attribute("data-colour") == colours[lr["name"]]
        if lr["colour"]:
            assert colours[lr["name"]] == lr["colour"]
        background = swatch.evaluate("s => getComputedStyle(s).backgroundColor")
        assert background == _rgb(colours[lr["name"]])
        for setting in lr["settings_schema"]["properties"]:
            assert page.locator(f'[data-path="settings.learner.{setting}"]').count() == 1
        reads = page.locator(f'[data-reads="{lr["name"]}"] dd').text_content()
        assert all(r in reads for r in lr["reads"])
    assert len(set(colours.values())) == len(colours)
    for group in schema["groups"]:
        for f in group["fields"]:
            if "read_by" not in f or len(f["read_by"]) == len(learners):
                continue
            hint = page.locator(f'[data-field="{f["name"]}"] .read-by').inner_text()
            assert hint == f" · read by {', '.join(f['read_by']) or 'none of the algorithms'}"
    return learners


def test_every_installed_learner_appears_in_the_launch_form(page: Any, server: Server) -> None:
    learners = check_every_learner_in_the_form(page, server)
    assert {"IM-PB", "SAGG-RIAC", "Random-PB", "RandomPolicy"} <= {lr["name"] for lr in learners}
    cost = page.locator('[data-field="settings.learner.cost_procedure"] .read-by').inner_text()
    assert cost == " · read by IM-PB"


def test_a_plugin_learner_and_world_in_the_form_and_the_experiment_page(
    plugin_page: Any, plugin_server: Server
) -> None:
    page = plugin_page
    learners = check_every_learner_in_the_form(page, plugin_server)
    mine = next(lr for lr in learners if lr["name"] == test_plugins.LEARNER_NAME)
    assert mine["colour"] is None  # its colour is the palette's next free one
    temperature = page.locator('[data-field="settings.learner.temperature"] .read-by')
    assert temperature.inner_text() == f" · read by {test_plugins.LEARNER_NAME}"
    # Several worlds: a choice; the other worlds's settings hide, the learners needing what the
    # plane does not offer cannot be chosen.
    world = page.locator('[data-path="settings.world_name"]')
    options = world.evaluate("s => [...s.options].map(o => o.value)")
    assert options == test_plugins.worlds_with_the_tests()
    assert page.locator('[data-field="settings.world.width"]').is_hidden()
    world.select_option(test_plugins.WORLD_NAME)
    assert page.locator('[data-field="settings.world.floor"]').is_hidden()
    page.locator("details:has(#world-label) summary").click()
    assert page.locator('[data-field="settings.world.width"]').is_visible()
    assert page.locator("#world-label").inner_text() == "A plane (test world)"
    # The analysed spaces follow the world's own (the plane has one space).
    assert page.locator('[data-path="settings.evaluation.analysis_spaces"]').input_value() == "0"
    for name in ("IM-PB", "Random-PB"):
        box = page.locator(f'input[name="algorithms"][value="{name}"]')
        assert box.is_disabled() and not box.is_checked()
    # A learner setting only an unticked learner has is not sent (the server would refuse it).
    page.locator('[data-path="name"]').fill("plane sweep")
    page.locator('[data-path="seeds"]').fill("1")
    page.locator('[data-path="settings.iterations"]').fill("20")
    page.locator('[data-path="settings.world.width"]').fill("3")
    page.locator('[data-path="settings.learner.temperature"]').fill("0.9")
    page.locator(f'input[name="algorithms"][value="{test_plugins.LEARNER_NAME}"]').uncheck()
    assert page.locator('[data-path="settings.learner.temperature"]').is_disabled()
    for name in registry.learners():  # other installed learners (the example plugin): unticked
        box = page.locator(f'input[name="algorithms"][value="{name}"]')
        if name not in ALGORITHMS and box.count() and box.is_enabled():
            box.uncheck()
    page.get_by_role("button", name="Launch").click()
    page.wait_for_url("**/runs?experiment_id=*")
    exp_id = int(page.url.rsplit("=", 1)[1])
    with plugin_server.api() as api:
        exp = api.get(f"/api/experiments/{exp_id}").json()
        arm = api.post(
            "/api/experiments",
            json={"name": "arm", "algorithms": ["IM-PB"], "seeds": [0], "settings": {}},
        ).json()
    assert exp["algorithms"] == ["RandomPolicy", "SAGG-RIAC"]
    assert exp["settings"]["world_name"] == test_plugins.WORLD_NAME
    assert exp["settings"]["world"] == {"width": 3.0}
    assert "temperature" not in exp["settings"]["learner"]
    assert exp["settings"]["evaluation"]["analysis_spaces"] == [0]
    # The claims are the arm's: an experiment of the plane has no panel, the arm's has one.
    page.goto(f"{plugin_server.url}/experiments/{exp_id}")
    page.wait_for_selector("#experiment[data-loaded=true]")
    page.wait_for_function("() => window.impbTest.claims === null")
    assert page.locator("#claims-section").count() == 0
    fact = page.locator('#exp-key-settings [data-path="world"] dd').inner_text()
    assert fact == f"A plane (test world) ({test_plugins.WORLD_NAME})"
    page.goto(f"{plugin_server.url}/experiments/{arm['id']}")
    page.wait_for_function("() => window.impbTest.claims && window.impbTest.claims.cells")
    assert page.locator("#claims-section").is_visible()
    assert "IM-PB" in page.locator("#claims-status").inner_text()


def test_the_launch_form_has_no_world_choice_with_one_world(page: Any, server: Server) -> None:
    with server.api() as api:
        worlds = api.get("/api/plugins").json()["worlds"]
    page.goto(f"{server.url}/launch")
    choice = page.locator('[data-path="settings.world_name"]')
    assert choice.count() == (1 if len(worlds) > 1 else 0)
