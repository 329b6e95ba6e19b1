"""``impb serve``, ``impb db upgrade`` and ``impb token create|list``.

``impb serve`` is the one-command setup: the server on 127.0.0.1, SQLite in a data directory, and
one local worker process per core. Ctrl-C stops the workers first (each gives its run back to the
queue), then the server, so no run is left ``running``.
"""

from __future__ import annotations

import argparse
import ipaddress
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from server.errors import ServiceError
from server.settings import Settings

STOP_GRACE = 20.0  # seconds a worker gets to give its run back


def register(subparsers: Any) -> None:
    """Add the server's sub-commands to ``impb`` (the ``impb.commands`` entry point)."""
    p = subparsers.add_parser("serve", help="the server plus local workers")
    _storage_args(p)
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback only)")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument(
        "--workers", type=int, default=None, help="local workers (default: one per core)"
    )
    p.add_argument("--no-upgrade", action="store_true", help="refuse an old schema, do not upgrade")
    p.add_argument("--lease-seconds", type=float, default=None)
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
    create.set_defaults(func=token_create)
    ls = toks.add_parser("list", help="list tokens (never their values)")
    _storage_args(ls)
    ls.set_defaults(func=token_list)


def _storage_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data-dir", type=Path, default=None, help="default ./data ($IMPB_DATA_DIR)")
    p.add_argument(
        "--database-url",
        default=None,
        help="SQLAlchemy URL, e.g. postgresql+psycopg://... ($IMPB_DATABASE_URL)",
    )


def _settings(args: argparse.Namespace, **extra: Any) -> Settings:
    return Settings.from_env(data_dir=args.data_dir, database_url=args.database_url, **extra)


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
    from server.auth import create_token

    try:
        db = open_database(_settings(args))
        print(create_token(db, args.name, args.scope))
    except ServiceError as exc:
        return _fail(exc)
    db.dispose()
    return 0


def token_list(args: argparse.Namespace) -> int:
    from server.app import open_database
    from server.auth import list_tokens

    try:
        db = open_database(_settings(args))
        rows = list_tokens(db)
    except ServiceError as exc:
        return _fail(exc)
    print(f"{'id':>4}  {'scope':6}  {'created (UTC)':19}  {'last used (UTC)':19}  name")
    for t in rows:
        used = t.last_used_at.strftime("%Y-%m-%d %H:%M:%S") if t.last_used_at else "-"
        print(f"{t.id:>4}  {t.scope:6}  {t.created_at:%Y-%m-%d %H:%M:%S}  {used:19}  {t.name}")
    db.dispose()
    return 0


def _is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def serve(args: argparse.Namespace) -> int:
    import uvicorn

    from server import queue
    from server.app import create_app, open_database
    from server.auth import ensure_first_token

    settings = _settings(args, auto_upgrade=not args.no_upgrade, lease_seconds=args.lease_seconds)
    try:
        db = open_database(settings)
        token = ensure_first_token(db, settings.token_file)
    except ServiceError as exc:
        return _fail(exc)
    app = create_app(settings, db)

    family = socket.AF_INET6 if ":" in args.host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((args.host, args.port))
    except OSError as exc:
        print(f"impb: cannot listen on {args.host}:{args.port}: {exc}", file=sys.stderr)
        return 2
    port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, name="uvicorn")
    thread.start()
    while not server.started and thread.is_alive():
        time.sleep(0.05)
    if not thread.is_alive():
        print("impb: the server did not start", file=sys.stderr)
        return 1

    shown = "127.0.0.1" if args.host in ("0.0.0.0", "::") else args.host
    url = f"http://{shown}:{port}"
    n = (os.cpu_count() or 1) if args.workers is None else max(0, args.workers)
    names = [f"{socket.gethostname()}-serve{os.getpid()}-{i}" for i in range(n)]
    env = {**os.environ, "IMPB_TOKEN": token}
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "worker.cli", "worker", "--server", url, "--name", name],
            env=env,
            start_new_session=True,  # Ctrl-C reaches us; we stop the workers in order
        )
        for name in names
    ]
    if not _is_loopback(args.host):
        print(f"impb: WARNING: listening on {args.host}, reachable from the network", flush=True)
    print(f"impb-lab serving {settings.data_dir.resolve()} with {n} local workers", flush=True)
    print(f"    Open the dashboard: {url}/?token={token}", flush=True)
    print("    Press Ctrl-C to stop.", flush=True)

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    while not stop.wait(0.5) and thread.is_alive():
        pass

    print("impb: stopping workers...", flush=True)
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    deadline = time.monotonic() + STOP_GRACE
    for p in procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
    try:
        released = queue.release_worker_runs(db, names)
        if released:
            print(f"impb: {released} runs put back in the queue", flush=True)
    except ServiceError as exc:
        print(f"impb: could not release runs: {exc.message}", file=sys.stderr)
    server.should_exit = True
    thread.join(timeout=10)
    db.dispose()
    print("impb: stopped", flush=True)
    return 0
