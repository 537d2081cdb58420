"""Text formats shared by every writer and reader: exact float text, CSV, JSON and the
column header of ``setpoints.csv`` (unit suffixes)."""

from __future__ import annotations

import json
from typing import Iterable

import numpy as np

__all__ = ["fmt", "csv_text", "json_dumps", "parse_setpoints_header", "LENGTH_UNITS", "TIME_UNITS"]

#: factor to SI of each length and time unit a table may be written in
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3}
TIME_UNITS = {"s": 1.0, "ms": 1e-3}


def fmt(v: float) -> str:
    """Shortest text that reads back as exactly the same float (stable across runs)."""
    r = repr(float(v))
    return "0.0" if r == "-0.0" else r


def csv_text(header: list[str], columns: Iterable[np.ndarray], ints: int = 1) -> str:
    """CSV with a header row; the first ``ints`` columns are written as integers."""
    cols = [np.asarray(c) for c in columns]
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
