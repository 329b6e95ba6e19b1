"""The HTTP client of the server's worker API (httpx). Imports nothing from ``server``.

Errors are mapped to this module's own at the boundary, so the worker loop decides by kind:
``ServerUnavailable`` (could not connect, timed out, 5xx: retry later), ``LeaseLost`` (409: the
run is no longer ours, stop it), ``AuthError`` (401/403: retrying will not help), and
``RequestRejected`` (any other 4xx: a bug or bad input; the message is the server's).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import httpx

from worker import __version__
from worker.protocol import EpisodeBatch


class ClientError(Exception):
    """Base of the worker client's errors."""


class ServerUnavailable(ClientError):  # noqa: N818 - named as the HTTP condition
    """The server could not be reached or failed; the call may succeed later."""


class RequestRejected(ClientError):  # noqa: N818 - named as the HTTP condition
    """The server refused the request (4xx); ``status`` and ``code`` say why."""

    def __init__(self, message: str, status: int, code: str = "") -> None:
        super().__init__(message)
        self.status = status
        self.code = code


class AuthError(RequestRejected):
    """The token is missing, wrong, or lacks the scope."""


class LeaseLost(RequestRejected):
    """The run is no longer leased to us (expired and re-queued, cancelled, or finished)."""


@dataclass(frozen=True)
class Assignment:
    run_id: int
    lease_id: str
    lease_seconds: float
    attempt: int
    settings: dict[str, Any]
    resume_from: int = 0  # leading records of the stored log this attempt keeps (contract 2)


@dataclass(frozen=True)
class HeartbeatAnswer:
    cancelled: bool
    status: str


class WorkerClient:
    """One worker's connection to the server (``base_url`` like ``http://127.0.0.1:8000``)."""

    def __init__(
        self,
        base_url: str,
        token: str,
        worker: str,
        *,
        host: str = "",
        timeout: float = 30.0,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        self.worker = worker
        self.host = host
        self._http = httpx.Client(
            base_url=base_url.rstrip("/"),
            headers={
                "Authorization": f"Bearer {token}",
                "User-Agent": f"impb-worker/{__version__}",
            },
            timeout=timeout,
            transport=transport,
        )

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> WorkerClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _call(self, method: str, path: str, **kwargs: Any) -> Any:
        try:
            resp = self._http.request(method, path, **kwargs)
        except httpx.TransportError as exc:  # connect, read, timeouts, protocol
            raise ServerUnavailable(f"{method} {path}: {type(exc).__name__}: {exc}") from exc
        if resp.status_code >= 500:
            raise ServerUnavailable(f"{method} {path}: HTTP {resp.status_code}: {_detail(resp)}")
        if resp.status_code >= 400:
            detail, code = _detail(resp), _code(resp)
            msg = f"{method} {path}: HTTP {resp.status_code}: {detail}"
            if resp.status_code in (401, 403):
                raise AuthError(msg, resp.status_code, code)
            if resp.status_code == 409 and code == "lease_lost":
                raise LeaseLost(msg, resp.status_code, code)
            raise RequestRejected(msg, resp.status_code, code)
        return resp.json() if resp.content else None

    def health(self) -> dict[str, Any]:
        return self._call("GET", "/api/health")

    def claim(self) -> Assignment | None:
        body = {"worker": self.worker, "host": self.host, "version": __version__}
        got = self._call("POST", "/api/worker/claim", json=body)["assignment"]
        return None if got is None else Assignment(**got)

    def heartbeat(
        self,
        a: Assignment,
        *,
        iteration: int = 0,
        rate: float | None = None,
        errors: dict[str, float] | None = None,
        global_error: float | None = None,
    ) -> HeartbeatAnswer:
        body = {
            "lease_id": a.lease_id,
            "iteration": iteration,
            "rate": rate,
            "errors": errors,
            "global_error": global_error,
        }
        got = self._call("POST", f"/api/worker/runs/{a.run_id}/heartbeat", json=body)
        return HeartbeatAnswer(cancelled=got["cancelled"], status=got["status"])

    def upload(self, a: Assignment, seq: int, batch: EpisodeBatch | bytes) -> bool:
        """Send batch ``seq``; True if stored now, False if the server already had it."""
        data = batch if isinstance(batch, bytes) else batch.to_bytes()
        got = self._call(
            "PUT",
            f"/api/worker/runs/{a.run_id}/episodes/{seq}",
            content=data,
            headers={"Content-Type": "application/octet-stream", "X-Lease-Id": a.lease_id},
        )
        return bool(got["stored"])

    def complete(
        self,
        a: Assignment,
        *,
        iterations_done: int,
        seconds: float,
        curves: dict[str, Any],
        analysis: dict[str, Any],
        regions: dict[str, Any],
    ) -> dict[str, Any]:
        body = {
            "lease_id": a.lease_id,
            "iterations_done": iterations_done,
            "seconds": seconds,
            "curves": curves,
            "analysis": analysis,
            "regions": regions,
            "version": __version__,
        }
        return self._call("POST", f"/api/worker/runs/{a.run_id}/complete", json=body)

    def fail(self, a: Assignment, error: str) -> dict[str, Any]:
        body = {"lease_id": a.lease_id, "error": error[-100_000:]}
        return self._call("POST", f"/api/worker/runs/{a.run_id}/fail", json=body)

    # -- checkpoints (worker.checkpoint; the server's routes in server/api/routes/checkpoints.py)
    def upload_checkpoint(self, a: Assignment, data: bytes) -> dict[str, Any]:
        """Store the run's checkpoint; the server verifies it and keeps its log up to it."""
        return self._call(
            "PUT",
            f"/api/worker/runs/{a.run_id}/checkpoint",
            content=data,
            headers={"Content-Type": "application/json", "X-Lease-Id": a.lease_id},
        )

    def download_checkpoint(self, a: Assignment) -> bytes:
        return self._raw("GET", f"/api/worker/runs/{a.run_id}/checkpoint", a)[0]

    def download_kept_log(self, a: Assignment) -> tuple[bytes, int]:
        """The stored log a resumed attempt keeps (``worker.journal`` framing) and the
        sequence number its next upload must carry."""
        data, headers = self._raw("GET", f"/api/worker/runs/{a.run_id}/checkpoint/log", a)
        return data, int(headers.get("x-next-seq", "0"))

    def discard_checkpoint(self, a: Assignment) -> dict[str, Any]:
        """Forget the checkpoint: the run's next attempt starts over from iteration 1."""
        return self._call(
            "POST",
            f"/api/worker/runs/{a.run_id}/checkpoint/discard",
            headers={"X-Lease-Id": a.lease_id},
        )

    def _raw(self, method: str, path: str, a: Assignment) -> tuple[bytes, httpx.Headers]:
        try:
            resp = self._http.request(method, path, headers={"X-Lease-Id": a.lease_id})
        except httpx.TransportError as exc:
            raise ServerUnavailable(f"{method} {path}: {type(exc).__name__}: {exc}") from exc
        if resp.status_code >= 400:
            self._call_error(method, path, resp)
        return resp.content, resp.headers

    def _call_error(self, method: str, path: str, resp: httpx.Response) -> None:
        detail, code = _detail(resp), _code(resp)
        msg = f"{method} {path}: HTTP {resp.status_code}: {detail}"
        if resp.status_code >= 500:
            raise ServerUnavailable(msg)
        if resp.status_code in (401, 403):
            raise AuthError(msg, resp.status_code, code)
        if resp.status_code == 409 and code == "lease_lost":
            raise LeaseLost(msg, resp.status_code, code)
        raise RequestRejected(msg, resp.status_code, code)

    def release(self, a: Assignment) -> dict[str, Any]:
        return self._call(
            "POST", f"/api/worker/runs/{a.run_id}/release", json={"lease_id": a.lease_id}
        )


def _detail(resp: httpx.Response) -> str:
    try:
        body = resp.json()
    except ValueError:
        return resp.text[:300]
    detail = body.get("detail", body) if isinstance(body, dict) else body
    if isinstance(detail, list):  # FastAPI's validation errors: name each field
        return "; ".join(
            f"{'.'.join(str(p) for p in e.get('loc', []))}: {e.get('msg', '')}" for e in detail
        )
    return str(detail)


def _code(resp: httpx.Response) -> str:
    try:
        body = resp.json()
    except ValueError:
        return ""
    return str(body.get("code", "")) if isinstance(body, dict) else ""
