"""schemathesis against the live server's OpenAPI document (``/openapi.json``), bounded.

A real uvicorn process on a loopback port (SQLite in a temporary data directory) holding an
experiment with a finished run, so generated ids sometimes name real objects. Every operation is
called with an admin token on generated input (valid and invalid), a bounded number of examples
each; the checks: no 5xx, the status code is one the document lists, and the body and its
content type conform to the documented schema.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

schemathesis = pytest.importorskip("schemathesis", reason="pip install schemathesis (dev extra)")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis.errors import Unsatisfiable  # noqa: E402
from schemathesis import checks as st_checks  # noqa: E402
from schemathesis.specs.openapi import checks as oa_checks  # noqa: E402

from bench.synthetic import records  # noqa: E402
from tests.helpers.procs import Procs, ServerProc  # noqa: E402
from worker.protocol import PROTOCOL_VERSION, EpisodeBatch  # noqa: E402
from worker.settings import RunSettings  # noqa: E402
from worker.world.spaces import SPACE_NAMES  # noqa: E402

CHECKS = [
    st_checks.not_a_server_error,
    oa_checks.status_code_conformance,
    oa_checks.content_type_conformance,
    oa_checks.response_schema_conformance,
]
MAX_EXAMPLES = 25


@pytest.fixture(scope="module")
def api_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProc]:
    procs = Procs(tmp_path_factory.mktemp("schemathesis"))
    try:
        srv = procs.server(IMPB_LEASE_SECONDS=600)
        api = srv.api()
        exp = api.post(
            "/api/experiments",
            json={
                "name": "st",
                "algorithms": ["IM-PB", "RandomPolicy"],
                "seeds": [0],
                "settings": {"iterations": 20, "evaluation": {"early": [0, 10], "every": 10}},
            },
        ).json()
        a = api.post(
            "/api/worker/claim", json={"protocol": PROTOCOL_VERSION, "worker": "st"}
        ).json()["assignment"]
        settings_ = RunSettings.model_validate(a["settings"])
        batch = EpisodeBatch.from_records(records(settings_, 0, 20))
        api.put(
            f"/api/worker/runs/{a['run_id']}/episodes/0",
            content=batch.to_bytes(),
            headers={"X-Lease-Id": a["lease_id"], "Content-Type": "application/octet-stream"},
        ).raise_for_status()
        api.post(
            f"/api/worker/runs/{a['run_id']}/complete",
            json={
                "lease_id": a["lease_id"],
                "iterations_done": 20,
                "seconds": 1.0,
                "curves": {  # the run's schedule: 0, 10, 20
                    "iterations": [0, 10, 20],
                    "spaces": {name: [1.0, 0.5, 0.25] for name in SPACE_NAMES},
                    "global": [1.0, 0.5, 0.25],
                },
                "analysis": {},
                "regions": {},
            },
        ).raise_for_status()
        assert exp["id"] == 1
        yield srv
    finally:
        procs.close()


@pytest.fixture(scope="module")
def api_schema(api_server: ServerProc):  # type: ignore[no-untyped-def]
    return schemathesis.openapi.from_url(f"{api_server.url}/openapi.json")


def _operations(schema) -> list:  # type: ignore[no-untyped-def]
    return [r.ok() for r in schema.get_all_operations()]


# schemathesis' own pytest plugin (``from_fixture``/``parametrize``) does not run under pytest 9
# (it reads ``Function._nodeid``), so the cases are drawn here with hypothesis directly.
@pytest.mark.timeout(300)
@pytest.mark.parametrize("mode", ["positive", "negative"])
def test_api_conforms_to_its_openapi_document(
    api_schema, api_server: ServerProc, mode: str
) -> None:  # type: ignore[no-untyped-def]
    headers = {"Authorization": f"Bearer {api_server.token}"}
    failures: list[str] = []
    operations = _operations(api_schema)
    assert len(operations) >= 20
    for op in operations:
        strategy = op.as_strategy(generation_mode=schemathesis.GenerationMode(mode))

        @given(case=strategy)
        @settings(
            # 25 under ci and dev (whose default is 100), more under explore.
            max_examples=MAX_EXAMPLES * settings.default.max_examples // 100,
            deadline=None,
            suppress_health_check=list(HealthCheck),
        )  # derandomized in CI, exploring elsewhere: the suite's profile (tests/conftest.py)
        def check(case) -> None:  # type: ignore[no-untyped-def]
            case.call_and_validate(
                base_url=api_server.url, headers=headers, checks=CHECKS, timeout=30
            )

        try:
            check()
        except Unsatisfiable:  # no parameters and no body: nothing to make invalid
            assert mode == "negative", op.label
        except Exception as exc:  # collect every operation's failure, then report them all
            failures.append(f"{op.label}: {type(exc).__name__}: {str(exc)[:1500]}")
    assert not failures, "\n\n".join(failures)


def test_the_document_lists_every_api_route(api_schema) -> None:  # type: ignore[no-untyped-def]
    paths = set(api_schema.raw_schema["paths"])
    assert "/api/worker/claim" in paths and "/api/runs/{run_id}/scatter" in paths
    assert len(paths) >= 20
