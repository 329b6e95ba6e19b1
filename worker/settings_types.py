"""The number types of every settings model (run, learner, world, evaluation), and of the
server's request schemas.

pydantic's lax mode takes ``true`` for 1 and ``false`` for 0 in an integer or float field, so
``"iterations": true`` would quietly run one iteration: a boolean in a numeric field is a mistake
to report, not a number. It also takes ``5.0`` (and the string ``"5.0"``) for 5 in an integer
field, while ``5.9`` is refused: a number with a decimal point where a count or an id belongs is
a mistake of the sender too, so ``Integer`` refuses every float (and every numeric string with a
decimal point), whole or not; a JSON integer is written without one. Non-finite floats (NaN,
Infinity) are refused by each model's ``allow_inf_nan=False`` (``FINITE``); numeric strings
("25") stay accepted, as a form sends them.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BeforeValidator, ConfigDict
from pydantic_core import PydanticCustomError


def _not_a_boolean(value: object) -> object:
    if isinstance(value, bool):
        raise ValueError("a boolean is not a number here")
    return value


def _whole_number(value: object) -> object:
    """Booleans and numbers with a decimal point are refused; integers and integer strings are
    left to pydantic. The refusal is pydantic's own kind of integer error (type and message), so
    every reader of a 422 (the dashboard's forms among them) reads it as the integer error it is."""
    _not_a_boolean(value)
    if isinstance(value, float) or (isinstance(value, str) and "." in value):
        kind = "int_from_float" if isinstance(value, float) else "int_parsing"
        raise PydanticCustomError(
            kind,
            "Input should be a valid integer, written without a decimal point (not {value})",
            {"value": f"{value!r:.40}"},
        )
    return value


Integer = Annotated[int, BeforeValidator(_whole_number)]
Real = Annotated[float, BeforeValidator(_not_a_boolean)]

# Every settings model's configuration: frozen (hashable: worlds are cached per configuration),
# unknown fields refused, finite numbers only.
FINITE = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)
