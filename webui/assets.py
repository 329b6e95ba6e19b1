"""Static files (page scripts, CSS, the vendored uPlot) served under ``/static``.

The pages' ES modules are linked under a path that holds the package's version
(``module_url``): their imports are relative (``./common.js``), so every module a page loads
resolves under its page's version, and a browser never pairs a new page's script with an older
version's module from its cache (a ``?v=`` query marks only the files a page names, which is
enough for its styles and the vendored classic scripts). ``/static/<path>`` serves the same
files without the version.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from worker.protocol import PACKAGE_VERSION

STATIC_DIR = Path(__file__).parent / "static"
STATIC_URL = "/static"
VERSIONED_URL = f"{STATIC_URL}/v{PACKAGE_VERSION}"


def static_url(path: str) -> str:
    """A style or classic script, its version in the query."""
    return f"{STATIC_URL}/{path}?v={PACKAGE_VERSION}"


def module_url(path: str) -> str:
    """A page's ES module: under this version's path, where its imports resolve too."""
    return f"{VERSIONED_URL}/{path}"


def mount(app: FastAPI) -> None:
    # The versioned path first: the plain mount would take its requests and answer 404.
    app.mount(VERSIONED_URL, StaticFiles(directory=STATIC_DIR), name="static-versioned")
    app.mount(STATIC_URL, StaticFiles(directory=STATIC_DIR), name="static")
