"""Each world's dashboard view, served from the world's own package.

    GET /plugins/worlds/{name}/view.js   the ES module the world's declaration names in ``view``
                                         (``"package:path/in/package.js"``)

A world ships the view of its executions as a JS module of its own (docs/world-views.md): the
run page imports it and the module replays a stored policy in the browser, so the server never
executes a world. The file is read with ``importlib.resources`` (a wheel's or a checkout's
package alike) and served as ``text/javascript`` under the same Content-Security-Policy as every
response (``server.http.headers``: scripts from this server only). It carries an ``ETag`` and
``Cache-Control: no-cache``: a browser keeps it and revalidates it, so a plugin upgraded under
the same URL is never served stale (a ``304`` when it has not changed).

404 for a world that is not installed or declares no view.
"""

from __future__ import annotations

import hashlib
from functools import cache
from importlib import resources

from fastapi import APIRouter, Request
from fastapi.responses import Response

from server.errors import NotFound
from worker.plugins import registry

router = APIRouter(include_in_schema=False)

CACHE_CONTROL = "no-cache"


def world_view(name: str) -> str | None:
    """The ``view`` of the installed world ``name`` (``worker.plugins.registry``); None when it
    declares none or no installed world has that name."""
    try:
        return registry.world(name).view
    except registry.UnknownPluginError:
        return None


@cache
def _module(spec: str) -> tuple[bytes, str]:
    """The file ``spec`` (``"package:path"``) names, and its ETag; read once per process (an
    installed plugin changes at the next start, as the registry does)."""
    package, sep, path = spec.partition(":")
    if not sep or not package or not path.endswith(".js"):
        raise ValueError(f"view: {spec!r} is not 'package:path/in/package.js'")
    body = resources.files(package).joinpath(path).read_bytes()
    return body, '"' + hashlib.sha256(body).hexdigest()[:32] + '"'


@router.get("/plugins/worlds/{name}/view.js")
def world_view_module(name: str, request: Request) -> Response:
    spec = world_view(name)
    if spec is None:
        raise NotFound(f"world {name!r}: not installed, or it has no dashboard view")
    try:
        body, etag = _module(spec)
    except (ValueError, OSError, ModuleNotFoundError) as exc:
        raise NotFound(f"world {name!r}: its view {spec!r} cannot be read ({exc})") from None
    headers = {"ETag": etag, "Cache-Control": CACHE_CONTROL}
    if etag in request.headers.get("if-none-match", ""):
        return Response(status_code=304, headers=headers)
    return Response(body, media_type="text/javascript", headers=headers)
