"""Login codes over HTTP, for admins: ``impb token login --server URL`` asks here, so an admin on
any machine can open the dashboard without the server's database at hand. Worker tokens get 403:
a compute node's token cannot open an admin session."""

from __future__ import annotations

from fastapi import APIRouter, Request

from server.api.deps import AdminToken, DbDep, SettingsDep
from server.schemas.tokens import LoginCodeCreated
from server.stores import auth

router = APIRouter(prefix="/login-codes", tags=["tokens"])


@router.post("", status_code=201)
def create_login_code(
    request: Request, db: DbDep, settings: SettingsDep, _: AdminToken
) -> LoginCodeCreated:
    """A one-time code (admin scope) and its login link, valid ``login_code_seconds``."""
    seconds = settings.login_code_seconds
    code, expires_at = auth.issue_login_code(db, seconds)
    url = f"{str(request.base_url).rstrip('/')}/login?code={code}"
    return LoginCodeCreated(code=code, url=url, expires_at=expires_at, expires_in_seconds=seconds)
