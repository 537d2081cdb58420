"""Text formats shared by every writer and reader: exact float text, CSV, JSON and the
column header of ``setpoints.csv`` (unit suffixes)."""

from __future__ import annotations

import json
from typing import Iterable

import numpy as np
import orjson

__all__ = ["fmt", "csv_text", "csv_bytes", "csv_chunks", "json_dumps", "json_float_list", "json_float_bytes",
           "parse_setpoints_header", "LENGTH_UNITS", "TIME_UNITS"]

#: factor to SI of each length and time unit a table may be written in
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3}
TIME_UNITS = {"s": 1.0, "ms": 1e-3}


def fmt(v: float) -> str:
    """Shortest text that reads back as exactly the same float (stable across runs)."""
    r = repr(float(v))
    return "0.0" if r == "-0.0" else r


# orjson writes the same shortest round-trip digits as ``repr`` (both pick the closest of the
# shortest strings) in the same notation, except for magnitudes in [1e-9, 1e-4): a one-digit
# exponent (``1e-7`` for ``1e-07``) and the decade [1e-5, 1e-4), which repr writes in
# scientific notation (``2e-05``) and orjson positionally (``0.00002``).  Those values are
# written as ``null`` by orjson (as NaN) and replaced by their ``repr``, in order.
_REPR_ONLY = (1e-9, 1e-4)


def _orjson_repr(a: np.ndarray) -> bytes:
    """Text of a finite float array (C order), each value as ``repr`` writes it."""
    mag = np.abs(a)
    odd = (mag >= _REPR_ONLY[0]) & (mag < _REPR_ONLY[1])
    if not odd.any():
        return orjson.dumps(a, option=orjson.OPT_SERIALIZE_NUMPY)
    b = a.copy()
    b[odd] = np.nan
    pieces = orjson.dumps(b, option=orjson.OPT_SERIALIZE_NUMPY).split(b"null")
    reprs = [repr(v).encode() for v in a[odd].tolist()]
    out = [None] * (2 * len(reprs) + 1)
    out[0::2] = pieces
    out[1::2] = reprs
    return b"".join(out)


def _float_lines(a: np.ndarray, sep: bytes = b",", newline: bytes | None = b"\n"):
    """Rows of ``a`` (finite, -0.0 already cleared) as text: joined by ``newline``, or the
    list of row texts when ``newline`` is None."""
    rows = _orjson_repr(a)[2:-2].split(b"],[")
    if sep != b",":
        rows = [r.replace(b",", sep) for r in rows]
    return rows if newline is None else newline.join(rows)


def json_float_list(a: np.ndarray) -> str:
    """``json.dumps(a.tolist())`` of a finite 1-D float array (same bytes, ``-0.0`` kept),
    without building the list; :class:`ValueError` for a non-finite value, as ``json.dumps``
    with ``allow_nan=False``."""
    return json_float_bytes(a).decode("ascii")


def json_float_bytes(a: np.ndarray) -> bytes:
    """:func:`json_float_list` as the bytes written (a long array's text is not copied to str)."""
    a = np.ascontiguousarray(a, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError("Out of range float values are not JSON compliant")
    return _orjson_repr(a).replace(b",", b", ")


def csv_text(header: list[str], columns: Iterable[np.ndarray], ints: int = 1) -> str:
    """CSV with a header row; the first ``ints`` columns are written as integers, the others
    as :func:`fmt` (the exact shortest text of each float)."""
    return csv_bytes(header, columns, ints).decode("ascii")


def csv_bytes(header: list[str], columns: Iterable[np.ndarray], ints: int = 1) -> bytes:
    """:func:`csv_text` as the bytes written (ASCII), without a text copy of a long table."""
    return b"".join(csv_chunks(header, columns, ints))


#: rows per piece of :func:`csv_chunks` (a few MB of text)
CSV_ROWS = 1 << 16


def csv_chunks(header: list[str], columns: Iterable[np.ndarray], ints: int = 1, rows: int = CSV_ROWS):
    """:func:`csv_bytes` in pieces of ``rows`` rows (the header with the first), whose
    concatenation is the same bytes: a long table is written and hashed without being held."""
    cols = [np.asarray(c) for c in columns]
    floats = cols[ints:]
    n = len(cols[0]) if cols else 0
    if not (n and floats and all(np.all(np.isfinite(c)) for c in floats)):
        yield _csv_text_slow(header, cols, ints).encode("ascii")
        return
    head = ",".join(header).encode("ascii")
    for lo in range(0, n, rows):
        hi = min(n, lo + rows)
        parts = [orjson.dumps(np.ascontiguousarray(c[lo:hi], dtype=np.int64),
                              option=orjson.OPT_SERIALIZE_NUMPY)[1:-1].split(b",") for c in cols[:ints]]
        parts.append(_float_lines(np.column_stack([c[lo:hi].astype(float) for c in floats]) + 0.0, newline=None))
        lines = map(b",".join, zip(*parts)) if ints else parts[0]
        yield b"\n".join([head, *lines, b""] if lo == 0 else [*lines, b""])


def _csv_text_slow(header: list[str], cols: list[np.ndarray], ints: int) -> str:
    """The row-by-row writer (non-finite values: ``nan``, ``inf``)."""
    lines = [",".join(header)]
    as_lists = [c.astype(np.int64).tolist() if i < ints else c.astype(float).tolist()
                for i, c in enumerate(cols)]
    rf = fmt
    for row in zip(*as_lists):
        lines.append(",".join(str(v) if i < ints else rf(v) for i, v in enumerate(row)))
    return "\n".join(lines) + "\n"


def json_dumps(obj) -> str:
    return json.dumps(obj, indent=2, sort_keys=False, allow_nan=False, default=_default) + "\n"


def _default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def parse_setpoints_header(header: list[str]) -> tuple[list[str], np.ndarray]:
    """Axis names and the factors to SI of each column of a ``setpoints.csv`` header.

    SI files read ``k,t,<u>,<u>_vel,<u>_acc,...``; an export in other units names every unit
    (``k,t_ms,<u>_mm,<u>_vel_mm_per_ms,<u>_acc_mm_per_ms2,...``).  A header of neither form
    is a :class:`ValueError` saying what was expected."""
    bad = ValueError(f"header must be k,t then <u>,<u>_vel,<u>_acc per axis "
                     f"(or with unit suffixes), got {','.join(header)[:80]}")
    if len(header) < 5 or (len(header) - 2) % 3 != 0 or header[0] != "k":
        raise bad
    if header[1] == "t":
        T = None
        tf = 1.0
    elif header[1].startswith("t_") and header[1][2:] in TIME_UNITS:
        T = header[1][2:]
        tf = TIME_UNITS[T]
    else:
        raise bad
    axes, scale = [], [1.0, tf]
    for i in range(2, len(header), 3):
        pos, vel, acc = header[i:i + 3]
        if T is None:
            ax = pos
            if (vel, acc) != (ax + "_vel", ax + "_acc"):
                raise ValueError(f"expected {ax},{ax}_vel,{ax}_acc in the header")
            lf = 1.0
        else:
            ax = vel.split("_vel_")[0]
            unit = pos[len(ax) + 1:]
            if not pos.startswith(ax + "_") or unit not in LENGTH_UNITS or \
                    (vel, acc) != (f"{ax}_vel_{unit}_per_{T}", f"{ax}_acc_{unit}_per_{T}2"):
                raise bad
            lf = LENGTH_UNITS[unit]
        axes.append(ax)
        scale += [lf, lf / tf, lf / tf**2]
    return axes, np.array(scale)
