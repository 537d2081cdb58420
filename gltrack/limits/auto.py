"""Automatic weights (``weights: auto``): the smallest time constant meeting every limit.

The family.  The cost weighs ``mu1**2/2 int |u'|^2`` and ``mu2**2/2 int |u''|^2`` against
``1/2 int |C x - xi|^2``, so where ``u`` and ``xi`` share units (positions) ``mu1`` is in s
and ``mu2`` in s**2.  ``weights: auto`` searches one time constant ``tau`` (s) with
``mu1 = ratio * tau`` and ``mu2 = tau**2`` (``ratio`` dimensionless, default 1: the
velocity and the acceleration terms share the time constant; ``ratio = 2`` doubles the
velocity term's, ``mu1 = 2 tau`` s).  One family then suits a 1 ms stage and a 30 s boom:
the default range is ``tau`` in [1e-4, 30] s.

The search.  The tracking error grows with ``tau`` and the input derivatives shrink, but
their peaks are not monotonic in ``tau`` (a 25 m trolley: peak acceleration 0.63 m/s^2 at
tau = 0.38 s, 0.69 at 0.46, 0.55 at 0.68), so no bracketing from a guess is safe.  The
search scans a logarithmic grid from the bottom of the range (ratio
:data:`~gltrack.constants.TAU_GRID_RATIO`, coarser where every limit is exceeded a
thousandfold), looks into every valley of the worst limit ratio that comes close to 1
(golden section: a feasible island narrower than the grid), stops at the first feasible
point and bisects ``log tau`` between it and the last infeasible point below, to
:data:`~gltrack.constants.TAU_TOL`.  A solve that is refused (``accept``) is skipped: it
is no evidence about the limits, and the chosen ``tau`` is always one whose solve was
accepted.

What "cannot be met" means.  As ``tau -> oo`` the input tends to the smoothest rest-to-rest
motion between the end positions whatever the path, so a large enough ``tau`` meets almost
any rate limit -- by not following the path.  Hence:

- before searching, :func:`ramp_inputs`: on each constant-speed segment the input that
  holds the tracked output on the path is the ramp ``u0 + u1 t`` (``A x1 + B u1 = 0``,
  ``C x1 = v``; ``A x0 + B u0 = x1``, ``C x0 = xi0``).  A ``u1`` above the velocity limit, or
  a ``u0`` outside the position bounds along the whole segment (a velocity-command input,
  whose value is the commanded speed), means the error grows without bound along the
  segment whatever the weights: refused with the speed that would do;
- after searching, the tracking tolerance (``weights.tolerance``, default 20 % of the largest
  waypoint extent): a smallest ``tau`` whose maximum tracking error exceeds it does not
  follow the path, and is refused with the limit that would let a smaller ``tau`` do.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from ..constants import (
    AUTO_MAX_REFINEMENT,
    DEFAULT_TAU_RANGE,
    DEFAULT_TRACKING_TOLERANCE,
    QUANTITIES,
    TAU_COARSE_ABOVE,
    TAU_COARSE_RATIO,
    TAU_GRID_RATIO,
    TAU_TOL,
    TAU_VALLEY_BELOW,
)
from ..core.model import grid_refinement
from ..errors import IllPosedError, LimitUnattainable, SolveError
from ..gls.driver import accept_discretisation, solve_accepted
from ..gls.problem import Solution, TrackingProblem
from .checks import LimitCheck, LimitSet, limit_checks, limit_ratio, violations

__all__ = ["AutoResult", "Segment", "auto_weights", "auto_mus", "ramp_inputs", "tracking_error",
           "default_tolerance"]

_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def auto_mus(tau: float, ratio: float = 1.0) -> tuple[float, float]:
    """The weights of the ``auto`` family: ``(mu1, mu2) = (ratio tau, tau**2)``."""
    return (ratio * tau, tau * tau)


@dataclass
class AutoResult:
    tau: float
    ratio: float
    problem: TrackingProblem  # at the chosen tau
    solution: Solution
    checks: list[LimitCheck]
    solves: int
    refused: int  # solves refused by accept(): skipped
    binding: dict | None
    max_error: float
    tolerance: float
    tau_range: tuple[float, float]
    seconds: float  # not in the report: reports are byte-identical across runs
    note: str = ""

    def report(self) -> dict:
        mu1, mu2 = auto_mus(self.tau, self.ratio)
        return {"mode": "auto", "tau": self.tau, "ratio": self.ratio, "mu1": mu1, "mu2": mu2,
                "range": list(self.tau_range), "tolerance": self.tolerance, "max_error": self.max_error,
                "solves": self.solves, "refused": self.refused, "binding": self.binding,
                **({"note": self.note} if self.note else {})}


# -- the reference's own demand: steady ramp inputs --------------------------------------

@dataclass(frozen=True)
class Segment:
    """A constant-speed stretch of the reference and the input that holds the output on it."""

    t0: float
    t1: float
    xi0: np.ndarray  # (r,) output at t0
    v: np.ndarray  # (r,) output velocity
    u0: np.ndarray  # (q,) steady input at t0
    u1: np.ndarray  # (q,) its rate
    u_rest0: np.ndarray  # (q,) the part of u0 due to the position xi0 (the rest input there)
    u_rest1: np.ndarray  # (q,) the same at the segment's end
    u_speed: np.ndarray  # (q,) the part of u0 due to the speed v (scales with it)

    @property
    def speed(self) -> float:
        return float(np.linalg.norm(self.v))


def _segments(problem: TrackingProblem) -> list[tuple[float, float, np.ndarray, np.ndarray]]:
    """``(t0, t1, xi(t0), v)`` of each moving segment of the reference."""
    ref = problem.reference
    if ref.kink_times is not None and ref.kink_jumps is not None and len(ref.kink_times) >= 2:
        tw = np.asarray(ref.kink_times, dtype=float)
        vel = np.cumsum(ref.kink_jumps, axis=0)[:-1]  # velocity after each kink
        out, pos = [], ref.xi[0].astype(float).copy()
        for j in range(len(tw) - 1):
            if tw[j + 1] > tw[j] and np.any(vel[j] != 0):
                out.append((float(tw[j]), float(tw[j + 1]), pos.copy(), vel[j].copy()))
            pos = pos + vel[j] * (tw[j + 1] - tw[j])
        return out
    dxi = np.diff(ref.xi, axis=0) / ref.dt  # no kink data: one segment per sample interval
    return [(float(ref.t[k]), float(ref.t[k + 1]), ref.xi[k].copy(), dxi[k].copy())
            for k in range(len(dxi)) if np.any(dxi[k] != 0)]


def _steady(K: np.ndarray, top: np.ndarray, y: np.ndarray, p: int) -> tuple[np.ndarray, np.ndarray] | None:
    """``[x; u]`` with ``A x + B u = top``, ``C x = y`` (minimum norm), or None if none exists."""
    rhs = np.concatenate([top, y])
    sol, *_ = np.linalg.lstsq(K, rhs, rcond=None)
    if np.abs(K @ sol - rhs).max() > 1e-9 * max(1.0, float(np.abs(rhs).max())):
        return None
    return sol[:p], sol[p:]


def ramp_inputs(problem: TrackingProblem) -> list[Segment]:
    """The steady ramp input ``u(t) = u0 + u1 (t - t0)`` that holds the tracked output on each
    constant-speed segment (``x = x0 + x1 (t - t0)``): ``A x1 + B u1 = 0``, ``C x1 = v``;
    ``A x0 + B u0 = x1``, ``C x0 = xi0`` (least squares, minimum norm).  Segments with no
    steady ramp are left out (the solve deals with them)."""
    model = problem.model
    p, q, r = model.p, model.q, model.r
    K = np.block([[model.A, model.B], [model.C, np.zeros((r, q))]])
    zp, zr = np.zeros(p), np.zeros(r)
    out = []
    for t0, t1, xi0, v in _segments(problem):
        ramp = _steady(K, zp, v, p)
        rest0 = _steady(K, zp, xi0, p)
        rest1 = _steady(K, zp, xi0 + v * (t1 - t0), p)
        if ramp is None or rest0 is None or rest1 is None:
            continue
        x1, u1 = ramp
        spd = _steady(K, x1, zr, p)
        if spd is None:
            continue
        u_speed = spd[1]
        out.append(Segment(t0, t1, xi0, v, rest0[1] + u_speed, u1, rest0[1], rest1[1], u_speed))
    return out


def _reference_precheck(problem: TrackingProblem, lset: LimitSet) -> None:
    """Refuse limits that the steady ramp input of some segment breaks (module docstring)."""
    if "velocity" not in lset.rates and not lset.position:
        return
    segs = ramp_inputs(problem)
    axes = lset.axes
    for ax, L in lset.rates.get("velocity", {}).items():
        for s in segs:
            rate = float(np.linalg.norm(s.u1)) if ax == "norm" else abs(float(s.u1[axes.index(ax)]))
            if rate <= L * (1 + 1e-6):
                continue
            where = "the input axes' norm" if ax == "norm" else f"axis {ax}"
            raise LimitUnattainable(
                f"velocity limit {L:g} on {where} cannot be met while following the path: on the segment "
                f"from t={s.t0:.6g} s to t={s.t1:.6g} s (path speed {s.speed:.6g}) the input that holds the "
                f"output on the path moves at {rate:.6g}, and a slower input falls behind without bound "
                f"whatever the weights; slow that segment to {s.speed * L / rate:.6g} (reference.speeds) "
                f"or raise the limit to {rate:.6g}")
    for ax, (lo, hi) in lset.position.items():
        j = axes.index(ax)
        for s in segs:
            a0, a1, b = float(s.u_rest0[j]), float(s.u_rest1[j]), float(s.u_speed[j])
            ends = (a0 + b, a1 + b)
            if not (min(ends) > hi * (1 + 1e-9) + 1e-12 or max(ends) < lo - abs(lo) * 1e-9 - 1e-12):
                continue  # inside somewhere on the segment: at most a transient excursion
            base = (f"{ax} position bounds [{lo:g}, {hi:g}] cannot be met while following the path: on the "
                    f"segment from t={s.t0:.6g} s to t={s.t1:.6g} s (path speed {s.speed:.6g}) the input that "
                    f"holds the output on the path is {ends[0]:.6g} to {ends[1]:.6g}, outside the bounds "
                    "throughout (for a velocity-command input its value is the commanded speed), so the "
                    "error grows without bound whatever the weights; ")
            if not all(lo <= a <= hi for a in (a0, a1)):
                raise LimitUnattainable(base + f"even at rest there the input is {a0:.6g} to {a1:.6g}: widen "
                                        "the bounds or move the waypoints")
            room = (hi - max(a0, a1)) / b if b > 0 else (lo - min(a0, a1)) / b
            raise LimitUnattainable(base + f"slow that segment to {s.speed * room:.6g} (reference.speeds) or "
                                    f"widen the bounds to include {ends[0]:.6g} and {ends[1]:.6g}")


# -- the search --------------------------------------------------------------------------

def tracking_error(problem: TrackingProblem, sol: Solution) -> np.ndarray:
    """``|C x - xi|`` per sample ``(n,)`` (Euclidean over the tracked outputs)."""
    return np.linalg.norm(sol.x @ problem.model.C.T - problem.reference.xi, axis=1)


def default_tolerance(problem: TrackingProblem) -> float:
    """:data:`~gltrack.constants.DEFAULT_TRACKING_TOLERANCE` of the largest waypoint extent
    (the largest range of one tracked output over the path)."""
    return DEFAULT_TRACKING_TOLERANCE * float(np.ptp(problem.reference.xi, axis=0).max())


@dataclass
class _Eval:
    tau: float
    sol: Solution | None = None
    checks: list[LimitCheck] | None = None
    error: str = ""
    exc: Exception | None = None  # why the solve was refused
    worst: float = math.inf  # the largest limit ratio (1 on a limit)
    max_error: float = math.inf

    @property
    def accepted(self) -> bool:
        return self.checks is not None

    @property
    def feasible(self) -> bool:
        return self.checks is not None and not violations(self.checks)


def auto_weights(problem: TrackingProblem, lset: LimitSet, *, ratio: float = 1.0,
                 tau_range: tuple[float, float] = DEFAULT_TAU_RANGE, tolerance: float | None = None,
                 method: str | None = None, error_estimate: bool = True) -> AutoResult:
    """Smallest ``tau`` in ``tau_range`` whose solution (``mus = (ratio tau, tau**2)``) meets
    every limit of ``lset`` on the sampled setpoints, to :data:`~gltrack.constants.TAU_TOL`
    relative; refuses (:class:`LimitUnattainable`) when none does or when it no longer follows
    the path within ``tolerance`` (output units; default :func:`default_tolerance`).

    A solve counts only if the compile would write it: ``accept`` passes and, with
    ``error_estimate``, a ``tau`` that meets the limits also passes ``accept_discretisation``
    (far below ``dt`` the discrete optimum is a grid artefact); a refused one is skipped."""
    t_start = time.perf_counter()
    _reference_precheck(problem, lset)
    lo_b, hi_b = float(tau_range[0]), float(tau_range[1])
    tol = default_tolerance(problem) if tolerance is None else float(tolerance)
    cache: dict[float, _Eval] = {}

    def evaluate(tau: float) -> _Eval:
        if tau in cache:
            return cache[tau]
        e = _Eval(tau)
        cache[tau] = e
        prob = replace(problem, mus=auto_mus(tau, ratio))
        model = prob.model
        k = grid_refinement(model.A, model.B, model.C, prob.mus, prob.reference.dt)
        if k > AUTO_MAX_REFINEMENT:  # tau far below dt: the search does not pay for a finer grid
            e.error = (f"tau = {tau:.3g} s is too small for the grid (its optimal motion needs a grid "
                       f"{k} times finer than dt = {prob.reference.dt:g} s)")
            return e
        try:
            with np.errstate(all="ignore"):  # far below dt the solve can blow up: infeasible, not an error
                sol = solve_accepted(prob, method)
        except (SolveError, IllPosedError) as exc:  # a pivot failure far below dt is a refusal too
            e.error, e.exc = str(exc), exc
            return e
        with np.errstate(all="ignore"):
            e.sol, e.checks = sol, limit_checks(sol.t, sol.du, lset)
            ratios = [limit_ratio(c) for c in e.checks if c.limit is not None]
            e.worst = max(ratios, default=0.0)
            e.max_error = float(tracking_error(prob, sol).max())
        if not math.isfinite(e.worst):
            e.worst = math.inf
        if not math.isfinite(e.max_error):
            e.max_error = math.inf
        if error_estimate and e.feasible:
            try:
                prob2, sol2 = accept_discretisation(prob, sol, method)
            except (SolveError, IllPosedError) as exc:
                e.checks, e.error, e.exc = None, str(exc), exc
            else:
                if prob2.support != prob.support:  # a longer stencil was needed: its setpoints decide
                    e.sol, e.checks = sol2, limit_checks(sol2.t, sol2.du, lset)
                    e.worst = max([limit_ratio(c) for c in e.checks if c.limit is not None], default=0.0)
        return e

    found = _scan(evaluate, lo_b, hi_b)
    if found is None:
        _fail(cache, lo_b, hi_b, ratio)
    # bisect log tau between the last infeasible accepted point below and the first feasible one
    below = [e.tau for e in cache.values() if e.accepted and not e.feasible and e.tau < found]
    lower = max(below) if below else None
    note = ""
    if lower is None:
        note = (f"every limit holds at the bottom of the search range (tau = {lo_b:g} s)" if found == lo_b
                else f"every accepted solve below tau = {found:.6g} s was refused")
    else:
        while found / lower > 1.0 + TAU_TOL:
            mid = math.sqrt(lower * found)
            e = evaluate(mid)
            if e.feasible:
                found = mid
            else:  # infeasible, or refused: the smallest usable tau is above
                lower = mid
    best = cache[found]
    prob = replace(problem, mus=auto_mus(found, ratio))
    bind = _binding(best.checks)
    low = cache.get(lower) if lower is not None else None
    if low is not None and low.checks is not None:  # name the limit that breaks just below
        worst = max(violations(low.checks), key=limit_ratio, default=None)
        if worst is not None:
            c = next((c for c in best.checks if (c.quantity, c.axis) == (worst.quantity, worst.axis)), None)
            if c is not None:
                bind = _binding([c])
    if best.max_error > tol:
        _fail_tolerance(cache, best, bind, tol, ratio)
    solves = len(cache)
    refused = sum(1 for e in cache.values() if not e.accepted)
    return AutoResult(found, ratio, prob, best.sol, best.checks, solves, refused, bind, best.max_error, tol,
                      (lo_b, hi_b), time.perf_counter() - t_start, note)


def _scan(evaluate, lo: float, hi: float) -> float | None:
    """The first feasible tau of the scan from ``lo`` (module docstring), or None."""
    seen: list = []  # accepted grid evaluations, in order
    tau = lo
    while True:
        e = evaluate(tau)
        if e.feasible:
            return tau
        if e.accepted:
            seen.append(e)
            if len(seen) >= 3:
                a, b, c = seen[-3:]
                if b.worst < a.worst and b.worst < c.worst and b.worst < TAU_VALLEY_BELOW:
                    hit = _valley(evaluate, a.tau, c.tau)
                    if hit is not None:
                        return hit
        if tau >= hi:
            return None
        step = TAU_COARSE_RATIO if (e.accepted and e.worst > TAU_COARSE_ABOVE) else TAU_GRID_RATIO
        tau = min(tau * step, hi)


def _valley(evaluate, a: float, c: float) -> float | None:
    """Golden-section search of the worst limit ratio over ``log tau`` in ``(a, c)``; the
    smallest feasible tau met on the way, or None.  Refused solves count as infinitely bad."""
    la, lc = math.log(a), math.log(c)
    x1, x2 = lc - _GOLDEN * (lc - la), la + _GOLDEN * (lc - la)
    f1, f2 = evaluate(math.exp(x1)), evaluate(math.exp(x2))
    while lc - la > math.log(1.0 + TAU_TOL):
        hits = [e.tau for e in (f1, f2) if e.feasible]
        if hits:
            return min(hits)
        if f1.worst < f2.worst:
            lc, x2, f2 = x2, x1, f1
            x1 = lc - _GOLDEN * (lc - la)
            f1 = evaluate(math.exp(x1))
        else:
            la, x1, f1 = x1, x2, f2
            x2 = la + _GOLDEN * (lc - la)
            f2 = evaluate(math.exp(x2))
    hits = [e.tau for e in (f1, f2) if e.feasible]
    return min(hits) if hits else None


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


def _weights_text(tau: float, ratio: float) -> str:
    mu1, mu2 = auto_mus(tau, ratio)
    return f"tau = {tau:.6g} s (mu1 = {mu1:.6g}, mu2 = {mu2:.6g})"


def _need(c: LimitCheck) -> str:
    """What would make check ``c`` hold: the limit value (or bounds) it needs."""
    if c.quantity == "position":
        return (f"widen {c.axis} position to [{min(c.lower, c.peak):.6g}, {max(c.limit, c.peak):.6g}]")
    k = QUANTITIES[c.quantity]
    name = "the norm" if c.axis == "norm" else c.axis
    return (f"raise the {name} {c.quantity} limit to {c.peak:.6g}, or slow the path to about "
            f"{(c.limit / c.peak) ** (1.0 / k):.3g} times its speed (an estimate: the {c.quantity} peak "
            f"scales about as speed**{k})")


def _fail(cache: dict[float, _Eval], lo: float, hi: float, ratio: float) -> None:
    """No tau in the range meets the limits: say why, with what would."""
    acc = [e for e in cache.values() if e.accepted]
    if not acc:  # every solve refused: the problem, not the limits (an ill-posed one keeps its class)
        last = cache[max(cache)]
        if isinstance(last.exc, IllPosedError):
            raise IllPosedError(f"weights: auto: no tau in [{lo:g}, {hi:g}] s could be solved: {last.error}")
        raise SolveError(f"weights: auto: no solve in tau = [{lo:g}, {hi:g}] s was accepted ({last.error})")
    top = max(acc, key=lambda e: e.tau)
    worst = max(violations(top.checks), key=limit_ratio)
    refused = len(cache) - len(acc)
    where = (f"at the top of the search range, {_weights_text(top.tau, ratio)}" if top.tau >= hi
             else f"at {_weights_text(top.tau, ratio)}, the largest tau whose solve was accepted "
                  f"({refused} refused solves skipped)")
    raise LimitUnattainable(
        f"the limits cannot be met by weighting alone: no tau in [{lo:g}, {hi:g}] s meets them; "
        f"{worst.describe()} {where}; {_need(worst)} (or raise weights.range)")


def _fail_tolerance(cache: dict[float, _Eval], best: _Eval, bind: dict | None, tol: float, ratio: float) -> None:
    """The smallest tau meeting the limits does not follow the path: say so, with the limit
    that would let a tau within the tolerance do."""
    within = [e for e in cache.values() if e.accepted and e.tau < best.tau and e.max_error <= tol]
    msg = (f"weights: auto: the limits cannot be met while following the path: the smallest tau meeting "
           f"them, {_weights_text(best.tau, ratio)}, does not follow the path: max tracking error "
           f"{best.max_error:.6g} > tolerance {tol:.6g} (weights.tolerance; default 20 % of the largest "
           "waypoint extent)")
    if bind is not None:
        msg += f"; the binding limit is {bind['axis']} {bind['quantity']} {bind['limit']:g}"
    if within:
        e = max(within, key=lambda e: e.tau)
        need = "; ".join(_need(c) for c in violations(e.checks))
        msg += (f"; at tau = {e.tau:.6g} s the error is {e.max_error:.6g}, within the tolerance: "
                f"there {need}")
    else:
        acc = [e for e in cache.values() if e.accepted and e.tau < best.tau]
        if acc:
            e = min(acc, key=lambda e: e.max_error)
            msg += (f"; no smaller tau tried tracks within it either (the smallest max error, {e.max_error:.6g} "
                    f"at tau = {e.tau:.6g} s): slow the path or raise weights.tolerance")
        else:
            msg += ("; no smaller tau could be tried (the bottom of weights.range, or refused solves): lower "
                    "weights.range or raise weights.tolerance")
    raise LimitUnattainable(msg)
