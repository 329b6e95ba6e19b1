"""Unknown query parameters answer 422 instead of being ignored (a typo in a filter would
otherwise silently list everything). ``token``, the dashboard's login parameter, is let through.
"""

from __future__ import annotations

from typing import Any

from fastapi import Request

from server.errors import InvalidInput

ALWAYS = frozenset({"token"})


def _declared(request: Request) -> frozenset[str]:
    route = request.scope.get("route")
    cached = getattr(route, "impb_query_names", None)
    if cached is not None:
        return cached
    names = frozenset(_query_names(getattr(route, "dependant", None)))
    if route is not None:
        route.impb_query_names = names
    return names


def _query_names(dependant: Any) -> set[str]:
    """The query parameters a route and its dependencies declare."""
    if dependant is None:
        return set()
    names = {p.alias for p in getattr(dependant, "query_params", [])}
    for sub in getattr(dependant, "dependencies", []):
        names |= _query_names(sub)
    return names


async def reject_unknown_query(request: Request) -> None:
    """A router dependency. A route whose endpoint sets ``accepts_setting_paths`` also takes
    dotted setting paths (``learner.gamma=1.2``), which it checks itself."""
    known = _declared(request) | ALWAYS
    route = request.scope.get("route")
    dotted = getattr(getattr(route, "endpoint", None), "accepts_setting_paths", False)
    for name in request.query_params:
        if name in known or (dotted and "." in name):
            continue
        allowed = ", ".join(sorted(known - ALWAYS)) or "none"
        raise InvalidInput(f"{name}: unknown query parameter (this route takes: {allowed})")
