"""Bad input at the library's boundaries (hypothesis) and over the size limit (a live server).

Each boundary answers a clear ``ValueError`` / ``ValidationError`` or a result, never another
exception and never a hang (pytest-timeout bounds every test):
- ``EpisodeBatch.from_bytes``: what the server parses from every upload; a batch it accepts must
  also export (records, NDJSON, CSV), since the server stores it and serves it later.
- ``World.execute``: policies of any shape and value.
- ``RunSettings`` (with ``LearnerConfig``, ``WorldConfig``, ``EvaluationConfig``): any JSON; a
  configuration it accepts builds a world and runs a few iterations of every learner.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from hypothesis import HealthCheck, event, given
from hypothesis import settings as hsettings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from pydantic import ValidationError

from bench.synthetic import records
from server.errors import InvalidInput
from server.settings import Settings
from server.stores import episodes as server_episodes
from server.stores.protocol_checks import read_batch
from tests.helpers.live_server import LiveServer
from worker.protocol import PROTOCOL_VERSION, EpisodeBatch
from worker.settings import RunSettings
from worker.world import World
from worker.world.config import WorldConfig

VALID = EpisodeBatch.from_records(records(RunSettings(algorithm="RandomPolicy", seed=1), 0, 6))
FIELDS = EpisodeBatch.FIELDS

dtypes = st.sampled_from(["int8", "int16", "int64", "uint8", "float64", "float32", "bool", "U3"])
any_array = hnp.arrays(
    dtype=dtypes,
    shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=7),
    elements=None,
)


def _npz(arrays: dict[str, np.ndarray]) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


@st.composite
def batch_bytes(draw: st.DrawFn) -> bytes:
    kind = draw(st.sampled_from(["mutate", "drop", "bytes", "truncate"]))
    arrays = {f: getattr(VALID, f) for f in FIELDS}
    if kind == "bytes":
        return draw(st.binary(max_size=300))
    if kind == "truncate":
        data = VALID.to_bytes()
        return data[: draw(st.integers(0, len(data) - 1))]
    if kind == "drop":
        del arrays[draw(st.sampled_from(FIELDS))]
        return _npz(arrays)
    for f in draw(st.lists(st.sampled_from(FIELDS), min_size=1, max_size=3, unique=True)):
        if draw(st.booleans()):
            arrays[f] = draw(any_array)
        else:  # same shape and dtype, other values (codes out of range, NaN, negatives)
            a = arrays[f]
            arrays[f] = draw(hnp.arrays(a.dtype, a.shape))
    return _npz(arrays)


def _consume(batch: EpisodeBatch) -> None:
    """Everything the server does later with a stored batch."""
    assert len(batch) >= 0
    batch.digest()
    batch.records()
    for _ in server_episodes.ndjson_lines(iter([batch])):
        pass
    for _ in server_episodes.csv_lines(iter([batch]), batch.policies.shape[1]):
        pass
    EpisodeBatch.concatenate([batch, batch])


@pytest.mark.timeout(180)
@hsettings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(batch_bytes())
def test_episode_batch_from_bytes_is_a_batch_or_a_value_error(data: bytes) -> None:
    try:
        batch = EpisodeBatch.from_bytes(data)
    except ValueError as exc:
        assert str(exc).startswith("episode batch")
        return
    _consume(batch)


@st.composite
def overwritten(draw: st.DrawFn) -> bytes:
    """The valid plain batch with a few bytes overwritten anywhere: zip and ``.npy`` headers,
    sizes, compression methods, the data."""
    data = bytearray(VALID.to_bytes())
    for _ in range(draw(st.integers(1, 8))):
        data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
    return bytes(data)


UPLOAD_SETTINGS = RunSettings(algorithm="RandomPolicy", seed=1, iterations=6)


@pytest.mark.timeout(180)
@hsettings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(batch_bytes(), overwritten()))
def test_an_upload_is_read_as_a_batch_or_refused_as_invalid_input(data: bytes) -> None:
    """``protocol_checks.read_batch`` (headers, then arrays) on what any worker token may send:
    ``InvalidInput`` (a 422) or a batch the server can serve, never another exception."""
    try:
        batch = read_batch(data, UPLOAD_SETTINGS)
    except InvalidInput as exc:
        event(exc.message.split(":")[0])
        return
    _consume(batch)


def test_the_valid_batch_round_trips() -> None:
    back = EpisodeBatch.from_bytes(VALID.to_bytes())
    assert back.digest() == VALID.digest()
    _consume(back)


policies = st.one_of(
    hnp.arrays(
        np.float64,
        hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=30),
        elements=st.floats(allow_nan=True, allow_infinity=True, width=64),
    ),
    hnp.arrays(np.float64, st.tuples(st.integers(1, 6), st.just(13)), elements=st.floats(-1, 1)),
    st.lists(st.one_of(st.floats(), st.text(max_size=2), st.none()), max_size=30),
    st.text(max_size=10),
)


@pytest.mark.timeout(120)
@hsettings(max_examples=200, deadline=None)
@given(policies)
def test_world_execute_is_an_execution_or_a_value_error(policy: Any) -> None:
    world = World(WorldConfig())
    try:
        ex = world.execute(policy)
    except ValueError as exc:
        assert str(exc).startswith("policy")
        return
    assert ex.outcomes.shape[0] == np.asarray(policy).reshape(-1, 13).shape[0]


weird = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**40), 2**40),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, 2, -1, 0.5, 1e-9, 1e9, "1", "x", [], {}, [0.0, 0.0, 0.0]]),
    st.lists(st.floats(-2, 2), max_size=5),
)
plausible = st.one_of(st.floats(0, 3), st.integers(1, 12))
LEARNER_FIELDS = [
    "gamma",
    "max_random_size",
    "max_policy_size",
    "neighbours",
    "ridge",
    "local_noise",
    "explore_base",
    "explore_slope",
    "interest_window",
    "split_threshold",
    "min_split_width",
    "p_mode1",
    "p_mode2",
    "p_mode3",
    "p_random_procedure",
]
WORLD_FIELDS = [
    "link_length",
    "n_joints",
    "reset_angles",
    "floor",
    "K",
    "D",
    "dt",
    "steps",
    "n_basis",
    "pen_rest",
    "joystick_half_side",
    "grab_radius",
    "break_press",
]


VALID_LEARNER = {
    "gamma": st.floats(0.01, 5),
    "max_random_size": st.integers(1, 6),
    "max_policy_size": st.integers(2, 8),
    "neighbours": st.integers(1, 30),
    "local_noise": st.floats(0, 1),
    "interest_window": st.integers(1, 40),
    "split_threshold": st.integers(2, 40),
    "min_split_width": st.floats(0, 0.5),
    "explore_base": st.floats(0, 1),
}


@st.composite
def settings_json(draw: st.DrawFn) -> dict[str, Any]:
    """Half plausible (edges of the valid ranges: they must run), half anything at all."""
    if draw(st.booleans()):
        keys = draw(st.lists(st.sampled_from(sorted(VALID_LEARNER)), max_size=5, unique=True))
        joints = draw(st.integers(1, 6))
        return {
            "algorithm": draw(st.sampled_from(["IM-PB", "SAGG-RIAC", "Random-PB", "RandomPolicy"])),
            "seed": draw(st.integers(0, 2**32 - 1)),
            "iterations": draw(st.integers(1, 15)),
            "learner": {k: draw(VALID_LEARNER[k]) for k in keys},
            "world": {
                "n_joints": joints,
                "reset_angles": [0.0] * joints,
                "steps": draw(st.integers(1, 60)),
                "link_length": draw(st.floats(0.05, 1)),
                # Around the DMP's stability bound: either side must validate or run.
                **draw(
                    st.fixed_dictionaries(
                        {},
                        optional={
                            "dt": st.floats(0.001, 0.12),
                            "D": st.floats(0.01, 60),
                            "K": st.floats(0.01, 600),
                            "tau": st.floats(0.2, 3),
                            "alpha": st.floats(0.01, 60),
                        },
                    )
                ),
            },
            "evaluation": {"early": [0, 5], "every": 5, "analysis_goals": 20},
        }

    def part(fields: list[str]) -> dict[str, Any]:
        keys = draw(st.lists(st.sampled_from(fields), max_size=4, unique=True))
        return {k: draw(st.one_of(plausible, weird)) for k in keys}

    out: dict[str, Any] = {
        "algorithm": draw(st.sampled_from(["IM-PB", "SAGG-RIAC", "Random-PB", "RandomPolicy", ""])),
        "seed": draw(st.one_of(st.integers(-5, 2**33), weird)),
        "iterations": draw(st.integers(-1, 12)),
        "learner": part([*LEARNER_FIELDS, "unknown_field"]),
        "world": {**part(WORLD_FIELDS), "steps": draw(st.integers(-1, 60))},
        "evaluation": {"early": [0, 5], "every": 5, "analysis_goals": 20},
    }
    if draw(st.booleans()):
        out["evaluation"] = {
            "analysis_goals": 20,
            **draw(
                st.dictionaries(
                    st.sampled_from(["early", "every", "analysis_spaces", "unreached_error"]),
                    st.one_of(weird, st.lists(st.integers(-8, 8), max_size=3)),
                )
            ),
        }
    return out


@pytest.mark.timeout(240)
@hsettings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(settings_json())
def test_run_settings_are_validated_and_what_passes_runs(data: dict[str, Any]) -> None:
    from worker import runner

    try:
        s = RunSettings.model_validate(data)
    except ValidationError as exc:
        assert exc.errors() and all(e["loc"] for e in exc.errors())
        event("invalid settings: ValidationError")
        return
    event("valid settings: run")
    out = runner.run(s)  # a handful of iterations: must not raise
    assert out.complete and out.iterations_done == s.iterations


# -- the size limit (a live server with a 1 MB limit) ---------------------------------------------
@pytest.fixture
def settings(db_url: str, tmp_path: Path) -> Settings:
    """The server fixtures' settings (``db`` and ``live_server`` use them), a 1 MB body limit."""
    return Settings(data_dir=tmp_path / "data", database_url=db_url, max_body_bytes=1_000_000)


def test_a_body_over_the_limit_gets_413(live_server: LiveServer, admin_token: str) -> None:
    api = httpx.Client(
        base_url=live_server.url, headers={"Authorization": f"Bearer {admin_token}"}, timeout=30
    )
    run = api.post("/api/runs", json={"settings": {"algorithm": "IM-PB", "iterations": 6}})
    assert run.status_code == 201
    claim = api.post(
        "/api/worker/claim", json={"protocol": PROTOCOL_VERSION, "worker": "w"}
    ).json()["assignment"]
    url = f"/api/worker/runs/{claim['run_id']}/episodes/0"
    lease = {"X-Lease-Id": claim["lease_id"], "Content-Type": "application/octet-stream"}
    big = b"\0" * 1_000_001
    r = api.put(url, content=big, headers=lease)
    assert r.status_code == 413 and r.json()["code"] == "too_large"
    assert "at most 1000000" in r.json()["detail"]

    def chunks():  # no Content-Length: counted as it arrives
        for _ in range(20):
            yield b"\0" * 100_000

    r = api.put(url, content=chunks(), headers=lease)
    assert r.status_code == 413
    r = api.post("/api/runs", json={"settings": {"algorithm": "IM-PB"}, "x": "y" * 1_000_001})
    assert r.status_code == 413
    # Under the limit, the same route still works, and the server is unharmed.
    ok = api.put(url, content=VALID.to_bytes(), headers=lease)
    assert ok.status_code == 200 and ok.json()["stored"] is True
    assert api.get(f"/api/runs/{claim['run_id']}").json()["records"] == len(VALID)


def test_html_in_a_run_name_is_shown_escaped() -> None:
    """In a real browser: ``tests/webui/test_browser.py::test_launch_sweep_and_follow_it`` (the
    runs table) and ``::test_experiment_page_draws_the_data`` (the experiment's title) launch a
    sweep named with ``<img onerror>``, ``<script>`` and quotes, and check the page shows the text
    as typed and that no injected script ran (``window.__xss`` stays unset)."""
    src = (Path(__file__).resolve().parents[1] / "webui" / "test_browser.py").read_text()
    assert "window.__xss" in src and "<script>" in src
