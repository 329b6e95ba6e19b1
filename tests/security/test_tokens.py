"""Tokens: the admin route (make, list, revoke), expiry, revocation, and ``impb token``'s
commands. Against a real uvicorn on loopback and the CLI in-process (``impb token login`` also in
a subprocess, elsewhere than the server's data), on SQLite and (with ``$IMPB_TEST_POSTGRES_URL``)
PostgreSQL."""

from __future__ import annotations

import os
import socket
import subprocess
import time
from datetime import timedelta
from pathlib import Path

import httpx
import pytest
from sqlalchemy import update

from server.db.models import Token
from server.db.session import utcnow
from server.stores import auth
from tests.helpers.live_server import LiveServer
from tests.helpers.worker_with import impb_command
from worker.cli.main import main
from worker.protocol import PROTOCOL_VERSION


def client(live: LiveServer, token: str | None) -> httpx.Client:
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    return httpx.Client(base_url=live.url, headers=headers, timeout=30)


def test_an_admin_makes_a_worker_token_that_claims_but_cannot_reshape_the_queue(
    live_server: LiveServer, admin_token: str
) -> None:
    admin = client(live_server, admin_token)
    r = admin.post(
        "/api/tokens", json={"name": "cluster", "scope": "worker", "expires_in_seconds": 3600}
    )
    assert r.status_code == 201, r.text
    made = r.json()
    assert set(made) == {"id", "token", "name", "scope", "expires_at"}
    assert made["name"] == "cluster" and made["scope"] == "worker"
    assert made["token"].startswith(auth.PREFIX) and made["expires_at"].endswith("Z")
    wk = client(live_server, made["token"])
    run = admin.post("/api/runs", json={"settings": {"algorithm": "RandomPolicy"}}).json()
    assert (
        wk.post("/api/worker/claim", json={"worker": "c1", "protocol": PROTOCOL_VERSION}).json()[
            "assignment"
        ]["run_id"]
        == (run["id"])
    )
    assert wk.post("/api/runs", json={"settings": {}}).status_code == 403
    never = admin.post("/api/tokens", json={"name": "ops", "scope": "admin"}).json()
    assert never["expires_at"] is None
    listed = {t["name"]: t for t in admin.get("/api/tokens").json()}
    assert listed["cluster"]["state"] == "active" and listed["cluster"]["scope"] == "worker"
    assert listed["cluster"]["last_used_at"] is not None
    assert all("token" not in t and "hash" not in t for t in listed.values())
    assert made["token"] not in admin.get("/api/tokens").text


def test_the_token_routes_are_admin_only(
    live_server: LiveServer, admin_token: str, worker_token: str
) -> None:
    body = {"name": "x", "scope": "admin", "expires_in_seconds": None}
    wk = client(live_server, worker_token)
    anon = client(live_server, None)
    first = auth.authenticate(live_server.db, admin_token).token_id
    for c, status in ((wk, 403), (anon, 401)):
        assert c.post("/api/tokens", json=body).status_code == status
        assert c.get("/api/tokens").status_code == status
        assert c.delete(f"/api/tokens/{first}").status_code == status
    assert "needs admin" in wk.get("/api/tokens").json()["detail"]
    assert auth.authenticate(live_server.db, admin_token).token_id == first  # not revoked


@pytest.mark.parametrize(
    "body",
    [
        {"name": "x", "scope": "root"},
        {"name": "", "scope": "worker"},
        {"name": "   ", "scope": "worker"},
        {"name": "x" * 201, "scope": "worker"},
        {"name": "x", "scope": "worker", "expires_in_seconds": 0},
        {"name": "x", "scope": "worker", "expires_in_seconds": -5},
        {"name": "x", "scope": "worker", "expires_in_seconds": True},
        {"name": "x", "scope": "worker", "expires_in_seconds": 1.5},
        {"name": "x", "scope": "worker", "expires_in_seconds": 10**12},
        {"name": "x", "scope": "worker", "admin": True},
        {"scope": "worker"},
    ],
)
def test_a_bad_token_request_is_a_422_naming_the_field(
    live_server: LiveServer, admin_token: str, body: dict
) -> None:
    r = client(live_server, admin_token).post("/api/tokens", json=body)
    assert r.status_code == 422, r.text
    assert len(auth.list_tokens(live_server.db)) == 1  # only the fixture's admin token


def test_a_revoked_token_is_refused_at_once_here_with_a_clear_401(
    live_server: LiveServer, admin_token: str
) -> None:
    admin = client(live_server, admin_token)
    made = admin.post("/api/tokens", json={"name": "leaky", "scope": "worker"}).json()
    wk = client(live_server, made["token"])
    assert wk.get("/api/runs").status_code == 200  # checked, so now in this process's cache
    r = admin.delete(f"/api/tokens/{made['id']}")
    assert r.status_code == 200 and r.json()["state"] == "revoked" and r.json()["revoked_at"]
    refused = wk.get("/api/runs")
    assert refused.status_code == 401 and "'leaky' was revoked at" in refused.json()["detail"]
    assert admin.delete(f"/api/tokens/{made['id']}").status_code == 200  # again: a no-op
    assert admin.delete("/api/tokens/999999").status_code == 404
    assert admin.delete("/api/tokens/0").status_code == 422
    me = auth.authenticate(live_server.db, admin_token).token_id
    itself = admin.delete(f"/api/tokens/{me}")
    assert itself.status_code == 409 and "the one making this request" in itself.json()["detail"]
    assert admin.get("/api/tokens").status_code == 200  # still in


def test_an_expired_token_is_refused_with_a_clear_401(
    live_server: LiveServer, admin_token: str, db
) -> None:
    made = client(live_server, admin_token).post(
        "/api/tokens", json={"name": "short", "scope": "worker", "expires_in_seconds": 60}
    )
    token, token_id = made.json()["token"], made.json()["id"]
    assert client(live_server, token).get("/api/runs").status_code == 200
    with db.transaction() as s:
        s.execute(
            update(Token)
            .where(Token.id == token_id)
            .values(expires_at=utcnow() - timedelta(seconds=1))
        )
    db.cache_of(
        auth.TOKENS
    ).clear()  # the cache bound is tested across processes (tests/reliability)
    r = client(live_server, token).get("/api/runs")
    assert r.status_code == 401 and "'short' expired at" in r.json()["detail"]
    listed = {t["id"]: t for t in client(live_server, admin_token).get("/api/tokens").json()}
    assert listed[token_id]["state"] == "expired"


def test_the_cache_never_trusts_a_token_past_its_expiry(db) -> None:
    token, row = auth.issue_token(db, "soon", "admin", expires_in=0.5)
    try:
        auth.authenticate(db, token)
    except auth.Unauthorized:
        pytest.skip("the machine took over half a second between two statements")
    until = db.cache_of(auth.TOKENS).deadline(auth.hash_token(token))
    remaining = (row.expires_at - utcnow()).total_seconds()
    assert until - time.monotonic() <= remaining + 1e-3


def _cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_impb_token_create_list_revoke(
    db_url: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    where = ("--data-dir", str(tmp_path), "--database-url", db_url)
    code, token, _ = _cli(
        capsys,
        "token",
        "create",
        *where,
        "--name",
        "ci",
        "--scope",
        "worker",
        "--expires-in",
        "30d",
    )
    assert code == 0 and token.strip().startswith(auth.PREFIX)
    for _ in range(2):
        assert _cli(capsys, "token", "create", *where, "--name", "twin")[0] == 0
    code, out, _ = _cli(capsys, "token", "list", *where)
    assert code == 0 and "expires (UTC)" in out and "revoked (UTC)" in out
    ci = next(line for line in out.splitlines() if line.endswith("  ci"))
    # The expiry is 30 days from its creation, which this test brackets (midnight may fall
    # between the command and this line).
    days = {f"{utcnow() - timedelta(minutes=5) + timedelta(days=30):%Y-%m-%d}",
            f"{utcnow() + timedelta(days=30):%Y-%m-%d}"}  # fmt: skip
    assert "active" in ci and any(day in ci for day in days)
    # By name; a name several tokens share needs an id or --all; unknown names are refused.
    code, out, _ = _cli(capsys, "token", "revoke", *where, "ci")
    assert code == 0 and "revoked token 1 (ci, worker)" in out
    code, _, err = _cli(capsys, "token", "revoke", *where, "twin")
    assert code == 2 and "2 tokens are named 'twin' (ids 2, 3)" in err
    assert _cli(capsys, "token", "revoke", *where, "2")[0] == 0  # by id
    code, _, err = _cli(capsys, "token", "revoke", *where, "nobody")
    assert code == 2 and "no token has the id or name 'nobody'" in err
    code, out, _ = _cli(capsys, "token", "list", *where)
    states = {line.split()[0]: line.split()[2] for line in out.splitlines()[1:]}
    assert states == {"1": "revoked", "2": "revoked", "3": "active"}
    code, out, _ = _cli(capsys, "token", "revoke", *where, "twin", "--all")
    assert code == 0 and "revoked token 3" in out
    from server.app import open_database
    from server.settings import Settings

    database = open_database(Settings(data_dir=tmp_path, database_url=db_url))
    try:
        with pytest.raises(auth.Unauthorized, match="'ci' was revoked"):
            auth.authenticate(database, token.strip())
    finally:
        database.dispose()


@pytest.mark.parametrize("bad", ["0", "-1", "30x", "d", "1.5h", ""])
def test_impb_token_create_refuses_a_bad_expiry(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], bad: str
) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["token", "create", "--data-dir", str(tmp_path), "--expires-in", bad])
    assert exit_.value.code == 2
    assert "is not a duration" in capsys.readouterr().err


def test_expiry_units(capsys: pytest.CaptureFixture[str]) -> None:
    from server.cli import duration

    assert [duration(x) for x in ("45", "45s", "90m", "12h", "30d")] == [
        45,
        45,
        5400,
        43200,
        2592000,
    ]


def test_a_revoked_data_dir_token_is_replaced_at_next_start(db, tmp_path: Path) -> None:
    token_file = tmp_path / "token"
    first = auth.ensure_first_token(db, token_file)
    assert auth.ensure_first_token(db, token_file) == first  # reused while active
    auth.revoke_token(db, auth.authenticate(db, first).token_id)
    second = auth.ensure_first_token(db, token_file)
    assert second != first and token_file.read_text().strip() == second
    assert auth.authenticate(db, second).is_admin
    assert token_file.stat().st_mode & 0o777 == 0o600


def test_impb_token_login_prints_a_fresh_one_time_link(
    db_url: str, db, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    where = ["--data-dir", str(tmp_path), "--database-url", db_url]
    code, out, _ = _cli(capsys, "token", "login", *where, "--url", "http://127.0.0.1:8123/")
    assert code == 0 and out.startswith("http://127.0.0.1:8123/login?code=impbl_")
    assert "works once, for 10 minutes" in out
    login_code = out.split("code=", 1)[1].split()[0]
    from server.app import open_database
    from server.settings import Settings

    database = open_database(Settings(data_dir=tmp_path, database_url=db_url))
    try:
        token, who = auth.exchange_login_code(database, login_code, 60)
        assert auth.authenticate(database, token).is_admin and who.name == auth.SESSION_NAME
        with pytest.raises(auth.Unauthorized, match="already used"):
            auth.exchange_login_code(database, login_code, 60)
    finally:
        database.dispose()


def _impb(args: list[str], cwd: Path, **env: str) -> subprocess.CompletedProcess[str]:
    """``impb ARGS`` in a subprocess, in ``cwd``, with no ``IMPB_*`` setting but ``env``'s."""
    clean = {k: v for k, v in os.environ.items() if not k.startswith("IMPB_")}
    return subprocess.run(
        [*impb_command(), *args],
        cwd=cwd,
        env={**clean, **env},
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def test_impb_token_login_server_asks_a_live_server_for_the_link(
    live_server: LiveServer, admin_token: str, worker_token: str, tmp_path: Path
) -> None:
    """From a directory with no database (another machine's view), with the admin token from
    ``--token``, ``$IMPB_TOKEN`` or the data directory's token file: a link the server accepts,
    once; nothing is created here."""
    where = tmp_path / "elsewhere"
    where.mkdir()
    data = tmp_path / "copied-data"  # the server's data directory's token file, copied
    data.mkdir()
    (data / "token").write_text(admin_token + "\n")
    ways = [
        (["--token", admin_token], {}),
        ([], {"IMPB_TOKEN": admin_token}),
        (["--data-dir", str(data)], {"IMPB_SERVER": live_server.url}),
    ]
    for extra, env in ways:
        server = [] if "IMPB_SERVER" in env else ["--server", live_server.url + "/"]
        done = _impb(["token", "login", *server, *extra], where, **env)
        assert done.returncode == 0, (extra, env, done.stderr)
        link = done.stdout.strip()
        assert link.startswith(f"{live_server.url}/login?code={auth.CODE_PREFIX}"), link
        assert "works once, for 10 minutes" in link
        with httpx.Client(timeout=30) as browser:
            assert browser.get(link.split()[0]).status_code == 303
            assert browser.get(f"{live_server.url}/api/runs").status_code == 200
            assert browser.get(link.split()[0]).status_code == 401  # once
    # --url: the address a browser sees, when it is not the one this machine reached.
    done = _impb(
        [
            "token",
            "login",
            "--server",
            live_server.url,
            "--token",
            admin_token,
            "--url",
            "https://lab.example/",
        ],
        where,
    )
    assert done.returncode == 0 and done.stdout.startswith("https://lab.example/login?code=")
    assert list(where.iterdir()) == []
    # A worker token, a wrong one, none at all, a server that is not there: one line each.
    free = socket.socket()
    free.bind(("127.0.0.1", 0))
    gone = f"http://127.0.0.1:{free.getsockname()[1]}"
    free.close()
    for args, says in [
        (
            ["--server", live_server.url, "--token", worker_token],
            "HTTP 403: token 'test-worker' has scope 'worker'",
        ),
        (["--server", live_server.url, "--token", "impb_not-a-token"], "HTTP 401: invalid token"),
        (["--server", live_server.url], "--server needs an admin token"),
        (["--server", live_server.url, "--token-file", str(data / "no-such")], "no-such: No such"),
        (["--server", gone, "--token", admin_token], f"--server {gone}:"),
    ]:
        done = _impb(["token", "login", *args], where)
        assert done.returncode == 2, (args, done.stdout, done.stderr)
        assert done.stdout == "" and says in done.stderr, (args, done.stderr)
        assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
    assert list(where.iterdir()) == []


def test_impb_token_login_where_there_is_no_database_says_so_and_creates_nothing(
    tmp_path: Path,
) -> None:
    for args, env in [
        ([], {}),  # ./data in an empty directory
        (["--data-dir", "lab"], {}),
        ([], {"IMPB_DATA_DIR": str(tmp_path / "nowhere")}),
        (["--database-url", f"sqlite:///{tmp_path / 'none' / 'impb.sqlite3'}"], {}),
    ]:
        done = _impb(["token", "login", *args], tmp_path, **env)
        assert done.returncode == 2, (args, done.stdout, done.stderr)
        assert done.stdout == ""
        (line,) = done.stderr.strip().splitlines()
        assert line.startswith("impb: no database at ") and "impb.sqlite3" in line, line
        assert "--server URL" in line and "Traceback" not in done.stderr
        assert list(tmp_path.iterdir()) == [], (args, list(tmp_path.iterdir()))
