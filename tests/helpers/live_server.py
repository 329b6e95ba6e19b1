"""A real uvicorn server on a free loopback port, in a thread of the test process (the
``live_server`` fixture starts one per test; a test wanting other settings starts its own)."""

from __future__ import annotations

import socket
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from server.app import create_app
from server.db.session import Database
from server.settings import Settings

ROOT = Path(__file__).resolve().parents[2]


@dataclass
class LiveServer:
    url: str
    settings: Settings
    db: Database


def start_server(settings: Settings, db: Database) -> tuple[LiveServer, object, threading.Thread]:
    import uvicorn

    app = create_app(settings, db)
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 10
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("uvicorn did not start")
        time.sleep(0.02)
    return LiveServer(f"http://127.0.0.1:{port}", settings, db), server, thread
