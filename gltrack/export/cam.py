"""``cam.csv``: a PLC cam / setpoint table with time as the master axis.

One row per controller cycle (fixed, equidistant master steps), columns::

    time_<t>, <axis>_pos_<L>, <axis>_vel_<L>_per_<t>, <axis>_acc_<L>_per_<t>2, <next axis> ...

e.g. ``time_ms,xT_pos_mm,xT_vel_mm_per_ms,xT_acc_mm_per_ms2,...``.  The master value of row
``k`` is ``k · cycle`` (from the integer k); the first row is master 0, the last the end of
the path.  Options: ``delimiter`` (``,``/``;``/tab, for importers set to a decimal comma
locale use ``;``), ``header`` (drop the name row for importers that read numbers only) and
``decimals`` (fixed-point text, never exponents, default 9; null: shortest exact form).  The
decimal separator is always ``.``.
"""

from __future__ import annotations

import numpy as np

from ..io.text import fmt
from .units import Units

__all__ = ["cam_csv", "cam_columns"]


def cam_columns(axes: list[str], units: Units) -> list[str]:
    s = units.suffixes()
    names = [f"time{s['t']}"]
    for ax in axes:
        names += [f"{ax}_pos{s['position']}", f"{ax}_vel{s['velocity']}", f"{ax}_acc{s['acceleration']}"]
    return names


def _fixed(decimals: int):
    zero = "0." + "0" * decimals if decimals else "0"

    def f(v: float) -> str:
        s = f"{v:.{decimals}f}"
        if s.startswith("-") and s[1:] == zero:
            return zero
        return s
    return f


def cam_csv(stream, axes: list[str], units: Units, delimiter: str = ",", header: bool = True,
            decimals: int | None = 9) -> str:
    sep = "\t" if delimiter == "tab" else delimiter
    cols = [units.times(stream.k, stream.cycle)]
    for j in range(len(axes)):
        cols += [units.position(stream.position[:, j]), units.velocity(stream.velocity[:, j]),
                 units.acceleration(stream.acceleration[:, j])]
    f = fmt if decimals is None else _fixed(decimals)
    rows = np.column_stack(cols).tolist()
    lines = [sep.join(cam_columns(axes, units))] if header else []
    lines += [sep.join(f(v) for v in row) for row in rows]
    return "\n".join(lines) + "\n"
