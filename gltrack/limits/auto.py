"""Automatic weights (``weights: auto``).

``weights: auto`` (``mu1 = mu2 = mu``) or
``{mode: auto, ratio: R}`` (``mu1 = R mu2``, ``mu2 = mu``) searches the smallest ``mu`` for
which every limit holds on the sampled setpoints: the tracking error grows with ``mu``
and the input derivatives shrink, so the smallest such ``mu`` is the most accurate
trajectory the limits allow within the family.  The search brackets ``mu`` on a
logarithmic scale (factors of 10) and bisects ``log mu`` until the bracket is within 1 %;
every step is one default GLS solve.

What "cannot be met" means.  As ``mu -> oo`` the input tends to the smoothest rest-to-rest
motion between the end positions whatever the path, so a large enough ``mu`` meets almost
any rate limit -- by not following the path.  gltrack therefore refuses, before searching,
a velocity limit that the reference itself exceeds: where the path moves at constant
speed, the input that holds the tracked output on it moves at ``K xi'`` with ``K`` the
static map from a rest output to its rest input (``K = I`` for the crane: the trolley
moves with the load), and a slower input makes the tracking error grow without bound
along the segment.  Beyond that, the search range is ``weights.range`` (default
``[1e-6, 10]``); a limit still violated at its top cannot be met by weighting alone.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from ..constants import DEFAULT_MU_RANGE, MU_TOL
from ..core.model import rest_state
from ..errors import GltrackError, IllPosedError, LimitUnattainable, SolveError
from ..gls.driver import solve_accepted
from ..gls.problem import Solution, TrackingProblem
from .checks import LimitCheck, LimitSet, limit_checks, limit_ratio, violations

__all__ = ["AutoResult", "auto_weights", "quasi_static_input_rates"]


@dataclass
class AutoResult:
    mu: float
    ratio: float
    problem: TrackingProblem  # at the chosen mu
    solution: Solution
    checks: list[LimitCheck]
    solves: int
    binding: dict | None
    seconds: float
    note: str = ""

    def report(self) -> dict:
        return {"mode": "auto", "mu1": self.ratio * self.mu, "mu2": self.mu, "ratio": self.ratio,
                "solves": self.solves, "binding": self.binding,
                **({"note": self.note} if self.note else {})}


def _with_mu(problem: TrackingProblem, mu: float, ratio: float) -> TrackingProblem:
    return replace(problem, mus=(ratio * mu, mu))


def quasi_static_input_rates(problem: TrackingProblem) -> np.ndarray:
    """``K xi'`` per sample ``(n, q)``: the input velocity that holds the tracked output on
    a constant-speed path (``K``: static map from rest output to rest input)."""
    model, ref = problem.model, problem.reference
    r = model.r
    K = np.column_stack([rest_state(model, np.eye(r)[i])[1] for i in range(r)]) if r else np.zeros((model.q, 0))
    dxi = np.diff(ref.xi, axis=0) / ref.dt  # exact on each segment: the path is linear between samples
    vel = dxi @ K.T
    return np.vstack([vel, vel[-1:]])


def _reference_precheck(problem: TrackingProblem, lset: LimitSet) -> None:
    """Refuse a velocity limit that the path itself exceeds (see the module docstring)."""
    if "velocity" not in lset.rates:
        return
    try:
        vel = quasi_static_input_rates(problem)
    except GltrackError:
        return  # no static map; the solve reports the problem
    t = problem.reference.t
    lims = lset.rates["velocity"]
    if lset.norm:
        series = {"norm": np.linalg.norm(vel, axis=1)}
    else:
        series = {ax: np.abs(vel[:, j]) for j, ax in enumerate(lset.axes)}
    for ax, L in lims.items():
        s = series[ax]
        bad = s > L * (1 + 1e-6)
        if not np.any(bad):
            continue
        k = int(np.argmax(s))
        k0 = int(np.argmax(bad))
        k1 = len(bad) - 1 - int(np.argmax(bad[::-1]))
        where = "the input axes' norm" if ax == "norm" else f"axis {ax}"
        raise LimitUnattainable(
            f"velocity limit {L:g} on {where} cannot be met while following the path: the "
            f"reference itself moves {ax} at {s[k]:.6g} (from t={t[k0]:.6g} s to t={t[k1] + problem.reference.dt:.6g} s); "
            "no weight can fix that (a slower input falls behind the path without bound); slow the "
            "path (reference.speeds) or raise the limit")


def auto_weights(problem: TrackingProblem, lset: LimitSet, *, ratio: float = 1.0, mu_range=DEFAULT_MU_RANGE,
                 method: str | None = None, mu_start: float = 1e-3) -> AutoResult:
    """Smallest ``mu`` (``mus = (ratio mu, mu)``) in ``mu_range`` whose solution meets
    every limit of ``lset`` on the sampled setpoints, to ``MU_TOL`` relative."""
    t0 = time.perf_counter()
    _reference_precheck(problem, lset)
    lo_b, hi_b = float(mu_range[0]), float(mu_range[1])
    cache: dict[float, tuple] = {}
    solves = 0

    def evaluate(mu: float):
        nonlocal solves
        if mu in cache:
            return cache[mu]
        prob = _with_mu(problem, mu, ratio)
        solves += 1
        try:
            sol = solve_accepted(prob, method)
        except (SolveError, IllPosedError) as exc:
            cache[mu] = (None, None, None, str(exc))
            return cache[mu]
        checks = limit_checks(sol.t, sol.du, lset)
        cache[mu] = (prob, sol, checks, None)
        return cache[mu]

    def feasible(entry) -> bool:
        return entry[2] is not None and not violations(entry[2])

    mu0 = min(max(mu_start, lo_b), hi_b)
    e0 = evaluate(mu0)
    if feasible(e0):
        hi, lo = mu0, None
        mu = mu0
        while mu > lo_b:
            mu = max(mu / 10.0, lo_b)
            e = evaluate(mu)
            if feasible(e):
                hi = mu
            else:
                lo = mu
                break
        if lo is None:  # feasible at the bottom of the range
            prob, sol, checks, _ = evaluate(hi)
            return AutoResult(hi, ratio, prob, sol, checks, solves, _binding(checks),
                              time.perf_counter() - t0,
                              note=f"every limit holds at the bottom of the search range (mu = {lo_b:g})")
    else:
        lo, hi = mu0, None
        mu = mu0
        last_ok = (mu0, e0) if e0[2] is not None else None
        while mu < hi_b:
            mu = min(mu * 10.0, hi_b)
            e = evaluate(mu)
            if feasible(e):
                hi = mu
                break
            if e[2] is None:  # the solve is refused from here on up: the usable range ends
                _fail_at_top(last_ok, mu, ratio, e[3])
            last_ok = (mu, e)
            lo = mu
        if hi is None:
            _fail_at_top(last_ok, hi_b, ratio, None)
    while hi / lo > 1.0 + MU_TOL:
        mid = math.sqrt(lo * hi)
        if feasible(evaluate(mid)):
            hi = mid
        else:
            lo = mid
    prob, sol, checks, _ = evaluate(hi)
    bind = _binding(checks)
    lo_checks = cache[lo][2]
    if lo_checks is not None:  # name the limit that breaks just below
        worst = max(violations(lo_checks), key=limit_ratio, default=None)
        if worst is not None:
            c = next((c for c in checks if (c.quantity, c.axis) == (worst.quantity, worst.axis)), None)
            if c is not None:
                bind = _binding([c])
    return AutoResult(hi, ratio, prob, sol, checks, solves, bind, time.perf_counter() - t0)


def _binding(checks: list[LimitCheck]) -> dict | None:
    cands = [c for c in checks if c.limit is not None]
    if not cands:
        return None
    c = max(cands, key=limit_ratio)
    out = {"quantity": c.quantity, "axis": c.axis, "k": c.k, "t": c.t, "limit": c.limit,
           "peak": c.peak}
    if c.lower is not None:
        out["lower"] = c.lower
    return out


def _fail_at_top(last_ok, mu_bad: float, ratio: float, err: str | None) -> None:
    """No mu in the range meets the limits: name the limit still violated at the largest
    mu that could be solved."""
    if last_ok is None:
        raise SolveError(f"weights: auto: no mu tried could be solved accurately (at mu = {mu_bad:g}: {err})")
    mu, (prob, sol, checks, _) = last_ok
    worst = max(violations(checks), key=limit_ratio)
    if err is None:
        where = f"even at the top of the search range (mu2 = {mu:g}, mu1 = {ratio * mu:g})"
        hint = "raise weights.range, slow the path or raise the limit"
    else:
        where = (f"at mu2 = {mu:g}, the largest mu tried before the solve became inaccurate "
                 f"(at {mu_bad:g})")
        hint = "slow the path or raise the limit"
    raise LimitUnattainable(f"the limits cannot be met by weighting alone: {worst.describe()} {where}; {hint}")
