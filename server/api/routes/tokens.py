"""Tokens, for admins: make one (e.g. a worker-scope token for cluster submission), list them,
revoke one. Worker tokens get 403 on all three."""

from __future__ import annotations

from fastapi import APIRouter

from server.api.deps import AdminToken, DbDep
from server.errors import Conflict
from server.schemas.tokens import TokenCreate, TokenCreated, TokenId, TokenPublic
from server.stores import auth

router = APIRouter(prefix="/tokens", tags=["tokens"])


@router.post("", status_code=201)
def create_token(body: TokenCreate, db: DbDep, _: AdminToken) -> TokenCreated:
    token, row = auth.issue_token(db, body.name.strip(), body.scope, body.expires_in_seconds)
    return TokenCreated(
        id=row.id, token=token, name=row.name, scope=body.scope, expires_at=row.expires_at
    )


@router.get("")
def list_tokens(db: DbDep, _: AdminToken) -> list[TokenPublic]:
    return [TokenPublic.of(t) for t in auth.list_tokens(db)]


@router.delete("/{token_id}")
def revoke_token(token_id: TokenId, db: DbDep, caller: AdminToken) -> TokenPublic:
    """Revoke: every server process on this database refuses the token within a second.

    A token cannot revoke itself (409): a slip would lock its holder out mid-session; use
    another admin token, or ``impb token revoke`` on the server."""
    if token_id == caller.token_id:
        raise Conflict(
            f"token {token_id} is the one making this request: revoke it with another admin "
            "token, or `impb token revoke` on the server"
        )
    return TokenPublic.of(auth.revoke_token(db, token_id))
