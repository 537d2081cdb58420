"""Machine limits: what the spec asks for, and how a trajectory is checked against it.

Limits (``limits:`` in the spec) bound the written input derivatives ``|u^(k)| <= L``
(velocity k = 1, acceleration k = 2, jerk k = 3; the written values are ``D_k u``, the
local-polynomial derivatives of the written positions) and, optionally, the input positions
``lo <= u <= hi`` (the rails).  Per axis, unless ``norm: true``: then the rate limits bound
the Euclidean norm over the input axes, sample by sample (positions stay per axis).
A limit holds when ``peak <= limit`` up to a relative
:data:`~gltrack.constants.LIMIT_REL_TOL` (the written file's float format).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..constants import LIMIT_REL_TOL, QUANTITIES

if TYPE_CHECKING:
    from ..spec.schema import LimitsSpec

__all__ = ["LimitCheck", "LimitSet", "limit_set", "limit_checks", "violations", "limit_ratio"]


@dataclass
class LimitCheck:
    quantity: str
    axis: str
    limit: float | None
    peak: float
    k: int
    t: float
    ok: bool
    lower: float | None = None  # position bounds: limit is the upper bound, lower the lower one

    def as_dict(self) -> dict:
        d = {"quantity": self.quantity, "axis": self.axis, "limit": self.limit,
             "peak": self.peak, "k": self.k, "t": self.t, "ok": self.ok}
        if self.lower is not None:
            d["lower"] = self.lower
        return d

    def describe(self) -> str:
        """One line: which limit, the peak and where."""
        where = f"at k={self.k} (t={self.t:.6g} s)"
        if self.lower is not None:
            return (f"{self.axis} position {self.peak:.6g} outside [{self.lower:.6g}, {self.limit:.6g}] "
                    f"{where}")
        name = "norm over the input axes" if self.axis == "norm" else self.axis
        if self.limit is None:
            return f"{name} {self.quantity} peak {self.peak:.6g} (no limit) {where}"
        rel = ">" if self.peak > self.limit else "<="
        return f"{name} {self.quantity} peak {self.peak:.6g} {rel} {self.limit:.6g} {where}"


@dataclass(frozen=True)
class LimitSet:
    """The spec's limits in one normal form.

    ``rates[quantity]`` maps an axis name (or ``"norm"`` when ``norm``) to its limit, for
    the quantities that have one; ``position`` maps an axis to ``(lo, hi)``.
    """

    axes: tuple[str, ...]
    rates: dict[str, dict[str, float]] = field(default_factory=dict)
    position: dict[str, tuple[float, float]] = field(default_factory=dict)
    norm: bool = False
    enforce: str = "check"

    @property
    def empty(self) -> bool:
        return not any(self.rates.values()) and not self.position

    @property
    def mode(self) -> str:
        return "norm" if self.norm else "per-axis"



def limit_set(spec_limits: LimitsSpec | None, axes: tuple[str, ...]) -> LimitSet:
    """Normalise ``spec.limits`` (a :class:`~gltrack.spec.schema.LimitsSpec` or None)."""
    if spec_limits is None:
        return LimitSet(tuple(axes))
    norm = bool(spec_limits.norm)
    rates: dict[str, dict[str, float]] = {}
    for q in QUANTITIES:
        val = getattr(spec_limits, q)
        if val is None:
            continue
        if norm:
            rates[q] = {"norm": float(val)}
        elif isinstance(val, dict):
            rates[q] = {ax: float(val[ax]) for ax in axes if ax in val}
        else:
            rates[q] = {ax: float(val) for ax in axes}
    pos = spec_limits.position or {}
    position = {ax: (float(pos[ax][0]), float(pos[ax][1])) for ax in axes if ax in pos}
    return LimitSet(tuple(axes), rates, position, norm, spec_limits.enforce or "check")


def limit_checks(t: np.ndarray, du: list[np.ndarray], lset: LimitSet,
                 quantities: tuple[str, ...] = tuple(QUANTITIES)) -> list[LimitCheck]:
    """Every limit of ``lset`` on the written derivatives ``du[k]`` (``(n, q)`` each).

    Per-axis peaks of each of ``quantities`` are always reported (``limit`` None where none
    is set); with ``norm`` the norm checks come first; position bounds last, as
    ``quantity = "position"`` with ``lower``.
    """
    axes = lset.axes
    out: list[LimitCheck] = []
    if lset.norm:
        for q, lim in lset.rates.items():
            if q not in quantities:
                continue
            vals = np.linalg.norm(du[QUANTITIES[q]], axis=1)
            k = int(np.argmax(vals))
            L = lim["norm"]
            out.append(LimitCheck(q, "norm", L, float(vals[k]), k, float(t[k]),
                                  bool(vals[k] <= L * (1 + LIMIT_REL_TOL))))
    for q in quantities:
        lims = {} if lset.norm else lset.rates.get(q, {})
        arr = du[QUANTITIES[q]]
        for j, ax in enumerate(axes):
            col = np.abs(arr[:, j])
            k = int(np.argmax(col))
            peak = float(col[k])
            lim = lims.get(ax)
            ok = lim is None or peak <= lim * (1 + LIMIT_REL_TOL)
            out.append(LimitCheck(q, ax, lim, peak, k, float(t[k]), bool(ok)))
    u = du[0]
    for j, ax in enumerate(axes):
        if ax not in lset.position:
            continue
        lo, hi = lset.position[ax]
        col = u[:, j]
        kh, kl = int(np.argmax(col)), int(np.argmin(col))
        over, under = col[kh] - hi, lo - col[kl]
        k = kh if over >= under else kl
        tol = LIMIT_REL_TOL * max(abs(lo), abs(hi), 1e-12)
        ok = bool(over <= tol and under <= tol)
        out.append(LimitCheck("position", ax, hi, float(col[k]), k, float(t[k]), ok, lower=lo))
    return out


def violations(checks: list[LimitCheck]) -> list[LimitCheck]:
    return [c for c in checks if not c.ok]


def limit_ratio(c: LimitCheck) -> float:
    """How far ``c`` is from its limit: 1 on the limit, > 1 violated."""
    if c.limit is None:
        return 0.0
    if c.quantity == "position":
        lo, hi = c.lower, c.limit
        half = 0.5 * (hi - lo)
        mid = 0.5 * (hi + lo)
        return abs(c.peak - mid) / half if half > 0 else math.inf
    return c.peak / c.limit if c.limit > 0 else math.inf
