"""What the one-second revocation bound costs: a token check from the cache vs from the database.

The token cache (``server.stores.auth.CACHE_SECONDS``, 1 s: the revocation bound) means a busy token
costs at most one indexed query per second per server process; every other request is answered
from memory. This prints both per-check costs, then the requests a single client gets through
``GET /api/runs?limit=1`` on a loopback server with the 1 s cache and with a 10 s one (so the
difference, if any, shows at the HTTP level too).

    .venv/bin/python -m bench.bench_auth [--database-url postgresql+psycopg://...] [--seconds 5]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

from bench import loopback
from server.app import open_database
from server.settings import Settings
from server.stores import auth


def per_check(db, token: str, fresh: bool, n: int) -> float:  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    for _ in range(n):
        if fresh:
            db.cache_of(auth.TOKENS).clear()
        auth.authenticate(db, token)
    return (time.perf_counter() - t0) / n


SERVER = (
    "import sys, server.stores.auth as a; a.CACHE_SECONDS = float(sys.argv[1]); "
    "import uvicorn; uvicorn.main(sys.argv[2:])"
)


def http_rate(data_dir: Path, url_env: dict[str, str], cache: float, seconds: float) -> float:
    """Requests per second of one client against a server process whose cache is ``cache``."""
    port = loopback.free_port()
    log = data_dir / f"server-{cache}.log"
    cmd = [sys.executable, "-c", SERVER, str(cache), "--factory", "server.app:app_from_env"]
    cmd += ["--host", "127.0.0.1", "--port", str(port), "--log-level", "warning"]
    with open(log, "ab") as out:
        proc = subprocess.Popen(
            cmd,
            cwd=loopback.ROOT,
            env={**os.environ, "IMPB_DATA_DIR": str(data_dir), **url_env},
            stdout=out,
            stderr=subprocess.STDOUT,
        )
    try:
        url = f"http://127.0.0.1:{port}"
        token = loopback.wait_serving(url, proc, data_dir, log)
        with httpx.Client(base_url=url, headers={"Authorization": f"Bearer {token}"}) as c:
            for _ in range(50):
                c.get("/api/runs", params={"limit": 1})
            n, t0 = 0, time.perf_counter()
            while time.perf_counter() - t0 < seconds:
                c.get("/api/runs", params={"limit": 1}).raise_for_status()
                n += 1
            return n / (time.perf_counter() - t0)
    finally:
        loopback.stop(proc)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--database-url", default=os.environ.get("IMPB_DATABASE_URL", ""))
    p.add_argument("--checks", type=int, default=2000)
    p.add_argument("--seconds", type=float, default=5.0)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp)
        db = open_database(Settings(data_dir=data, database_url=args.database_url))
        token = auth.create_token(db, "bench", "admin")
        backend = "PostgreSQL" if args.database_url.startswith("postgres") else "SQLite"
        miss = per_check(db, token, True, args.checks)
        hit = per_check(db, token, False, args.checks * 50)
        db.dispose()
        print(
            f"{backend}: token check from the database {miss * 1e6:.0f} us, "
            f"from the cache {hit * 1e6:.1f} us"
        )
        print(
            "  cost of the 1 s bound: at most one such check per busy token and server process "
            f"per second, {miss / auth.CACHE_SECONDS * 1e3:.2f} ms of each second "
            f"(10 s cache: {miss / 10 * 1e3:.2f} ms)"
        )
        url_env = {"IMPB_DATABASE_URL": args.database_url} if args.database_url else {}
        for cache in (auth.CACHE_SECONDS, 10.0):
            rate = http_rate(data, url_env, cache, args.seconds)
            print(f"  GET /api/runs?limit=1, one client, cache {cache:g} s: {rate:.0f} requests/s")


if __name__ == "__main__":
    main()
