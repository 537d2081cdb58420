"""The solver driver: pick a method, solve, unpack the named signals, accept or refuse.

The Euler-Lagrange equations of the tracking problem are the augmented system
``gamma' = M gamma + N xi`` with ``gamma = [x, lambda, u, u', ..., u^(2m-1)]``
(:func:`gltrack.core.model.augmented_system`).  It is discretised on the whole grid
(:mod:`gltrack.gls.discretise`) and solved globally, with the rest-to-rest boundary
conditions as equality constraints, as the paper does with ``lsqlin``.  Each method is one
module (:mod:`gltrack.gls.banded`, :mod:`gltrack.gls.sparse`) behind :data:`METHODS`.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..constants import (
    BOUNDARY_TOLERANCE,
    DISCRETISATION_TOLERANCE,
    INPUT_RESIDUAL_TOLERANCE,
    MAX_SUPPORT,
    RESIDUAL_TOLERANCE,
    SOLVERS,
)
from ..core.diffmat import apply_derivative
from ..core.model import rest_state
from ..errors import IllPosedError, SolveError
from .banded import solve_banded
from .discretise import input_equation_coeffs, kink_corrections, rest_conditions
from .problem import Solution, TrackingProblem
from .sparse import solve_sparse

__all__ = ["METHODS", "DEFAULT_METHOD", "solve", "unpack", "accept", "discretisation_error_estimate",
           "accept_discretisation"]

#: solver name (:data:`gltrack.constants.SOLVERS`) -> function(problem, kinks=None) -> (z, info)
METHODS = dict(zip(SOLVERS, (solve_banded, solve_sparse)))
DEFAULT_METHOD = SOLVERS[0]


def solve(problem: TrackingProblem, method: str | None = None) -> Solution:
    """Solve the GLS problem and unpack the named signals, with residual figures."""
    method = method or DEFAULT_METHOD
    if method not in METHODS:
        raise ValueError(f"unknown solver {method!r}; choose one of {sorted(METHODS)}")
    # The problem is linear and a constant reference c is tracked exactly by the rest state
    # (x_c, u_c) with lambda = 0, so solving for xi - xi(0) and adding the rest state of
    # xi(0) back is exact, and keeps roundoff relative to the motion, not to the offset
    # (waypoints 1e4 m from the origin otherwise cost 1e-7 in the co-state residual).
    xi0 = problem.reference.xi[0].copy()
    x_c, u_c = rest_state(problem.model, xi0)
    shifted = replace(problem, reference=replace(problem.reference, xi=problem.reference.xi - xi0))
    # the kink corrections of the right-hand side: computed once, for the method and the residuals
    kinks = kink_corrections(shifted, None, input_equation_coeffs(problem.mus))
    z, info = METHODS[method](shifted, kinks=kinks)
    sol = unpack(shifted, z, method, info, kinks=kinks)
    sol.x += x_c
    sol.u += u_c
    sol.du[0] = sol.u
    return sol


def unpack(problem: TrackingProblem, z: np.ndarray, method: str, info: dict[str, float],
           kinks: np.ndarray | None = None) -> Solution:
    """Split ``z`` into named signals and compute solver-independent accuracy figures:
    the residual of every discretised equation (relative to the size of its terms) and the
    boundary-condition error, in physical units.  ``kinks`` is
    :func:`~gltrack.gls.discretise.kink_corrections` of ``problem`` where the caller has it."""
    model, ref = problem.model, problem.reference
    p, q, n = model.p, model.q, ref.n
    if not np.all(np.isfinite(z)):
        raise SolveError("the solve produced non-finite values (the problem is numerically singular)")
    Z = z.reshape(n, 2 * p + q)
    x, lam, u = Z[:, :p], Z[:, p:2 * p], Z[:, 2 * p:]
    S, dt = problem.support, ref.dt
    if 2 * problem.m >= S:
        raise IllPosedError(f"support {S} is too short for derivative order {2 * problem.m} "
                            f"(needs support >= {2 * problem.m + 1})")
    # D_k u for k = 0..2m (the products of the sparse D_k, bit for bit, without the matrices)
    du = [u + 0.0] + [apply_derivative(u, dt, S, k) for k in range(1, 2 * problem.m + 1)]
    res = {k: float(v) for k, v in info.items()}
    m = problem.m
    A, B, C = model.A, model.B, model.C
    inner = slice(1, n - 1)
    ker = kink_corrections(problem, None, input_equation_coeffs(problem.mus)) if kinks is None else kinks
    dx = apply_derivative(x, dt, S, 1)
    fx = x @ A.T + u @ B.T
    res["dynamics_rel"] = _rel((dx - fx - ker[:, :p])[inner], np.abs(dx).max(), np.abs(fx).max())
    dl = apply_derivative(lam, dt, S, 1)
    fl = -(x @ (C.T @ C)) - lam @ A + ref.xi @ C
    res["costate_rel"] = _rel((dl - fl - ker[:, p:2 * p])[inner], np.abs(dl).max(), np.abs(fl).max())
    coeffs = input_equation_coeffs(problem.mus)
    terms = [coeffs[k] * du[k] for k in range(2 * m + 1) if coeffs[k]]
    tl = (-1) ** m * lam @ B
    ru = sum(terms) + tl - ker[:, 2 * p:]
    big = max(max(np.abs(t).max() for t in terms), np.abs(tl).max())
    res["input_rel"] = _rel(ru[m + 1:n - m - 1], big)
    rc = rest_conditions(problem)
    bc = [x[0] - rc.x0, x[-1] - rc.xf, u[0] - rc.u0, u[-1] - rc.uf]
    res["boundary_max"] = float(max(np.abs(b).max() for b in bc))
    # derivative conditions in their own units (m/s, m/s^2, ...): roundoff grows as 1/dt^k
    res["boundary_derivative_max"] = float(max(np.abs(du[k][[0, -1]]).max() for k in range(1, m + 1)))
    res["boundary_derivative_scaled"] = float(max(np.abs(du[k][[0, -1]]).max() * ref.dt**k
                                                  for k in range(1, m + 1)))
    return Solution(ref.t, x.copy(), lam.copy(), u.copy(), du, res, method)


def _rel(r: np.ndarray, *scales: float) -> float:
    s = max(max(scales), 1e-300)
    return float(np.abs(r).max() / s) if r.size else 0.0


def discretisation_error_estimate(problem: TrackingProblem, sol: Solution,
                                  method: str | None = None) -> dict[str, float]:
    """A posteriori estimate of the discretisation error of the setpoints.

    The same problem is solved again with the stencil support two points longer (one order
    higher); the largest change of the positions estimates the error of the lower order, so
    it bounds that of the solution.  Small residuals alone do not prove a good solution: on
    problems with nearly uncontrollable or unobservable modes the discrete system can be
    ill-conditioned in a direction the continuous problem is not, and truncation errors are
    amplified into the setpoints.  Returns the absolute (input units) and relative (to the
    range of the motion) estimate.
    """
    other = problem.support + 2 if problem.support + 2 <= MAX_SUPPORT else problem.support - 2
    if problem.m > 2 or other < 2 * problem.m + 1:
        return {}  # jerk weight: supports other than 7 are refused (see spec), no second solve
    alt = solve(replace(problem, support=other), method)
    diff = float(np.abs(alt.u - sol.u).max())
    span = float(max(np.ptp(sol.u, axis=0).max(), np.ptp(problem.reference.xi, axis=0).max(), 1e-12))
    return {"discretisation_error_estimate": diff, "discretisation_error_rel": diff / span,
            "discretisation_error_support": float(other)}


def accept_discretisation(problem: TrackingProblem, sol: Solution, method: str | None) -> None:
    """Run the error estimate, record it in ``sol.residuals`` and refuse (SolveError) setpoints
    whose estimated error exceeds :data:`~gltrack.constants.DISCRETISATION_TOLERANCE`."""
    est = discretisation_error_estimate(problem, sol, method)
    sol.residuals.update(est)
    rel = est.get("discretisation_error_rel", 0.0)
    if not (rel <= DISCRETISATION_TOLERANCE):
        cond = sol.residuals.get("condition_estimate", float("nan"))
        raise SolveError(
            f"the setpoints are unreliable: they change by {est['discretisation_error_estimate']:.3g} "
            f"({100 * rel:.3g}% of the motion) between stencil supports {problem.support} and "
            f"{int(est['discretisation_error_support'])} (condition estimate {cond:.2g}); the problem is "
            "ill-conditioned (a nearly uncontrollable or unobservable mode?): try a smaller dt, larger "
            "weights or a longer dwell")


def accept(sol: Solution) -> None:
    """Refuse a solution whose equations or boundary conditions do not hold."""
    r = sol.residuals
    for key in ("lsq_residual_rel", "dynamics_rel", "costate_rel"):
        v = r.get(key, 0.0)
        if not (v <= RESIDUAL_TOLERANCE):
            raise SolveError(f"the solve is inaccurate: {key} = {v:.3g} > {RESIDUAL_TOLERANCE:g} "
                             "(the problem is numerically singular or badly scaled)")
    v = r.get("input_rel", 0.0)
    if not (v <= INPUT_RESIDUAL_TOLERANCE):
        raise SolveError(f"the solve is inaccurate: input_rel = {v:.3g} > {INPUT_RESIDUAL_TOLERANCE:g} "
                         "(the problem is numerically singular or badly scaled)")
    scale = max(1.0, float(np.abs(sol.u).max()), float(np.abs(sol.x).max()))
    for key in ("boundary_max", "boundary_derivative_scaled"):
        if not (r.get(key, 0.0) <= BOUNDARY_TOLERANCE * scale):
            raise SolveError(f"boundary conditions missed: {key} = {r.get(key):.3g}")
