"""Hostile episode batches built byte by byte: a ``savez_compressed`` decompression bomb, and a
plain (stored) batch whose ``.npy`` headers declare other shapes than the bytes hold.

The bomb's policies member declares ``rows x width`` float64 (10,000,000 x 13: 1.04 GB) and
really holds them, deflated to about 1 MB: one block of zeros compressed once and repeated (a
full flush resets deflate's state, so each repetition is the same bytes), so building it costs
a few milliseconds, not the compression of a gigabyte.
"""

from __future__ import annotations

import io
import struct
import zlib

import numpy as np

from worker.protocol import EpisodeBatch

BLOCK = 8_320_000  # bytes of zeros per repeated deflate block; 125 of them are 10M x 13 x 8


def npy_header(dtype: str, shape: tuple[int, ...]) -> bytes:
    """A version 1.0 ``.npy`` header for ``shape`` of ``dtype``, as numpy writes it."""
    buf = io.BytesIO()
    d = np.lib.format.dtype_to_descr(np.dtype(dtype))
    np.lib.format.write_array_header_1_0(buf, {"descr": d, "fortran_order": False, "shape": shape})
    return buf.getvalue()


def _zip(members: list[tuple[str, int, int, int, bytes]]) -> bytes:
    """A zip of ``(name, method, crc, uncompressed size, payload)`` members (8: deflated)."""
    out = io.BytesIO()
    central = io.BytesIO()
    for name, method, crc, size, payload in members:
        offset = out.tell()
        raw = name.encode()
        out.write(
            struct.pack(
                "<IHHHHHIIIHH",
                0x04034B50,
                20,
                0,
                method,
                0,
                0x21,
                crc,
                len(payload),
                size,
                len(raw),
                0,
            )
        )
        out.write(raw)
        out.write(payload)
        central.write(
            struct.pack(
                "<IHHHHHHIIIHHHHHII",
                0x02014B50,
                20,
                20,
                0,
                method,
                0,
                0x21,
                crc,
                len(payload),
                size,
                len(raw),
                0,
                0,
                0,
                0,
                0,
                offset,
            )
        )
        central.write(raw)
    start = out.tell()
    out.write(central.getvalue())
    n = len(members)
    out.write(struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, n, n, len(central.getvalue()), start, 0))
    return out.getvalue()


def _arrays(batch: EpisodeBatch) -> dict[str, np.ndarray]:
    return {f: getattr(batch, f) for f in EpisodeBatch.FIELDS}


def _npy(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, a, allow_pickle=False)
    return buf.getvalue()


def bomb(batch: EpisodeBatch, rows: int = 10_000_000, width: int = 13) -> bytes:
    """``batch``'s members deflated (as ``np.savez_compressed`` writes them), its policies
    replaced by ``rows x width`` zeros: a body of about 1 MB declaring 1 GB."""
    members = []
    for f, a in _arrays(batch).items():
        if f == "policies":
            head = npy_header("float64", (rows, width))
            total = rows * width * 8
            assert total % BLOCK == 0, "rows x width x 8 must be a multiple of BLOCK"
            c = zlib.compressobj(9, zlib.DEFLATED, -15)
            first = c.compress(head) + c.flush(zlib.Z_FULL_FLUSH)
            zeros = bytes(BLOCK)
            block = c.compress(zeros) + c.flush(zlib.Z_FULL_FLUSH)
            payload = first + block * (total // BLOCK) + c.flush()
            crc = zlib.crc32(head)
            for _ in range(total // BLOCK):
                crc = zlib.crc32(zeros, crc)
            members.append((f"{f}.npy", 8, crc, len(head) + total, payload))
        else:
            data = _npy(a)
            c = zlib.compressobj(9, zlib.DEFLATED, -15)
            payload = c.compress(data) + c.flush()
            members.append((f"{f}.npy", 8, zlib.crc32(data), len(data), payload))
    return _zip(members)


def stored(batch: EpisodeBatch, **declared: tuple[str, tuple[int, ...]]) -> bytes:
    """``batch`` as a plain ``np.savez`` (stored members), the members named in ``declared``
    given a header of that ``(dtype, shape)`` in front of their own data."""
    members = []
    for f, a in _arrays(batch).items():
        if f in declared:
            dtype, shape = declared[f]
            data = npy_header(dtype, shape) + np.ascontiguousarray(a).tobytes()
        else:
            data = _npy(a)
        members.append((f"{f}.npy", 0, zlib.crc32(data), len(data), data))
    return _zip(members)
