"""``impb serve``, ``impb db upgrade`` and ``impb token create|list|revoke|login``.

``impb serve`` is the one-command setup: the server on 127.0.0.1, SQLite in a data directory, and
one local worker process per core (``server/local_workers.py``: a worker-scope token, replaced
when one dies, ended with the server however it ends). It prints a login link carrying a one-time
code, never a token. Ctrl-C stops the workers first (each gives its run back to the queue), then
the server, so no run is left ``running``.

``impb token login`` writes a login code into the database it is pointed at, which must exist;
``impb token login --server URL`` asks a running server for one (``POST /api/login-codes``, an
admin token), so an admin on another machine can open the dashboard.
"""

from __future__ import annotations

import argparse
import ipaddress
import os
import shlex
import signal
import socket
import sys
import threading
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from server.errors import ServiceError
from server.settings import RestartPolicy, Settings
from worker.cli.arguments import non_negative_int

if TYPE_CHECKING:
    from fastapi import FastAPI

    from server.db.session import Database
    from server.local_workers import LocalWorkers

STOP_GRACE = 20.0  # seconds a worker gets to give its run back
DEFAULT_URL = "http://127.0.0.1:8000"  # where `impb serve` listens unless told otherwise


def register(subparsers: Any) -> None:
    """Add the server's sub-commands to ``impb`` (the ``impb.commands`` entry point)."""
    p = subparsers.add_parser("serve", help="the server plus local workers")
    _storage_args(p)
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback only)")
    p.add_argument("--port", type=non_negative_int, default=8000)
    p.add_argument(
        "--workers",
        type=non_negative_int,
        default=None,
        help="local workers (default: one per core)",
    )
    p.add_argument("--no-upgrade", action="store_true", help="refuse an old schema, do not upgrade")
    p.add_argument("--lease-seconds", type=float, default=None)
    p.add_argument(
        "--worker-restarts",
        type=non_negative_int,
        default=RestartPolicy.max_restarts,
        help="times a dead local worker is started again within 10 minutes before giving up "
        f"(default {RestartPolicy.max_restarts})",
    )
    p.add_argument(
        "--worker-args",
        default="",
        metavar="ARGS",
        help="more `impb worker` arguments for the local workers (quoted), e.g. '--batch-size 100'",
    )
    p.set_defaults(func=serve)

    db = subparsers.add_parser("db", help="database maintenance")
    dbs = db.add_subparsers(dest="db_command", required=True)
    up = dbs.add_parser("upgrade", help="upgrade the schema to this version's")
    _storage_args(up)
    up.set_defaults(func=db_upgrade)

    tok = subparsers.add_parser("token", help="API tokens")
    toks = tok.add_subparsers(dest="token_command", required=True)
    create = toks.add_parser("create", help="make a token (shown once)")
    _storage_args(create)
    create.add_argument("--name", default="token")
    create.add_argument(
        "--scope",
        choices=("admin", "worker"),
        default="admin",
        help="worker tokens may claim and report runs, not create or cancel them",
    )
    create.add_argument(
        "--expires-in",
        type=duration,
        default=None,
        metavar="DURATION",
        help="refuse the token after this long: seconds, or a number with s, m, h or d "
        "(30d); default never",
    )
    create.set_defaults(func=token_create)
    ls = toks.add_parser("list", help="list tokens (never their values)")
    _storage_args(ls)
    ls.set_defaults(func=token_list)
    rv = toks.add_parser("revoke", help="revoke a token: every server refuses it within a second")
    _storage_args(rv)
    rv.add_argument("which", metavar="NAME|ID", help="the token's id, or its name")
    rv.add_argument("--all", action="store_true", help="revoke every token of that name")
    rv.set_defaults(func=token_revoke)
    lg = toks.add_parser(
        "login",
        help="print a new dashboard login link (one-time code): from the database here, or "
        "from a running server (--server, with an admin token)",
    )
    _storage_args(lg)
    lg.add_argument(
        "--url",
        default=None,
        help=f"the server's address as a browser sees it (default: --server, else {DEFAULT_URL})",
    )
    lg.add_argument(
        "--server",
        default=os.environ.get("IMPB_SERVER"),
        help="ask this running server for the code over HTTP ($IMPB_SERVER), instead of "
        "writing it into the database here",
    )
    lg.add_argument(
        "--token",
        default=os.environ.get("IMPB_TOKEN"),
        help="with --server: an admin token ($IMPB_TOKEN)",
    )
    lg.add_argument(
        "--token-file",
        default=os.environ.get("IMPB_TOKEN_FILE"),
        help="with --server: read the admin token from this file ($IMPB_TOKEN_FILE; default "
        "the data directory's token file)",
    )
    lg.set_defaults(func=token_login)


def _storage_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data-dir", type=Path, default=None, help="default ./data ($IMPB_DATA_DIR)")
    p.add_argument(
        "--database-url",
        default=None,
        help="SQLAlchemy URL, e.g. postgresql+psycopg://... ($IMPB_DATABASE_URL)",
    )


def _settings(args: argparse.Namespace, **extra: Any) -> Settings:
    return Settings.from_env(data_dir=args.data_dir, database_url=args.database_url, **extra)


UNITS = {"s": 1, "m": 60, "h": 3600, "d": 86400}


def duration(text: str) -> int:
    """``30d``, ``12h``, ``90m``, ``45s`` or plain seconds, as seconds (for ``--expires-in``)."""
    value = text.strip().lower()
    factor = UNITS.get(value[-1:])
    number = value[:-1] if factor else value
    if not number.isdigit() or int(number) <= 0:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a duration: a positive whole number of seconds, or one with "
            "s, m, h or d (e.g. 30d)"
        )
    return int(number) * (factor or 1)


def _fail(exc: ServiceError) -> int:
    print(f"impb: {exc.message}", file=sys.stderr)
    return 2


def db_upgrade(args: argparse.Namespace) -> int:
    from server.db import migrate
    from server.db.engine import make_engine

    settings = _settings(args)
    engine = make_engine(settings.database_url)
    try:
        migrate.upgrade(engine)
        with engine.connect() as conn:
            print(f"database at revision {migrate.current_revision(conn)}")
    finally:
        engine.dispose()
    return 0


def token_create(args: argparse.Namespace) -> int:
    from server.app import open_database
    from server.stores.auth import create_token

    try:
        db = open_database(_settings(args))
        print(create_token(db, args.name, args.scope, args.expires_in))
    except ServiceError as exc:
        return _fail(exc)
    db.dispose()
    return 0


def token_list(args: argparse.Namespace) -> int:
    from server.app import open_database
    from server.stores.auth import list_tokens, token_state

    try:
        db = open_database(_settings(args))
        rows = list_tokens(db)
    except ServiceError as exc:
        return _fail(exc)
    print(
        f"{'id':>4}  {'scope':6}  {'state':7}  {'created (UTC)':19}  {'last used (UTC)':19}  "
        f"{'expires (UTC)':19}  {'revoked (UTC)':19}  name"
    )
    for t in rows:
        print(
            f"{t.id:>4}  {t.scope:6}  {token_state(t):7}  {_at(t.created_at)}  "
            f"{_at(t.last_used_at)}  {_at(t.expires_at)}  {_at(t.revoked_at)}  {t.name}"
        )
    db.dispose()
    return 0


def _at(t: datetime | None) -> str:
    return f"{t:%Y-%m-%d %H:%M:%S}" if t else f"{'-':19}"


def token_revoke(args: argparse.Namespace) -> int:
    from server.app import open_database
    from server.stores.auth import find_tokens, revoke_token

    try:
        db = open_database(_settings(args))
        rows = find_tokens(db, args.which)
        if not rows:
            print(f"impb: no token has the id or name {args.which!r}", file=sys.stderr)
            return 2
        if len(rows) > 1 and not args.all:
            ids = ", ".join(str(t.id) for t in rows)
            print(
                f"impb: {len(rows)} tokens are named {args.which!r} (ids {ids}): "
                "revoke one by its id, or all of them with --all",
                file=sys.stderr,
            )
            return 2
        for t in rows:
            done = revoke_token(db, t.id)
            print(f"revoked token {done.id} ({done.name}, {done.scope})")
    except ServiceError as exc:
        return _fail(exc)
    db.dispose()
    return 0


def token_login(args: argparse.Namespace) -> int:
    """A login link: from a running server over HTTP (``--server``), else written into the
    database here, which must exist (nothing is created where there is none)."""
    if args.server:
        return _remote_login(args)
    from sqlalchemy.exc import SQLAlchemyError

    from server.app import open_database
    from server.stores.auth import create_login_code

    settings = _settings(args, auto_upgrade=False)
    missing = _missing_database(settings)
    if missing is not None:
        print(
            f"impb: no database at {missing}: run this where `impb serve` keeps its data "
            "(--data-dir, $IMPB_DATA_DIR, --database-url), or ask the running server with "
            "--server URL and an admin token",
            file=sys.stderr,
        )
        return 2
    try:
        db = open_database(settings)
        code = create_login_code(db, settings.login_code_seconds)
    except ServiceError as exc:
        return _fail(exc)
    except SQLAlchemyError as exc:
        print(f"impb: the database cannot be opened: {_first_line(exc)}", file=sys.stderr)
        return 2
    db.dispose()
    print(_login_link((args.url or DEFAULT_URL).rstrip("/"), code, settings.login_code_seconds))
    return 0


def _missing_database(settings: Settings) -> Path | None:
    """The SQLite file ``settings`` names when it does not exist (opening it would create it)."""
    from sqlalchemy.engine import make_url

    url = make_url(settings.database_url)
    if url.get_backend_name() != "sqlite" or url.database in (None, "", ":memory:"):
        return None
    path = Path(url.database)
    return None if path.exists() else path


def _first_line(exc: BaseException) -> str:
    return (str(exc).strip().splitlines() or [type(exc).__name__])[0]


def _admin_token(args: argparse.Namespace) -> str | None:
    """The token of ``--token``/``$IMPB_TOKEN``, else of ``--token-file``/``$IMPB_TOKEN_FILE``,
    else of the data directory's token file (the one ``impb serve`` writes), as the other
    client commands find theirs. Raises ``CliError`` for a token file that cannot be read."""
    from worker.errors import CliError

    if args.token and args.token.strip():
        return str(args.token.strip())
    path = Path(args.token_file) if args.token_file else _settings(args).token_file
    if not args.token_file and not path.exists():
        return None
    try:
        return path.read_text().strip() or None
    except OSError as exc:
        raise CliError(f"--token-file {path}: {exc.strerror}") from None


def _remote_login(args: argparse.Namespace) -> int:
    import httpx

    server = args.server.rstrip("/")
    token = _admin_token(args)
    if token is None:
        print(
            "impb: --server needs an admin token: --token, $IMPB_TOKEN, --token-file, "
            "or the data directory's token file",
            file=sys.stderr,
        )
        return 2
    try:
        with httpx.Client(
            base_url=server, headers={"Authorization": f"Bearer {token}"}, timeout=30.0
        ) as http:
            resp = http.post("/api/login-codes")
    except (httpx.HTTPError, httpx.InvalidURL) as exc:
        print(f"impb: --server {server}: {exc}", file=sys.stderr)
        return 2
    try:
        body = resp.json()
    except ValueError:
        body = None
    if resp.status_code != 201 or not isinstance(body, dict) or "code" not in body:
        detail = body.get("detail") if isinstance(body, dict) else None
        print(
            f"impb: --server {server}: HTTP {resp.status_code}: "
            f"{detail or resp.text[:200] or 'no login code in the answer'}",
            file=sys.stderr,
        )
        return 2
    seconds = float(body["expires_in_seconds"])
    url = (args.url or server).rstrip("/")
    print(_login_link(url, str(body["code"]), seconds))
    return 0


def _login_link(url: str, code: str, seconds: float) -> str:
    return f"{url}/login?code={code}  (works once, for {seconds / 60:.0f} minutes)"


def _is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def serve(args: argparse.Namespace) -> int:
    """Open the database, start the HTTP server and the local workers, supervise, then stop."""
    from server.app import create_app, open_database
    from server.stores.auth import ensure_first_token

    settings = _settings(args, auto_upgrade=not args.no_upgrade, lease_seconds=args.lease_seconds)
    try:
        db = open_database(settings)
        ensure_first_token(db, settings.token_file)
    except ServiceError as exc:
        return _fail(exc)
    app = create_app(settings, db)
    sock = _listen(args.host, args.port)
    if sock is None:
        return 2
    http = _HttpServer.start(app, sock)
    if http is None:
        print("impb: the server did not start", file=sys.stderr)
        return 1
    shown = "127.0.0.1" if args.host in ("0.0.0.0", "::") else args.host
    url = f"http://{shown}:{sock.getsockname()[1]}"
    try:
        workers, worker_token_id, code = _local_workers(db, settings, args, url)
    except ServiceError as exc:
        http.stop()
        return _fail(exc)
    workers.start()
    _announce(args.host, settings, url, code, len(workers.names))
    _supervise(workers, http.thread)
    _stop(db, workers, worker_token_id)
    http.stop()
    db.dispose()
    print("impb: stopped", flush=True)
    return 0


@dataclass(frozen=True)
class _HttpServer:
    """uvicorn serving the app in a thread of its own (the main thread supervises workers)."""

    server: Any  # uvicorn.Server
    thread: threading.Thread

    @classmethod
    def start(cls, app: FastAPI, sock: socket.socket) -> _HttpServer | None:
        """Serve ``app`` on ``sock``; None when the server died before it started."""
        import uvicorn

        server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on"))
        thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, name="uvicorn")
        thread.start()
        while not server.started and thread.is_alive():
            time.sleep(0.05)
        return cls(server, thread) if thread.is_alive() else None

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=10)


def _listen(host: str, port: int) -> socket.socket | None:
    """A socket bound to ``host:port`` (port 0: any free one); None, said, when it cannot be."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        print(f"impb: cannot listen on {host}:{port}: {exc}", file=sys.stderr)
        return None
    return sock


def _local_workers(
    db: Database, settings: Settings, args: argparse.Namespace, url: str
) -> tuple[LocalWorkers, int, str]:
    """The local workers (one per core unless ``--workers``, not started yet) with a worker
    token of their own; that token's id and the dashboard's login code. Raises
    ``ServiceError``."""
    from server.local_workers import LocalWorkers
    from server.stores.auth import create_login_code, issue_token

    n = (os.cpu_count() or 1) if args.workers is None else max(0, args.workers)
    host = socket.gethostname()
    names = [f"{host}-serve{os.getpid()}-{i}" for i in range(n)]
    worker_token, worker_row = issue_token(
        db, f"local workers of impb serve {host}:{os.getpid()}", "worker"
    )
    code = create_login_code(db, settings.login_code_seconds)
    workers = LocalWorkers(
        db,
        url,
        worker_token,
        names,
        RestartPolicy(max_restarts=max(0, args.worker_restarts)),
        extra_args=tuple(shlex.split(args.worker_args)),
    )
    return workers, worker_row.id, code


def _announce(host: str, settings: Settings, url: str, code: str, n: int) -> None:
    if not _is_loopback(host):
        print(f"impb: WARNING: listening on {host}, reachable from the network", flush=True)
    print(f"impb-lab serving {settings.data_dir.resolve()} with {n} local workers", flush=True)
    print(
        f"    Open the dashboard: {_login_link(url, code, settings.login_code_seconds)}",
        flush=True,
    )
    print(f"    Another login link: impb token login --url {url}", flush=True)
    print("    Press Ctrl-C to stop.", flush=True)


def _supervise(workers: LocalWorkers, http_thread: threading.Thread) -> None:
    """Keep the workers going until a signal (Ctrl-C, SIGTERM, SIGHUP) or the server's end."""
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, lambda *_: stop.set())
    # The main thread supervises the workers (and is the one that forks them: the kernel's
    # parent-death signal follows the forking thread).
    while not stop.wait(0.5) and http_thread.is_alive():
        workers.check()


def _stop(db: Database, workers: LocalWorkers, worker_token_id: int) -> None:
    """Stop the workers, put back in the queue what they still held, revoke their token."""
    from server.stores import queue
    from server.stores.auth import revoke_token

    print("impb: stopping workers...", flush=True)
    workers.stop(STOP_GRACE)
    try:
        released = queue.release_worker_runs(db, workers.names)
        if released:
            print(f"impb: {released} runs put back in the queue", flush=True)
        revoke_token(db, worker_token_id)
    except ServiceError as exc:
        print(f"impb: could not release runs: {exc.message}", file=sys.stderr)
