"""The number types of every settings model (run, learner, world, evaluation).

pydantic's lax mode takes ``true`` for 1 and ``false`` for 0 in an integer or float field, so
``"iterations": true`` would quietly run one iteration: a boolean in a numeric field is a mistake
to report, not a number. Non-finite floats (NaN, Infinity) are refused by each model's
``allow_inf_nan=False`` (``FINITE``); numeric strings ("25") stay accepted, as a form sends them.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BeforeValidator, ConfigDict


def _not_a_boolean(value: object) -> object:
    if isinstance(value, bool):
        raise ValueError("a boolean is not a number here")
    return value


Integer = Annotated[int, BeforeValidator(_not_a_boolean)]
Real = Annotated[float, BeforeValidator(_not_a_boolean)]

# Every settings model's configuration: frozen (hashable: worlds are cached per configuration),
# unknown fields refused, finite numbers only.
FINITE = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)
