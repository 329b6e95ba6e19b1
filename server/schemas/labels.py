"""Tags and notes: what a researcher attaches to experiments and runs, searchable later."""

from __future__ import annotations

from typing import Annotated

from pydantic import AfterValidator, Field, StringConstraints

MAX_TAGS = 50


def _no_nul(text: str) -> str:
    """PostgreSQL text cannot hold NUL: refused here (422) rather than by the driver."""
    if "\x00" in text:
        raise ValueError("must not contain the NUL character")
    return text


Text = Annotated[str, AfterValidator(_no_nul)]
Tag = Annotated[
    str,
    StringConstraints(strip_whitespace=True, min_length=1, max_length=64),
    AfterValidator(_no_nul),
]
Name = Annotated[str, Field(min_length=1, max_length=200), AfterValidator(_no_nul)]


def _unique(tags: list[str]) -> list[str]:
    """Repeats dropped, first order kept: a tag set that reads the way it was typed."""
    return list(dict.fromkeys(tags))


Tags = Annotated[list[Tag], Field(max_length=MAX_TAGS), AfterValidator(_unique)]
Notes = Annotated[str, Field(max_length=100_000), AfterValidator(_no_nul)]
