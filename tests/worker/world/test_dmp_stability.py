"""The DMP's stability bound (``WorldConfig._dmp_is_stable``): derived on the linear recurrence,
then checked either side with the world's own integration (``rollout_reference``) and a run.

The semi-implicit Euler step (docs/model.md, "The DMP"), without the forcing term and with
``e = q - g``, is
``v' = (1 - a) v - (dt K / tau) e``, ``e' = e + (dt / tau) v'``, with ``a = dt D / tau`` and
``b = dt^2 K / tau^2``. The settings refuse ``a`` outside (0, 2) or ``2a + b >= 4``.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from pydantic import ValidationError

from worker import runner
from worker.protocol import EpisodeBatch
from worker.settings import RunSettings
from worker.world.config import WorldConfig
from worker.world.dmp import rollout_reference
from worker.world.spaces import SPACES

# 2a + b = 4 with the default K = 100, D = 20, tau = 1: 40 dt + 100 dt^2 = 4.
DT_EDGE = (-40 + math.sqrt(40**2 + 16 * 100)) / 200
INSIDE, OUTSIDE = DT_EDGE * 0.99, DT_EDGE * 1.01


def _step_matrix(a: float, b: float, dt: float, tau: float) -> np.ndarray:
    """One step of the recurrence on (e, v), applied to the unit vectors (the test's own
    statement of the model's loop, not the module's)."""
    k = b * tau**2 / dt**2
    out = np.empty((2, 2))
    for col, (e, v) in enumerate(((1.0, 0.0), (0.0, 1.0))):
        v1 = v + dt * (-k * e - (a * tau / dt) * v) / tau
        e1 = e + dt * v1 / tau
        out[:, col] = (e1, v1)
    return out


def _bound(a: float, b: float) -> bool:
    return 0 < a < 2 and 2 * a + b < 4


def test_the_bound_is_where_the_recurrence_stops_contracting() -> None:
    """Spectral radius < 1 exactly inside the bound, on a grid away from its edge."""
    checked = 0
    for a, b, dt, tau in itertools.product(
        np.linspace(-0.5, 2.5, 31), np.linspace(0.01, 5, 26), (0.01, 0.3), (0.5, 2.0)
    ):
        margin = min(abs(a), abs(a - 2), abs(2 * a + b - 4))
        if margin < 1e-3:
            continue
        radius = max(abs(np.linalg.eigvals(_step_matrix(a, b, dt, tau))))
        assert (radius < 1) == _bound(a, b), (a, b, radius)
        checked += 1
    assert checked > 3000


def _config(**fields: float) -> WorldConfig:
    """A world built without validation: the raw DMP, to show what the bound refuses."""
    return WorldConfig.model_construct(**{**WorldConfig().model_dump(), **fields})


@pytest.mark.parametrize(
    "fields",
    [
        {"dt": OUTSIDE},  # 2a + b just over 4
        {"dt": 0.51, "K": 1.0, "D": 1.0},  # the phase: dt * alpha / tau = 2.04
    ],
)
def test_just_outside_the_bound_the_raw_dmp_diverges_and_the_settings_refuse_it(
    fields: dict[str, float],
) -> None:
    cfg = _config(steps=2000, **fields)
    with np.errstate(all="ignore"):
        q = rollout_reference(cfg, np.zeros(3), np.full(3, 0.5), np.full((3, 3), 0.3))
    assert not np.isfinite(q).all() or np.abs(q).max() > 1e6
    with pytest.raises(ValidationError) as err:
        WorldConfig(**fields)
    assert "diverges unless" in str(err.value)
    if "K" not in fields:
        assert "0 < a < 2 and 2a + b < 4" in str(err.value) and "a = dt*D/tau" in str(err.value)
    else:
        assert "dt*alpha/tau < 2" in str(err.value)


@pytest.mark.parametrize("fields", [{"dt": INSIDE}, {"dt": 0.49, "K": 1.0, "D": 1.0}])
def test_just_inside_the_bound_the_dmp_settles_and_a_run_has_finite_outcomes(
    fields: dict[str, float],
) -> None:
    cfg = _config(steps=2000, **fields)
    goal = np.full(3, 0.5)
    q = rollout_reference(cfg, np.zeros(3), goal, np.full((3, 3), 0.3))
    assert np.isfinite(q).all() and np.abs(q[-1] - goal).max() < 1e-3
    settings = RunSettings(
        algorithm="IM-PB",
        iterations=30,
        world=WorldConfig(**fields),  # validation accepts it
        evaluation={"early": [0, 10], "every": 10, "analysis_goals": 50},
    )
    batches: list[EpisodeBatch] = []
    out = runner.run(settings, on_batch=batches.append, batch_size=10)
    assert out.complete and out.iterations_done == 30
    log = EpisodeBatch.concatenate(batches)
    assert len(log) == 30
    tip = log.outcomes[:, SPACES[0].slice]  # Omega0, the tip, is reached by every finite execution
    assert np.isfinite(tip).all()
    assert not np.isinf(log.outcomes).any()


def test_no_damping_is_refused_too() -> None:
    """``a = 0`` (D = 0) is not inside the bound: the DMP then never settles on its goal."""
    with pytest.raises(ValidationError, match="0 < a < 2"):
        WorldConfig(D=0.0)
