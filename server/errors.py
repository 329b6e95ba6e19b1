"""The service's errors, written down in one place.

Storage code raises these (never a driver's exception); the app maps each to one HTTP status, so
a route cannot leak a 500 for a condition it knows about.
"""

from __future__ import annotations

from typing import Any


class ServiceError(Exception):
    """Base of every error the service raises on purpose."""

    status_code = 500
    code = "error"

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class NotFound(ServiceError):  # noqa: N818 - named as the HTTP condition
    status_code = 404
    code = "not_found"


class InvalidInput(ServiceError):  # noqa: N818 - named as the HTTP condition
    status_code = 422
    code = "invalid"


class InvalidFields(InvalidInput):
    """Invalid input found past the request's schema (against the run's settings), as a list of
    pydantic-style errors (``loc``, ``msg``, ``type``) so that it reads as a schema's 422 does."""

    def __init__(self, errors: list[dict[str, Any]]) -> None:
        first = errors[0]
        loc = ".".join(str(p) for p in first["loc"])
        super().__init__(f"{loc}: {first['msg']}")
        self.errors = errors


class Conflict(ServiceError):  # noqa: N818 - named as the HTTP condition
    """The request is well formed but the state does not allow it (e.g. cancel a finished run)."""

    status_code = 409
    code = "conflict"


class LeaseLost(Conflict):
    """The worker's lease is gone: expired and re-queued, cancelled, or held by another worker."""

    code = "lease_lost"


class WorkerBusy(Conflict):
    """The worker name holds as many runs as it may (``Settings.max_runs_per_worker``)."""

    code = "worker_busy"


class ProtocolMismatch(Conflict):
    """The worker speaks another protocol version than the server."""

    code = "protocol_mismatch"


class Unauthorized(ServiceError):  # noqa: N818 - named as the HTTP condition
    status_code = 401
    code = "unauthorized"


class Forbidden(ServiceError):  # noqa: N818 - named as the HTTP condition
    status_code = 403
    code = "forbidden"


class StorageError(ServiceError):
    """The database failed (locked too long, connection lost); retrying may help."""

    status_code = 503
    code = "storage_unavailable"


class StorageFull(StorageError):  # noqa: N818 - named as the HTTP condition
    """The disk under the database is full: nothing was written; reads still work, and writes
    succeed again once space is freed (a worker keeps its batches and retries)."""

    status_code = 507
    code = "storage_full"


class SchemaOutOfDate(ServiceError):  # noqa: N818 - named as the HTTP condition
    """The database schema is older (or newer) than the code; the message names the fix."""

    status_code = 503
    code = "schema_out_of_date"
