"""The state container (``worker.state_container``): any tree of plain arrays and numbers
round-trips bit for bit; it refuses another version, a truncated container, any changed byte
(a bad digest), a state not the one named, and anything but plain values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from worker.checkpoint import CheckpointError
from worker.state_container import MAGIC, VERSION, decode, encode

DTYPES = st.sampled_from(["<f8", "<f4", "<i8", "<i4", "<i2", "<u1", "|b1"])
ARRAYS = DTYPES.flatmap(
    lambda dt: hnp.arrays(np.dtype(dt), hnp.array_shapes(min_dims=0, max_dims=3, min_side=0))
)
SCALARS = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**130), max_value=2**130)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=20)
)
TREES = st.recursive(
    SCALARS | ARRAYS,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)


def same(a: object, b: object) -> bool:
    """Equal, arrays by dtype, shape and bytes, floats by bits (NaN equal to NaN)."""
    if isinstance(a, np.ndarray):
        return (
            isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and a.tobytes() == b.tobytes()
        )
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(same, a, b))
    if isinstance(a, float):
        return isinstance(b, float) and (a == b or (math.isnan(a) and math.isnan(b)))
    return type(a) is type(b) and a == b


@given(TREES)
def test_any_plain_tree_round_trips_bit_for_bit(tree: object) -> None:
    enc = encode(tree)
    data = enc.to_bytes()
    assert len(data) == enc.size and data[-32:].hex() == enc.sha256
    assert same(decode(data, enc.sha256), tree)
    assert encode(tree).to_bytes() == data  # the same state, the same bytes


@given(TREES, st.data())
def test_any_changed_or_missing_byte_is_refused(tree: object, data: st.DataObject) -> None:
    good = encode(tree).to_bytes()
    at = data.draw(st.integers(0, len(good) - 1))
    bad = bytearray(good)
    bad[at] ^= 1 << data.draw(st.integers(0, 7))
    with pytest.raises(CheckpointError):
        decode(bytes(bad))
    cut = data.draw(st.integers(0, len(good) - 1))
    with pytest.raises(CheckpointError):
        decode(good[:cut])


def test_another_version_a_foreign_file_or_another_state_is_refused() -> None:
    enc = encode({"a": np.arange(3)})
    data = enc.to_bytes()
    other = data[: len(MAGIC)] + (VERSION + 1).to_bytes(4, "little") + data[len(MAGIC) + 4 :]
    with pytest.raises(CheckpointError, match=f"container version {VERSION + 1}"):
        decode(other)
    with pytest.raises(CheckpointError, match="not an impb state"):
        decode(b"PK\x03\x04" + data[4:])  # a zip (np.savez) is not one
    with pytest.raises(CheckpointError, match="not the state its checkpoint names"):
        decode(data, encode({"a": np.arange(4)}).sha256)
    with pytest.raises(CheckpointError, match="truncated"):
        decode(data[:20])


@pytest.mark.parametrize(
    "value",
    [np.array([object()], dtype=object), {1: 2}, {"__array__": 0}, object(), np.array(["s"])],
)
def test_only_plain_values_are_stored(value: object) -> None:
    with pytest.raises(TypeError):
        encode({"x": value})
