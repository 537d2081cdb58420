"""Solve a compiled spec the way its ``weights`` and ``limits.enforce`` ask: fixed weights,
``weights: auto`` (:mod:`.auto`) or hard limits (:mod:`.hard`)."""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

from ..constants import ERROR_ESTIMATE_MAX_N
from ..gls.driver import check_controllable, solve_accepted
from ..gls.problem import Solution, TrackingProblem
from .auto import AutoResult, auto_weights
from .checks import LimitCheck, limit_checks, limit_set

if TYPE_CHECKING:
    from ..spec.build import CompiledSpec

__all__ = ["solve_for_limits", "kkt_condition_estimate", "auto_search"]


def kkt_condition_estimate(problem: TrackingProblem, lset) -> float:
    """:func:`gltrack.limits.hard.kkt_condition_estimate` (loaded with the hard-limit QP)."""
    from .hard import kkt_condition_estimate as estimate  # noqa: PLC0415 - scipy.sparse, clarabel: QP programs only

    return estimate(problem, lset)


def auto_search(compiled: CompiledSpec, problem: TrackingProblem, lset) -> AutoResult:
    """``weights: auto``'s search on the nominal program (with the error estimate the compile
    would make); for a robust program too.

    The criterion of ``weights: auto`` is the smallest time constant at which the optimal
    motion keeps the limits *by itself*; a robust program enforces its limits as hard
    constraints (like ``enforce: hard``, which is why that refuses ``auto``), so on the robust
    program every tau keeps them and the criterion would drive tau to the bottom of its range
    (no smoothing: the spikes at the ends the issue saw without limits).  Hence the tau that
    the path and the nominal model need, found by the nominal search with its refusals (limits
    unattainable by weighting, the tracking tolerance), sets the robust program's
    smoothness; the robust program then enforces the limits on top."""
    w = compiled.spec.weights
    want = compiled.spec.error_estimate  # as the nominal compile decides (compiler.compile_problem)
    if want is None:
        want = problem.reference.n <= ERROR_ESTIMATE_MAX_N
    return auto_weights(problem, lset, ratio=w.ratio, tau_range=tuple(w.range), tolerance=w.tolerance,
                        method=compiled.solver, error_estimate=want)


def solve_for_limits(compiled: CompiledSpec) -> tuple[TrackingProblem, Solution, list[LimitCheck], dict]:
    """Solve a compiled spec the way its ``weights`` and ``limits.enforce`` ask.

    Returns ``(problem, solution, checks, report_extra)``: ``problem`` as solved (the chosen
    weights), the limit checks on the written quantities and the report entries to add.
    """
    spec = compiled.spec
    problem = compiled.problem
    axes = problem.model.inputs
    lset = limit_set(spec.limits, axes)
    extra: dict = {"limit_mode": lset.mode}
    check_controllable(problem)  # an output the inputs cannot move is refused by name, before any solve
    w = spec.weights
    robust = getattr(compiled, "robust", None)
    if robust is not None:
        if getattr(w, "mode", None) == "auto":
            # the weights the nominal program's search picks (auto_search), then the robust
            # program with them
            auto = auto_search(compiled, problem, lset)
            problem = auto.problem
            extra["weights"] = {**auto.report(), "for": "the nominal program (weights: auto's search; a robust "
                                "program enforces its limits as hard limits)"}
        from .robust import solve_robust  # noqa: PLC0415 - scipy.sparse, clarabel: robust programs only

        res = solve_robust(problem, robust.models, lset, objective=robust.objective, residual=robust.residual,
                           hold=robust.hold, values=robust.values, check_models=robust.check_models,
                           check_values=robust.check_values, dense_models=robust.dense_models,
                           dense_values=robust.dense_values, dense_shape=robust.dense_shape,
                           model_at=robust.model_at)
        sol = res.solution
        checks = limit_checks(sol.t, sol.du, lset)
        # the largest of the scenarios' equality-constrained KKT estimates (each scenario's
        # dynamics and rest conditions, as for hard limits)
        sol.residuals["condition_estimate"] = max(
            kkt_condition_estimate(replace(problem, model=m), lset) for m in robust.models)
        extra["robust"] = {"params": {nm: robust.nominal[nm] for nm in robust.names}, **res.report()}
        return problem, sol, checks, extra
    if getattr(w, "mode", None) == "auto":
        res = auto_search(compiled, problem, lset)
        problem, sol, checks = res.problem, res.solution, res.checks
        extra["weights"] = res.report()
    elif lset.enforce == "hard":
        from .hard import solve_hard  # noqa: PLC0415 - scipy.sparse, clarabel: hard limits only

        hard = solve_hard(problem, lset)
        sol = hard.solution
        checks = limit_checks(sol.t, sol.du, lset)
        sol.residuals["condition_estimate"] = kkt_condition_estimate(problem, lset)
        extra["hard"] = hard.report()  # no run times: reports are byte-identical across runs
    else:
        want = spec.error_estimate  # as the compile will decide: the defect correction runs in the solve
        if want is None:
            want = problem.reference.n <= ERROR_ESTIMATE_MAX_N
        sol = solve_accepted(problem, compiled.solver, estimate=want)
        checks = limit_checks(sol.t, sol.du, lset)
    return problem, sol, checks, extra
