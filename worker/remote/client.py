"""The HTTP client of the server's worker API (httpx). Imports nothing from ``server``.

Errors are mapped to this module's own at the boundary, so the worker loop decides by kind:
``ServerUnavailable`` (could not connect, timed out, 5xx: retry later), ``LeaseLost`` (409: the
run is no longer ours, stop it), ``AuthError`` (401/403: retrying will not help),
``ProtocolMismatch`` (409: the server speaks another protocol version: this worker must be
upgraded), ``WorkerBusy`` (409: this worker name holds its bound of runs), and
``RequestRejected`` (any other 4xx: a bug or bad input; the message is the server's).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any
from urllib.parse import quote

import httpx

from worker import __version__, platform_info
from worker.platform_info import cpu_model
from worker.plugins import registry
from worker.protocol import PROTOCOL_VERSION, EpisodeBatch
from worker.state_container import Encoded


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


class ProtocolMismatch(RequestRejected):
    """The server speaks another worker protocol version; the message names both."""


class WorkerBusy(RequestRejected):
    """This worker name holds as many runs as the server allows (an earlier run's report was
    lost: its lease ends, or the report is retried, before a new claim succeeds)."""


BY_CODE: dict[str, type[RequestRejected]] = {
    "lease_lost": LeaseLost,
    "protocol_mismatch": ProtocolMismatch,
    "worker_busy": WorkerBusy,
}


@dataclass(frozen=True)
class Assignment:
    run_id: int
    lease_id: str
    lease_seconds: float
    attempt: int
    settings: dict[str, Any]
    resume_from: int = 0  # iterations of the stored log kept: this attempt starts after them
    next_seq: int = 0  # the sequence number of this attempt's first upload

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Assignment:
        """The server's assignment; fields a newer server adds are ignored."""
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})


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
        protocol: int = PROTOCOL_VERSION,
        plugins: dict[str, dict[str, str]] | None = None,
        cpu: str | None = None,
    ) -> None:
        self.worker = worker
        self.host = host
        self.protocol = protocol  # another value only to test the server's refusal
        # What this worker says it can run and its CPU model, sent with every claim: the
        # installed plugins and this machine's CPU unless given (tests give others).
        self.plugins = registry.installed() if plugins is None else plugins
        self.cpu = cpu_model() if cpu is None else cpu
        self._http = httpx.Client(
            base_url=base_url.rstrip("/"),
            headers={
                "Authorization": f"Bearer {token}",
                "User-Agent": f"impb-worker/{__version__}",
                # The server honours a lease only from the token and worker name that claimed it.
                "X-Worker-Name": quote(worker, safe=""),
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
        _raise_for(method, path, resp)
        return resp.json() if resp.content else None

    def _call_object(self, method: str, path: str, **kwargs: Any) -> dict[str, Any]:
        """``_call`` for the routes whose answer is a JSON object (the server's schemas)."""
        got: dict[str, Any] = self._call(method, path, **kwargs)
        return got

    def health(self) -> dict[str, Any]:
        return self._call_object("GET", "/api/health")

    def claim(self) -> Assignment | None:
        body = {
            "worker": self.worker,
            "host": self.host,
            "version": __version__,
            "protocol": self.protocol,
            "plugins": self.plugins,
            "cpu": self.cpu[:200],
        }
        got = self._call("POST", "/api/worker/claim", json=body)["assignment"]
        return None if got is None else Assignment.from_json(got)

    def heartbeat(
        self,
        a: Assignment,
        *,
        iteration: int | None = None,
        rate: float | None = None,
        errors: dict[str, float] | None = None,
        global_error: float | None = None,
        phase: str | None = None,
        eta_seconds: float | None = None,
        curves: dict[str, Any] | None = None,
    ) -> HeartbeatAnswer:
        """Renew the lease; ``iteration`` None: no progress to report yet. ``curves``: the
        run's curves so far (the schedule's points up to ``iteration``), sent only when new."""
        body: dict[str, Any] = {
            "lease_id": a.lease_id,
            "iteration": iteration,
            "rate": rate,
            "errors": errors,
            "global_error": global_error,
            "phase": phase,
            "eta_seconds": eta_seconds,
        }
        if curves is not None:
            body["curves"] = curves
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
            "platform": platform_info.collect(),
        }
        return self._call_object("POST", f"/api/worker/runs/{a.run_id}/complete", json=body)

    def fail(self, a: Assignment, error: str, kind: str = "error") -> dict[str, Any]:
        """``kind``: "settings" when the run's settings were refused (it would fail again)."""
        body = {"lease_id": a.lease_id, "error": storable(error[-100_000:]), "kind": kind}
        return self._call_object("POST", f"/api/worker/runs/{a.run_id}/fail", json=body)

    def put_log(self, a: Assignment, text: str) -> dict[str, Any]:
        """Replace the run's stored worker log with ``text`` (the server keeps its tail)."""
        body = {"lease_id": a.lease_id, "text": storable(text[-2_000_000:])}
        return self._call_object("PUT", f"/api/worker/runs/{a.run_id}/log", json=body)

    # -- checkpoints (worker.checkpoint; the server's routes in server/api/routes/checkpoints.py)
    def upload_checkpoint(self, a: Assignment, data: bytes) -> dict[str, Any]:
        """Store the run's checkpoint; the server verifies it and keeps its log up to it."""
        return self._call_object(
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

    def upload_state(self, a: Assignment, state: Encoded) -> dict[str, Any]:
        """Store the run's state (``worker.state_container``), streamed: sent before the
        checkpoint that names it."""
        return self._call_object(
            "PUT",
            f"/api/worker/runs/{a.run_id}/checkpoint/state",
            content=_pieces(state),
            headers={
                "Content-Type": "application/octet-stream",
                "Content-Length": str(state.size),
                "X-Lease-Id": a.lease_id,
                "X-State-Sha256": state.sha256,
            },
        )

    def download_state(self, a: Assignment) -> bytes:
        """The state the resumed attempt's checkpoint names (``RequestRejected``, 404: none)."""
        return self._raw("GET", f"/api/worker/runs/{a.run_id}/checkpoint/state", a)[0]

    def discard_checkpoint(self, a: Assignment) -> dict[str, Any]:
        """Forget the checkpoint: the run's next attempt starts over from iteration 1."""
        return self._call_object(
            "POST",
            f"/api/worker/runs/{a.run_id}/checkpoint/discard",
            headers={"X-Lease-Id": a.lease_id},
        )

    def _raw(self, method: str, path: str, a: Assignment) -> tuple[bytes, httpx.Headers]:
        try:
            resp = self._http.request(method, path, headers={"X-Lease-Id": a.lease_id})
        except httpx.TransportError as exc:
            raise ServerUnavailable(f"{method} {path}: {type(exc).__name__}: {exc}") from exc
        _raise_for(method, path, resp)
        return resp.content, resp.headers

    def release(self, a: Assignment) -> dict[str, Any]:
        return self._call_object(
            "POST", f"/api/worker/runs/{a.run_id}/release", json={"lease_id": a.lease_id}
        )


def _pieces(state: Encoded, size: int = 1 << 20) -> Iterator[bytes]:
    """The container's bytes in pieces of at most ``size``: never a second copy of it whole."""
    for chunk in state.chunks():
        view = memoryview(chunk)
        for at in range(0, len(view), size):
            yield bytes(view[at : at + size])


def storable(text: str) -> str:
    """``text`` with what the server refuses in a string written out as escapes: NUL (``\\x00``)
    and lone surrogates (``\\udc80``, as ``surrogateescape`` decodes a stray byte). A run's log
    and error carry a subprocess's output as it came: refused, they would be lost."""
    text = text.replace("\x00", "\\x00")
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        text = text.encode("utf-8", "backslashreplace").decode("utf-8")
    return text


def _raise_for(method: str, path: str, resp: httpx.Response) -> None:
    """The client's own error for an answer of 400 and more (the one mapping of HTTP to it)."""
    if resp.status_code < 400:
        return
    detail, code = _detail(resp), _code(resp)
    msg = f"{method} {path}: HTTP {resp.status_code}: {detail}"
    if resp.status_code >= 500:
        raise ServerUnavailable(msg)
    if resp.status_code in (401, 403):
        raise AuthError(msg, resp.status_code, code)
    if resp.status_code == 409 and code in BY_CODE:
        raise BY_CODE[code](msg, resp.status_code, code)
    raise RequestRejected(msg, resp.status_code, code)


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
