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
    LAMBDA_DT_MAX,
    MAX_GRID_REFINEMENT,
    MAX_SUPPORT,
    RESIDUAL_TOLERANCE,
    SOLVERS,
)
from ..core.diffmat import apply_derivative
from ..core.model import (
    grid_refinement,
    independent_parts,
    model_matrices,
    rest_state,
    sub_model,
    uncontrollable_outputs,
)
from ..errors import IllPosedError, SolveError
from .banded import solve_banded
from .discretise import input_equation_coeffs, kink_corrections, refine_reference, rest_conditions
from .problem import Solution, TrackingProblem

__all__ = ["METHODS", "DEFAULT_METHOD", "solve", "unpack", "accept", "check_controllable", "solve_accepted",
           "discretisation_error_estimate", "accept_discretisation"]

def solve_sparse(problem: TrackingProblem, kinks: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, float]]:
    """:func:`gltrack.gls.sparse.solve_sparse` (scipy.sparse is loaded when it is first used:
    a compile on the default method does not pay for its import)."""
    from .sparse import solve_sparse as generic  # noqa: PLC0415 - scipy.sparse only where the generic method runs

    return generic(problem, kinks=kinks)


#: solver name (:data:`gltrack.constants.SOLVERS`) -> function(problem, kinks=None) -> (z, info)
METHODS = dict(zip(SOLVERS, (solve_banded, solve_sparse)))
DEFAULT_METHOD = SOLVERS[0]


def solve(problem: TrackingProblem, method: str | None = None, split: bool = True,
          estimate: bool = False) -> Solution:
    """Solve the GLS problem and unpack the named signals, with residual figures.

    A model made of parts that share no signal (:func:`~gltrack.core.model.independent_parts`:
    the axes of a gantry or of a crane) is solved part by part, which is exact (the cost and
    the dynamics separate) and, the banded cost growing with the cube of the signals per
    sample, about ``k^2`` times cheaper for ``k`` equal parts; ``split=False`` solves the
    coupled system (``residuals["independent_parts"]`` says how many were solved).

    ``estimate``: where the method can, also find by defect correction with the kept factors
    how much the inputs change with the stencil two points longer
    (``residuals["defect_u_change"]``, for :func:`accept_discretisation`).

    Where the grid is too coarse for the optimal motion (:func:`~gltrack.core.model.grid_refinement`)
    the problem is solved on a grid ``k`` times finer and every ``k``-th sample returned
    (``residuals["grid_refinement"] = k``): positions, derivatives and states are those of the
    finer solution at the requested instants."""
    method = method or DEFAULT_METHOD
    if method not in METHODS:
        raise ValueError(f"unknown solver {method!r}; choose one of {sorted(METHODS)}")
    model, ref = problem.model, problem.reference
    if split:
        parts = independent_parts(model, ref.t)
        if len(parts) > 1:
            return _solve_parts(problem, parts, method, estimate)
    k = grid_refinement(model.A, model.B, model.C, problem.mus, ref.dt)
    if k > MAX_GRID_REFINEMENT:
        raise SolveError(
            f"the grid is too coarse for these weights: the optimal motion has time constants down to "
            f"{LAMBDA_DT_MAX * ref.dt / k:.3g} s, and dt = {ref.dt:g} s would have to be refined {k} times "
            f"(at most {MAX_GRID_REFINEMENT}); use dt <= {LAMBDA_DT_MAX * ref.dt * MAX_GRID_REFINEMENT / k:.3g} s "
            "or larger weights")
    if k > 1:
        fine = solve(replace(problem, reference=refine_reference(ref, k)), method, estimate=estimate)
        res = dict(fine.residuals, grid_refinement=float(k))
        return Solution(ref.t, fine.x[::k].copy(), fine.lam[::k].copy(), fine.u[::k].copy(),
                        [d[::k].copy() for d in fine.du], res, fine.method)
    # The problem is linear and a constant reference c is tracked exactly by the rest state
    # (x_c, u_c) with lambda = 0, so solving for xi - xi(0) and adding the rest state of
    # xi(0) back is exact, and keeps roundoff relative to the motion, not to the offset
    # (waypoints 1e4 m from the origin otherwise cost 1e-7 in the co-state residual).
    xi0 = problem.reference.xi[0].copy()
    x_c, u_c = rest_state(problem.model, xi0)
    shifted = replace(problem, reference=replace(problem.reference, xi=problem.reference.xi - xi0))
    # the kink corrections of the right-hand side: computed once, for the method and the residuals
    kinks = kink_corrections(shifted, None, input_equation_coeffs(problem.mus))
    other = _estimate_support(problem) if estimate and method == "banded" else None
    if other is None:
        z, info = METHODS[method](shifted, kinks=kinks)
    else:
        z, info = solve_banded(shifted, kinks=kinks, estimate_support=other)
    sol = unpack(shifted, z, method, info, kinks=kinks)
    sol.x += x_c
    sol.u += u_c
    sol.du[0] = sol.u
    return sol


#: the figures of the defect-correction estimate (:func:`solve` with ``estimate``)
_DEFECT_FIGURES = ("defect_u_change", "defect_u_second", "defect_support")
#: residual figures that combine as a minimum (the others: maximum; counts: sum) over parts
_MIN_FIGURES = ("min_pivot",)
_SUM_FIGURES = ("chunks", "recomputed_chunks")


def _estimate_support(problem: TrackingProblem) -> int | None:
    """The support :func:`accept_discretisation` compares ``problem.support`` with first."""
    other = problem.support + 2
    return other if other <= MAX_SUPPORT else None


def _solve_parts(problem: TrackingProblem, parts, method: str, estimate: bool) -> Solution:
    """:func:`solve` of each independent part, merged into the whole model's signals."""
    model, ref = problem.model, problem.reference
    n = ref.n
    x, lam, u = np.zeros((n, model.p)), np.zeros((n, model.p)), np.zeros((n, model.q))
    du: list[np.ndarray] = []
    res: dict[str, float] = {}
    every_estimate = True
    for s, i, o in parts:
        kj = None if ref.kink_jumps is None else ref.kink_jumps[:, o]
        sub = replace(problem, model=sub_model(model, s, i, o), hoist=None, reference3=None,
                      reference=replace(ref, xi=ref.xi[:, o], kink_jumps=kj))
        part = solve(sub, method, split=False, estimate=estimate)
        every_estimate = every_estimate and "defect_u_change" in part.residuals
        x[:, s], lam[:, s], u[:, i] = part.x, part.lam, part.u
        if not du:
            du = [np.zeros((n, model.q)) for _ in part.du]
        for k, d in enumerate(part.du):
            du[k][:, i] = d
        part_residuals = part.residuals
        del part, sub  # a long grid: the next part's solve should not hold this one's signals
        for key, v in part_residuals.items():
            if key not in res:
                res[key] = v
            elif key in _MIN_FIGURES:
                res[key] = min(res[key], v)
            elif key in _SUM_FIGURES:
                res[key] = res[key] + v
            else:
                res[key] = max(res[key], v)
    if not every_estimate:  # a part without it: the whole has none
        for key in _DEFECT_FIGURES:
            res.pop(key, None)
    res["independent_parts"] = float(len(parts))
    du[0] = u
    return Solution(ref.t, x, lam, u, du, res, method)


def unpack(problem: TrackingProblem, z: np.ndarray, method: str, info: dict[str, float],
           kinks: np.ndarray | None = None) -> Solution:
    """Split ``z`` into named signals and compute solver-independent accuracy figures:
    the residual of every discretised equation and the boundary-condition error.

    Each equation's residual is relative to the size of its terms, component by component:
    for the dynamics of state ``j`` the scale is the largest ``(|D| |x| + |A| |x| + |B| |u|)_j``
    over the grid, and likewise for the co-state and input equations.  That is invariant
    under a change of units of any signal or of time (every term of one equation scales
    alike), unlike a residual relative to ``|x'|``, which cancellation makes tiny for the
    co-state (``C^T C x`` and ``C^T xi`` are large and nearly equal).  ``kinks`` is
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
    coeffs = input_equation_coeffs(problem.mus)
    ker = kink_corrections(problem, None, coeffs) if kinks is None else kinks
    ax, al, au = np.abs(x), np.abs(lam), np.abs(u)
    d1x, d1l = apply_derivative(ax, dt, S, 1, absolute=True), apply_derivative(al, dt, S, 1, absolute=True)
    dx = apply_derivative(x, dt, S, 1)
    if model.time_varying:  # A(t_k), B(t_k) per sample
        At, Bt = model_matrices(model, ref.t)
        def mul(v, M, tr=False):  # noqa: E306 - row k: M_k v_k (tr: M_k^T v_k)
            return np.einsum("kji,kj->ki" if tr else "kij,kj->ki", M, v)
    else:
        At, Bt = A, B
        def mul(v, M, tr=False):  # noqa: E306
            return v @ M if tr else v @ M.T
    fx = mul(x, At) + mul(u, Bt)
    res["dynamics_rel"] = _rel((dx - fx - ker[:, :p])[inner], d1x + mul(ax, np.abs(At)) + mul(au, np.abs(Bt)))
    dl = apply_derivative(lam, dt, S, 1)
    fl = -(x @ (C.T @ C)) - mul(lam, At, True) + ref.xi @ C
    res["costate_rel"] = _rel((dl - fl - ker[:, p:2 * p])[inner],
                              d1l + ax @ np.abs(C.T @ C) + mul(al, np.abs(At), True) + np.abs(ref.xi) @ np.abs(C))
    terms = [coeffs[k] * du[k] for k in range(2 * m + 1) if coeffs[k]]
    tl = (-1) ** m * mul(lam, Bt, True)
    ru = sum(terms) + tl - ker[:, 2 * p:]
    size = sum(abs(coeffs[k]) * (apply_derivative(au, dt, S, k, absolute=True) if k else au)
               for k in range(2 * m + 1) if coeffs[k]) + mul(al, np.abs(Bt), True)
    res["input_rel"] = _rel(ru[m:n - m], size)
    rc = rest_conditions(problem)
    bc = [x[0] - rc.x0, x[-1] - rc.xf, u[0] - rc.u0, u[-1] - rc.uf]
    res["boundary_max"] = float(max(np.abs(b).max() for b in bc))
    # derivative conditions in their own units (m/s, m/s^2, ...): roundoff grows as 1/dt^k
    res["boundary_derivative_max"] = float(max(np.abs(du[k][[0, -1]]).max() for k in rc.orders))
    res["boundary_derivative_scaled"] = float(max(np.abs(du[k][[0, -1]]).max() * ref.dt**k
                                                  for k in rc.orders))
    return Solution(ref.t, x.copy(), lam.copy(), u.copy(), du, res, method)


def _rel(r: np.ndarray, size: np.ndarray) -> float:
    """``max |r_kj| / max_k size_kj``: the residual of each equation ``j`` relative to the
    largest size of its terms over the grid (``size`` of shape ``(n, .)`` like ``r``'s rows)."""
    if not r.size:
        return 0.0
    scale = np.maximum(size.max(axis=0), 1e-300)
    return float((np.abs(r) / scale).max())


def _motion_span(problem: TrackingProblem, sol: Solution) -> float:
    """The range of the motion the error estimate is relative to: the largest range of an
    input or of a tracked output's reference."""
    return float(max(np.ptp(sol.u, axis=0).max(), np.ptp(problem.reference.xi, axis=0).max(), 1e-300))


def discretisation_error_estimate(problem: TrackingProblem, sol: Solution, method: str | None = None,
                                  alt: Solution | None = None) -> dict[str, float]:
    """A posteriori estimate of the discretisation error of the setpoints.

    The same problem is solved again with the stencil support two points longer (two orders
    higher); the largest change of the positions estimates the error of the lower order (the
    higher one being much more accurate, measured within a factor 1.3 of the true error on
    the industrial suite).  Small residuals alone do not prove a good solution: where the
    grid does not resolve the optimal dynamics, or on problems with nearly uncontrollable or
    unobservable modes, truncation errors are amplified into the setpoints.  Returns the
    absolute (input units) and relative (to the range of the motion) estimate; ``alt`` is the
    second solve when the caller has it already.
    """
    other = problem.support + 2 if problem.support + 2 <= MAX_SUPPORT else problem.support - 2
    if other < 2 * problem.m + 1:
        return {}  # no second stencil to compare with
    if alt is None:
        alt = solve_accepted(replace(problem, support=other), method)
    diff = float(np.abs(alt.u - sol.u).max())
    span = _motion_span(problem, sol)
    return {"discretisation_error_estimate": diff, "discretisation_error_rel": diff / span,
            "discretisation_error_support": float(other)}


def accept_discretisation(problem: TrackingProblem, sol: Solution,
                          method: str | None) -> tuple[TrackingProblem, Solution]:
    """Run the error estimate; where it exceeds :data:`~gltrack.constants.DISCRETISATION_TOLERANCE`
    of the motion, go on to longer stencils (two points at a time, up to
    :data:`~gltrack.constants.MAX_SUPPORT`): a grid too coarse for the optimal dynamics of a
    stiff or fast machine is often resolved by a higher order on the same samples.  Returns
    the problem and solution accepted (the estimate in its residuals; ``solver.support`` in
    the report says which stencil), or refuses (SolveError) with the last figure.
    """
    requested = problem.support
    quick = _defect_estimate(problem, sol)
    for key in _DEFECT_FIGURES:  # the solve's raw figures: the estimate's keys report them
        sol.residuals.pop(key, None)
    if quick is not None and quick["discretisation_error_rel"] <= DISCRETISATION_TOLERANCE:
        sol.residuals.update(quick)
        return problem, sol
    while True:
        other = problem.support + 2
        alt = None
        if other <= MAX_SUPPORT:
            try:
                alt = solve_accepted(replace(problem, support=other), method)
            except (SolveError, IllPosedError):
                alt = None  # the longer stencil's system is too ill-conditioned: compare with the shorter
        if alt is not None:
            est = discretisation_error_estimate(problem, sol, method, alt)
        else:
            shorter = problem.support - 2
            if shorter < 2 * problem.m + 1:
                raise SolveError(f"the setpoints cannot be checked: no second stencil to compare support "
                                 f"{problem.support} with (the longer one's system is singular)")
            est = discretisation_error_estimate(problem, sol, method,
                                                solve_accepted(replace(problem, support=shorter), method))
            est["discretisation_error_support"] = float(shorter)
        rel = est.get("discretisation_error_rel", 0.0)
        if rel <= DISCRETISATION_TOLERANCE:
            sol.residuals.update(est)
            if problem.support != requested:
                sol.residuals["support_requested"] = float(requested)
            return problem, sol
        if alt is None:
            break
        problem, sol = replace(problem, support=other), alt
    cond = sol.residuals.get("condition_estimate", float("nan"))
    raise SolveError(
        f"the setpoints are unreliable: they change by {est['discretisation_error_estimate']:.3g} "
        f"({100 * rel:.3g}% of the motion) between stencil supports {problem.support} and "
        f"{int(est['discretisation_error_support'])} (condition estimate {cond:.2g}, stencils from {requested} "
        f"tried); the grid does not resolve the optimal motion or the problem is ill-conditioned (a nearly "
        "uncontrollable or unobservable mode?): try a smaller dt, larger weights or a longer dwell")


def _defect_estimate(problem: TrackingProblem, sol: Solution) -> dict[str, float] | None:
    """:func:`discretisation_error_estimate` from the defect correction the solve ran
    (:func:`solve` with ``estimate``: one step towards the solution with the longer stencil,
    :func:`~gltrack.gls.banded.defect_correction`), where it can stand in for the second
    solve: where it is at most :data:`DEFECT_MARGIN` of the tolerance and a second step
    confirms the first (smaller by half, or itself negligible).  None otherwise (no estimate
    from the solve, another support, or too close to call: the second solve decides)."""
    r = sol.residuals
    if "defect_u_change" not in r or r.get("defect_support") != _estimate_support(problem):
        return None
    first, second = r["defect_u_change"], r.get("defect_u_second", np.inf)
    span = _motion_span(problem, sol)
    bound = DEFECT_MARGIN * DISCRETISATION_TOLERANCE * span
    if not (first + second <= bound and (second <= 0.5 * first or second <= 0.01 * bound)):
        return None
    return {"discretisation_error_estimate": first, "discretisation_error_rel": first / span,
            "discretisation_error_support": r["defect_support"], "discretisation_error_defect_check": second}


#: the one-step estimate replaces the second solve only this far below the tolerance (it is
#: within a few per cent of the second solve's figure on the industrial suite and on random systems)
DEFECT_MARGIN = 0.1


def accept(sol: Solution) -> None:
    """Refuse a solution whose discrete equations or boundary conditions do not hold.

    Every measure is scale-invariant (the same problem in mm and ms passes or fails alike):
    the backward errors of the scaled square system, normwise and componentwise (how much the
    data would have to change for the computed solution to be exact), and each equation's
    residual relative to the size of its terms (:func:`unpack`).  Small values prove that the
    discrete equations hold; how close their solution is to the continuous optimum is what the
    a posteriori estimate (:func:`accept_discretisation`) measures.
    """
    r = sol.residuals
    for key in ("backward_error", "backward_error_componentwise", "dynamics_rel", "costate_rel", "input_rel"):
        v = r.get(key, 0.0)
        if not (v <= RESIDUAL_TOLERANCE):
            cond = r.get("condition_estimate", float("nan"))
            raise SolveError(f"the solve is inaccurate: {key} = {v:.3g} > {RESIDUAL_TOLERANCE:g}: the discrete "
                             f"system is ill-conditioned (condition estimate {cond:.2g}); try larger weights, "
                             "and check that the inputs can move the tracked outputs")
    scale = max(float(np.abs(sol.u).max()), float(np.abs(sol.x).max()), 1e-300)
    for key in ("boundary_max", "boundary_derivative_scaled"):
        if not (r.get(key, 0.0) <= BOUNDARY_TOLERANCE * scale):
            raise SolveError(f"boundary conditions missed: {key} = {r.get(key):.3g}")


def check_controllable(problem: TrackingProblem) -> None:
    """Refuse, before any solve, tracked outputs the inputs cannot move (IllPosedError)."""
    model = problem.model
    dead, rank = uncontrollable_outputs(model)
    if dead:
        raise IllPosedError(
            f"the tracked output{'s' if len(dead) > 1 else ''} {', '.join(dead)} cannot be moved by the inputs "
            f"({', '.join(model.inputs)}): no input reaches {'them' if len(dead) > 1 else 'it'} through A and B; "
            "check the model (B, the outputs)")
    if rank < model.r:
        raise IllPosedError(
            f"the tracked outputs {', '.join(model.outputs)} cannot be moved independently by the inputs "
            f"({', '.join(model.inputs)}): only {rank} of {model.r} output directions are controllable; "
            "track fewer outputs or add inputs")


def solve_accepted(problem: TrackingProblem, method: str | None = None, estimate: bool = False) -> Solution:
    """:func:`solve` and :func:`accept`, after :func:`check_controllable`.

    Where the chosen method (default: banded) cannot reach the accuracy, the other one is
    tried and ``Solution.fallback`` says why; only when both fail is the problem refused.
    ``estimate``: see :func:`solve`.
    """
    check_controllable(problem)
    method = method or DEFAULT_METHOD
    try:
        sol = solve(problem, method, estimate=estimate)
        accept(sol)
        return sol
    except (SolveError, IllPosedError) as exc:
        first = exc
    other = next(m for m in SOLVERS if m != method)
    try:
        sol = solve(problem, other)
        accept(sol)
    except (SolveError, IllPosedError):
        raise first from None
    sol.fallback = f"{method}: {first}"
    return sol
