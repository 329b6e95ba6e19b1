"""The binary container of a learner's state (``Learner.state()``): versioned, digest-verified,
no pickle, readable by any language.

Why not JSON: a state is megabytes of arrays (under 1 KB an iteration); their raw bytes are written
and read at memory speed, and sizes and dtypes stay exact. Why not ``np.savez``: its ``.npy``
members allow pickled objects and its zip layout has no digest over the whole.

Layout, all integers little-endian::

    MAGIC (8 bytes "IMPBSTA\\n") | version (u32) | header length H (u64) | header (H bytes, JSON)
    | data (the arrays' raw bytes, each at an 8-aligned offset) | SHA-256 of everything before (32)

The header is canonical JSON ``{"arrays": [{"dtype", "shape", "offset", "nbytes"}, ...],
"data_bytes": int, "tree": ...}``. ``tree`` is the state with each array replaced by
``{"__array__": k}`` (its entry in ``arrays``; ``offset`` counts from the data's start) and each
non-finite float by ``{"__float__": "nan" | "inf" | "-inf"}``; its other values are JSON's
(dicts with string keys, lists, strings, integers of any size, finite floats written so that
they read back to the same bits, booleans, null). Dtypes are numpy's little-endian codes of
booleans, integers and floats only (``<f8``, ``<i4``, ``|b1`` ...).

``decode`` refuses, with ``CheckpointError`` saying why, a container of another version, a
truncated one, one whose digest does not verify, or whose header does not describe its data.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, BinaryIO

import numpy as np

from worker.checkpoint import CheckpointError

MAGIC = b"IMPBSTA\n"
VERSION = 1
_FIXED = len(MAGIC) + 4 + 8
DIGEST_BYTES = 32
ALIGN = 8
KINDS = frozenset("biuf")  # booleans, signed and unsigned integers, floats
MAX_HEADER_BYTES = 64 << 20


@dataclass(frozen=True)
class Encoded:
    """A state ready to write: its header and arrays, with the container's size and digest
    known before a byte is written (``write`` streams it, ``to_bytes`` joins it)."""

    head: bytes  # magic, version, header length, header
    arrays: tuple[np.ndarray, ...]  # little-endian, C-contiguous
    offsets: tuple[int, ...]
    data_bytes: int
    sha256: str

    @property
    def size(self) -> int:
        return len(self.head) + self.data_bytes + DIGEST_BYTES

    def chunks(self) -> Iterator[bytes | memoryview]:
        yield self.head
        at = 0
        for a, offset in zip(self.arrays, self.offsets, strict=True):
            if offset > at:
                yield bytes(offset - at)
            yield _raw(a)
            at = offset + a.nbytes
        if self.data_bytes > at:
            yield bytes(self.data_bytes - at)
        yield bytes.fromhex(self.sha256)

    def write(self, fh: BinaryIO) -> None:
        for chunk in self.chunks():
            fh.write(chunk)

    def to_bytes(self) -> bytes:
        return b"".join(self.chunks())


def encode(state: Any) -> Encoded:
    """The container of ``state`` (see the module docstring for what it may hold)."""
    arrays: list[np.ndarray] = []
    tree = _flatten(state, arrays)
    entries, offsets = [], []
    at = 0
    for a in arrays:
        offsets.append(at)
        entries.append(
            {"dtype": a.dtype.str, "shape": list(a.shape), "offset": at, "nbytes": a.nbytes}
        )
        at = _aligned(at + a.nbytes)
    header = _canonical({"arrays": entries, "data_bytes": at, "tree": tree})
    head = MAGIC + VERSION.to_bytes(4, "little") + len(header).to_bytes(8, "little") + header
    h = hashlib.sha256(head)
    pos = 0
    for a, offset in zip(arrays, offsets, strict=True):
        if offset > pos:
            h.update(bytes(offset - pos))
        h.update(_raw(a))
        pos = offset + a.nbytes
    if at > pos:
        h.update(bytes(at - pos))
    return Encoded(head, tuple(arrays), tuple(offsets), at, h.hexdigest())


def digest_of(data: bytes | memoryview) -> str:
    """The container's own digest (its last 32 bytes), unverified; '' if too short."""
    return bytes(data[-DIGEST_BYTES:]).hex() if len(data) >= _FIXED + DIGEST_BYTES else ""


def decode(data: bytes | memoryview, expect_sha256: str | None = None) -> Any:
    """The state in ``data``, verified (and, with ``expect_sha256``, that it is that one); its
    arrays are read-only views of ``data`` (no second copy of megabytes)."""
    view = memoryview(data)
    if len(view) < _FIXED + DIGEST_BYTES:
        raise CheckpointError(f"state: {len(view)} bytes, shorter than any state (truncated)")
    if bytes(view[: len(MAGIC)]) != MAGIC:
        raise CheckpointError("state: not an impb state container")
    version = int.from_bytes(view[len(MAGIC) : len(MAGIC) + 4], "little")
    if version != VERSION:
        raise CheckpointError(f"state: container version {version}, this worker reads {VERSION}")
    n_header = int.from_bytes(view[len(MAGIC) + 4 : _FIXED], "little")
    if n_header > min(MAX_HEADER_BYTES, len(view) - _FIXED - DIGEST_BYTES):
        raise CheckpointError("state: its header runs past its end (truncated)")
    body, stored = view[:-DIGEST_BYTES], bytes(view[-DIGEST_BYTES:]).hex()
    if expect_sha256 is not None and stored != expect_sha256:
        raise CheckpointError("state: not the state its checkpoint names (another digest)")
    if hashlib.sha256(body).hexdigest() != stored:
        raise CheckpointError("state: digest does not verify (truncated, corrupted or altered)")
    try:
        header = json.loads(bytes(view[_FIXED : _FIXED + n_header]))
        data_view = view[_FIXED + n_header : -DIGEST_BYTES]
        if header["data_bytes"] != len(data_view):
            raise ValueError(f"{len(data_view)} data bytes, the header says {header['data_bytes']}")
        arrays = [_array(e, data_view) for e in header["arrays"]]
        return _unflatten(header["tree"], arrays)
    except CheckpointError:
        raise
    except (ValueError, KeyError, TypeError, IndexError) as exc:
        raise CheckpointError(f"state: header does not describe its data ({exc})") from None


# -- the tree -----------------------------------------------------------------------------------


def _flatten(value: Any, arrays: list[np.ndarray]) -> Any:
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in KINDS:
            raise TypeError(f"state: an array of dtype {value.dtype} (plain numbers only)")
        arrays.append(np.asarray(value, dtype=value.dtype.newbyteorder("<"), order="C"))
        return {"__array__": len(arrays) - 1}
    if isinstance(value, dict):
        if not all(isinstance(k, str) for k in value):
            raise TypeError("state: dict keys must be strings")
        if "__array__" in value or "__float__" in value:
            raise TypeError("state: __array__ and __float__ are the container's own keys")
        return {k: _flatten(v, arrays) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_flatten(v, arrays) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        f = float(value)
        if math.isfinite(f):
            return f
        return {"__float__": "nan" if math.isnan(f) else ("inf" if f > 0 else "-inf")}
    raise TypeError(f"state: a {type(value).__name__} (plain arrays and numbers only)")


def _unflatten(value: Any, arrays: list[np.ndarray]) -> Any:
    if isinstance(value, dict):
        if set(value) == {"__array__"}:
            return arrays[value["__array__"]]
        if set(value) == {"__float__"}:
            return float(value["__float__"])
        return {k: _unflatten(v, arrays) for k, v in value.items()}
    if isinstance(value, list):
        return [_unflatten(v, arrays) for v in value]
    return value


def _array(entry: dict[str, Any], data: memoryview) -> np.ndarray:
    dtype = np.dtype(entry["dtype"])
    if dtype.kind not in KINDS or dtype.byteorder == ">" or dtype.str != entry["dtype"]:
        raise ValueError(f"dtype {entry['dtype']!r}")
    shape = tuple(int(n) for n in entry["shape"])
    offset, nbytes = int(entry["offset"]), int(entry["nbytes"])
    if min(shape, default=0) < 0 or math.prod(shape) * dtype.itemsize != nbytes:
        raise ValueError(f"shape {list(shape)} of {nbytes} bytes")
    if offset < 0 or offset % ALIGN or offset + nbytes > len(data):
        raise ValueError(f"an array at {offset} of {nbytes} bytes")
    out = np.frombuffer(data, dtype=dtype, count=math.prod(shape), offset=offset).reshape(shape)
    if dtype.byteorder == "<" and not np.little_endian:  # pragma: no cover - a big-endian host
        return out.astype(dtype.newbyteorder("="))
    return out  # a read-only view of ``data``: a restore copies what it keeps


def _raw(a: np.ndarray) -> memoryview:
    """An array's bytes without a copy (a flat byte view: an empty array has none)."""
    return a.reshape(-1).view(np.uint8).data


def _aligned(n: int) -> int:
    return -(-n // ALIGN) * ALIGN


def _canonical(data: Any) -> bytes:
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()
