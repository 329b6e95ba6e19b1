"""The installed plugins: the worlds and learners this server validates runs for."""

from __future__ import annotations

from fastapi import APIRouter

from server.api.deps import AnyToken
from server.schemas.plugins import PluginsPublic

router = APIRouter(tags=["plugins"])


@router.get("/plugins")
def list_plugins(_: AnyToken) -> PluginsPublic:
    """Every installed world and learner (``impb.worlds``, ``impb.learners``; docs/plugins.md)
    with its version, settings' JSON schema and what it declares, and the entry points that
    failed to load. Installing a plugin shows here after the server's next start."""
    return PluginsPublic.installed()
