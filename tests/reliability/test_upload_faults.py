"""A worker whose uploads fail for a while keeps its batches and delivers them later, in order.

The worker talks to the server through a small loopback HTTP proxy written here, which passes
everything through except episode uploads while ``failing`` is set: those it answers ``503``, or
cuts off without an answer (the connection dropped). Heartbeats keep passing, so the lease holds.
The proxy's log of the uploads the server accepted shows their order.
"""

from __future__ import annotations

import re
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import httpx
import pytest

from bench.synthetic import run as synthetic_run
from tests.helpers.procs import Procs, run_of, wait_for
from tests.helpers.run_results import expected, stored
from tests.helpers.worker_with import SYNTHETIC
from worker.settings import RunSettings

UPLOAD = re.compile(r"^/api/worker/runs/(\d+)/episodes/(\d+)$")
HOP = {"connection", "keep-alive", "transfer-encoding", "content-length", "host"}


class FlakyProxy:
    """Forwards to ``upstream``; while ``failing``, refuses uploads (``mode``: 503 or drop)."""

    def __init__(self, upstream: str, mode: str) -> None:
        self.upstream = httpx.Client(base_url=upstream, timeout=30)
        self.mode = mode
        self.failing = threading.Event()
        self.lock = threading.Lock()
        self.accepted: list[int] = []  # seqs of the uploads the server answered 2xx, in order
        self.refused: list[int] = []
        proxy = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *args: object) -> None:
                pass

            def _any(self) -> None:
                body = self.rfile.read(int(self.headers.get("content-length") or 0))
                upload = UPLOAD.match(self.path) if self.command == "PUT" else None
                if upload and proxy.failing.is_set():
                    with proxy.lock:
                        proxy.refused.append(int(upload.group(2)))
                    if proxy.mode == "drop":
                        self.close_connection = True  # no answer at all
                        return
                    msg = b'{"detail": "proxy: service unavailable", "code": "unavailable"}'
                    self.send_response(503)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(msg)))
                    self.end_headers()
                    self.wfile.write(msg)
                    return
                headers = {k: v for k, v in self.headers.items() if k.lower() not in HOP}
                r = proxy.upstream.request(self.command, self.path, content=body, headers=headers)
                if upload and r.status_code < 300:
                    with proxy.lock:
                        proxy.accepted.append(int(upload.group(2)))
                self.send_response(r.status_code)
                for k, v in r.headers.items():
                    if k.lower() not in HOP:
                        self.send_header(k, v)
                self.send_header("Content-Length", str(len(r.content)))
                self.end_headers()
                self.wfile.write(r.content)

            do_GET = do_POST = do_PUT = do_DELETE = _any  # noqa: N815

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
        self.upstream.close()


@pytest.mark.parametrize("mode", ["503", "drop"])
def test_failed_uploads_are_kept_and_delivered_later_in_order(procs: Procs, mode: str) -> None:
    settings = RunSettings(algorithm="RandomPolicy", seed=4, iterations=240)
    want = expected(settings, synthetic_run)
    srv = procs.server(IMPB_LEASE_SECONDS=20)
    api = srv.api()
    run_id = api.post("/api/runs", json={"settings": settings.model_dump(mode="json")}).json()["id"]
    proxy = FlakyProxy(srv.url, mode)
    try:
        procs.worker(
            proxy.url,
            srv.token,
            "flaky",
            "--batch-size",
            "20",
            "--max-runs",
            "1",
            env={"IMPB_SYNTHETIC_DELAY": "0.015"},  # 12 batches, one every 0.3 s
            run_fn=SYNTHETIC,
        )
        wait_for(lambda: proxy.accepted, 30, "the first upload")
        proxy.failing.set()
        wait_for(lambda: len(proxy.refused) >= 4, 30, "uploads to be refused")
        during = run_of(api, run_id)
        assert during["status"] == "running"  # the run went on while its uploads failed
        proxy.failing.clear()
        wait_for(lambda: run_of(api, run_id)["status"] == "succeeded", 60, "the run to finish")
    finally:
        proxy.close()
    final = run_of(api, run_id)
    assert final["attempts"] == 1 and final["records"] == 240
    assert proxy.accepted == list(range(12))  # each batch accepted once, in order
    assert set(proxy.refused) <= set(range(1, 12))
    curves, digest, its = stored(api, run_id)
    assert (curves, digest) == want
    assert len(its) == 240 == len(set(its)) and its == sorted(its)
