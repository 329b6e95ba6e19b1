"""Static files (page scripts, CSS, the vendored uPlot) served under ``/static``.

The pages link them under a path that holds the package's version (``static_url``): the page
scripts are ES modules whose imports are relative (``./common.js``), so each module a page
loads resolves under its page's version, and a browser never pairs a new page's script with an
older version's module from its cache (a query string marks only the scripts a page names, not
the modules they import). ``/static/<path>`` without the version serves the same files.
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
    """The address the pages give a static file: under this version's path."""
    return f"{VERSIONED_URL}/{path}"


def mount(app: FastAPI) -> None:
    # The versioned path first: the plain mount would take its requests and answer 404.
    app.mount(VERSIONED_URL, StaticFiles(directory=STATIC_DIR), name="static-versioned")
    app.mount(STATIC_URL, StaticFiles(directory=STATIC_DIR), name="static")
