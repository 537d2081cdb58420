"""``setpoints.csv``: the setpoint stream, one row per controller cycle.

Layout: a header row, then ``k`` (integer sample index), ``t`` (= k · cycle), and for each
axis ``<axis>, <axis>_vel, <axis>_acc`` (position, velocity, acceleration).  In SI units
(m, s) the header is exactly that, as without an ``export`` block; in other units every
column name carries its unit (``t_ms, xT_mm, xT_vel_mm_per_s, xT_acc_mm_per_s2``) so a file
in mm can never be mistaken for one in m.  Floats are the shortest text that reads back as
the same double.
"""

from __future__ import annotations

import numpy as np

from ..io.text import csv_text
from .units import Units

__all__ = ["setpoints_csv", "column_names", "read_setpoints_csv"]


def column_names(axes: list[str], units: Units) -> list[str]:
    """``k, t, <axis>, <axis>_vel, <axis>_acc, ...`` (SI), with unit suffixes otherwise."""
    if units.is_si:
        header = ["k", "t"]
        for ax in axes:
            header += [ax, f"{ax}_vel", f"{ax}_acc"]
        return header
    s = units.suffixes()
    header = ["k", "t" + s["t"]]
    for ax in axes:
        header += [ax + s["position"], f"{ax}_vel" + s["velocity"], f"{ax}_acc" + s["acceleration"]]
    return header


def setpoints_csv(stream, axes: list[str], units: Units) -> str:
    cols = [stream.k, units.times(stream.k, stream.cycle)]
    for j in range(len(axes)):
        cols += [units.position(stream.position[:, j]), units.velocity(stream.velocity[:, j]),
                 units.acceleration(stream.acceleration[:, j])]
    return csv_text(column_names(axes, units), cols)


def read_setpoints_csv(text: str) -> tuple[list[str], np.ndarray]:
    """Header and the numbers of a setpoints/cam CSV (for tests and tools)."""
    lines = text.strip("\n").split("\n")
    header = lines[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    return header, data
