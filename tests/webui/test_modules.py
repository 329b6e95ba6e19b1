"""The dashboard's scripts as ES modules (``webui/static/js``), checked in Chromium against a
real server and on their source: every page script is a module, no page leaves a global but
the one test hook (``window.impbTest``, ``hooks.js``), a page's modules all load under its
version's static path (each once), the algorithm colours come from ``colours.js``, the
explanations are the templates' text, and Biome passes the scripts.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import tomllib
import typing
from collections.abc import Iterator
from typing import Any

import pytest

from server.stores.failures import FailureKind
from tests.helpers.browser import ROOT, Server
from webui.assets import VERSIONED_URL
from worker.learners.declarations import ALGORITHMS
from worker.protocol import PACKAGE_VERSION

pytestmark = pytest.mark.timeout(240)

JS = ROOT / "webui" / "static" / "js"
WORLD_VIEWS = ROOT / "worker" / "world" / "view"  # the arm's dashboard view, in its package
BIOME = ROOT / "node_modules" / ".bin" / "biome"


@pytest.fixture(scope="module")
def grid_experiment(server: Server) -> Iterator[dict[str, Any]]:
    """An experiment with a grid, its runs cancelled at the end (no worker needs to run them)."""
    with server.api() as api:
        r = api.post(
            "/api/experiments",
            json={
                "name": "modules",
                "algorithms": ["IM-PB"],
                "seeds": [0],
                "settings": {"iterations": 30},
                "grid": {"learner.gamma": [1.2, 1.5]},
            },
        )
        assert r.status_code == 201, r.text
        exp = r.json()
        try:
            yield exp
        finally:
            api.post(f"/api/experiments/{exp['id']}/cancel")


def _pages(exp: dict[str, Any]) -> list[str]:
    run_id = exp["runs"][0]["id"]
    return [
        "/",
        "/runs",
        "/launch",
        f"/experiments/{exp['id']}",
        f"/runs/{run_id}",
        f"/compare?runs={run_id}",
        "/docs",
        "/redoc",
    ]


def test_every_page_script_is_a_module_and_leaves_one_global(
    page: Any, server: Server, grid_experiment: dict[str, Any]
) -> None:
    """The page scripts are ``type="module"`` (only the vendored bundles are classic scripts),
    and once they have run (modules run before the load event) the only ``impb`` global on the
    page is the test hook, which the pages that draw charts or state write."""
    for path in _pages(grid_experiment):
        page.goto(server.url + path)
        page.wait_for_load_state("load")
        scripts = page.evaluate(
            """() => [...document.querySelectorAll('script[src]')].map(s => ({
                path: new URL(s.src).pathname, type: s.type }))"""
        )
        ours = [s for s in scripts if "/js/" in s["path"]]
        assert ours, path
        assert all(s["type"] == "module" for s in ours), (path, scripts)
        assert all("/vendor/" in s["path"] for s in scripts if s["type"] != "module"), path
        names = page.evaluate("() => Object.keys(window).filter(k => /^impb/i.test(k))")
        assert set(names) <= {"impbTest"}, (path, names)
    # The pages that the browser tests read have the hook.
    for path in _pages(grid_experiment)[3:]:
        page.goto(server.url + path)
        page.wait_for_load_state("load")
        assert page.evaluate("() => Object.keys(window.impbTest)"), path


def test_a_pages_modules_load_once_under_its_versions_path(
    page: Any, server: Server, grid_experiment: dict[str, Any]
) -> None:
    """Every module a page loads (its scripts' relative imports included) is under the
    version's static path, so a browser's cache never mixes two versions' modules; a module
    shared by a page's scripts (common.js) is loaded once. Its other files carry the version
    in their query."""
    page.goto(f"{server.url}/experiments/{grid_experiment['id']}")
    page.wait_for_selector("#experiment[data-loaded=true]")
    loaded = page.evaluate(
        """() => performance.getEntriesByType('resource').map(e => new URL(e.name))
            .filter(u => u.pathname.startsWith('/static/')).map(u => u.pathname + u.search)"""
    )
    modules = [p for p in loaded if "/js/" in p]
    others = [p for p in loaded if "/js/" not in p]
    assert {"common.js", "charts.js", "experiment-cells.js", "hooks.js"} <= {
        m.rsplit("/", 1)[1] for m in modules
    }
    assert all(m.startswith(f"{VERSIONED_URL}/js/") for m in modules), modules
    assert sum(m.endswith("/js/common.js") for m in modules) == 1, modules
    assert others and all(p.endswith(f"?v={PACKAGE_VERSION}") for p in others), others
    response = page.request.get(f"{server.url}{VERSIONED_URL}/js/common.js")
    assert response.status == 200
    assert "javascript" in response.headers["content-type"]


def test_every_algorithm_has_its_colour_from_colours_js(page: Any, server: Server) -> None:
    """colours.js holds one distinct colour for each algorithm the server runs (its installed
    learners, ``/api/plugins``: a declared colour or the palette's next), and the charts take
    theirs from it (charts.js names no colour of its own for an algorithm)."""
    page.goto(server.url + "/")
    colours = page.evaluate(
        f"""async () => (await import('{VERSIONED_URL}/js/colours.js')).ALGORITHM_COLOURS"""
    )
    with server.api() as api:
        learners = api.get("/api/plugins").json()["learners"]
    assert sorted(colours) == sorted(lr["name"] for lr in learners)
    assert set(ALGORITHMS) <= set(colours)
    assert all(colours[lr["name"]] == lr["colour"] for lr in learners if lr["colour"])
    assert len(set(colours.values())) == len(colours)
    for path in JS.glob("*.js"):
        if path.name != "colours.js":
            text = path.read_text()
            named = [a for a in ALGORITHMS if re.search(rf'"{re.escape(a)}"\s*:\s*"#', text)]
            assert not named, f"{path.name} colours {named} itself"


def test_the_explanations_are_the_templates_text(
    page: Any, server: Server, grid_experiment: dict[str, Any]
) -> None:
    """The server renders each explanation (the figures' by-cell captions, what each failure
    kind means) into the page; the scripts only reveal it. A grid's experiment page shows the
    by-cell captions and hides the by-algorithm ones."""
    exp_page = page.request.get(f"{server.url}/experiments/{grid_experiment['id']}").text()
    assert exp_page.count('data-figures="by-cell"') == 3
    assert "ticked in the table By cell" in exp_page
    run_page = page.request.get(f"{server.url}/runs/{grid_experiment['runs'][0]['id']}").text()
    for kind in typing.get_args(FailureKind):
        assert f'<p data-kind="{kind}">' in run_page, kind
    page.goto(f"{server.url}/experiments/{grid_experiment['id']}")
    page.wait_for_selector("section[data-by-cell=true] [data-figures=by-cell]")
    for heading in ("h-global", "h-spaces", "h-hist"):
        section = page.locator(f"section[aria-labelledby={heading}]")
        assert section.get_attribute("data-by-cell") == "true"
        shown = section.locator("p[data-figures]:visible")
        assert shown.count() == 1 and shown.get_attribute("data-figures") == "by-cell"
        assert "ticked in the table By cell" in shown.inner_text()


def test_no_script_line_is_longer_than_biomes_width() -> None:
    """Biome's formatter wraps code at the line width but never splits a string: a line over it
    is prose left in a script."""
    width = json.loads((ROOT / "biome.json").read_text())["formatter"]["lineWidth"]
    ruff = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["ruff"]["line-length"]
    assert width == ruff
    long = [
        f"{path.name}:{n}"
        for path in sorted([*JS.glob("*.js"), *WORLD_VIEWS.glob("*.js")])
        for n, line in enumerate(path.read_text().splitlines(), 1)
        if len(line) > width
    ]
    assert long == []


def test_biome_is_pinned_and_passes_the_scripts() -> None:
    """package.json pins Biome exactly, the lockfile holds that version, and ``biome ci`` passes
    webui/static/js and the arm's view (``./dev lint`` and ``./dev test`` install it with
    ``npm ci``)."""
    package = json.loads((ROOT / "package.json").read_text())
    pinned = package["devDependencies"]["@biomejs/biome"]
    assert re.fullmatch(r"\d+\.\d+\.\d+", pinned), pinned
    lock = json.loads((ROOT / "package-lock.json").read_text())
    assert lock["packages"]["node_modules/@biomejs/biome"]["version"] == pinned
    if not BIOME.exists():
        if os.environ.get("CI") == "true":
            pytest.fail("node_modules/.bin/biome missing: ./dev test runs npm ci first")
        pytest.skip("Biome is not installed here: ./dev lint installs it (npm ci)")
    assert shutil.which("node"), "Biome's wrapper needs node"
    out = subprocess.run(
        [str(BIOME), "ci", "--colors=off", "webui/static/js", "worker/world/view"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    version = subprocess.run([str(BIOME), "--version"], capture_output=True, text=True).stdout
    assert pinned in version
