"""Solve a compiled spec the way its ``weights`` and ``limits.enforce`` ask: fixed weights,
``weights: auto`` (:mod:`.auto`) or hard limits (:mod:`.hard`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..constants import ERROR_ESTIMATE_MAX_N
from ..gls.driver import solve
from ..gls.problem import Solution, TrackingProblem
from .auto import auto_weights
from .checks import LimitCheck, limit_checks, limit_set
from .hard import solve_hard

if TYPE_CHECKING:
    from ..spec.build import CompiledSpec

__all__ = ["solve_for_limits"]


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
    w = spec.weights
    if getattr(w, "mode", None) == "auto":
        want = spec.error_estimate  # as the compile will decide (compiler.compile_problem)
        if want is None:
            want = problem.reference.n <= ERROR_ESTIMATE_MAX_N
        res = auto_weights(problem, lset, ratio=w.ratio, tau_range=tuple(w.range), tolerance=w.tolerance,
                           method=compiled.solver, error_estimate=want)
        problem, sol, checks = res.problem, res.solution, res.checks
        extra["weights"] = res.report()
    elif lset.enforce == "hard":
        hard = solve_hard(problem, lset)
        sol = hard.solution
        checks = limit_checks(sol.t, sol.du, lset)
        extra["hard"] = hard.report()  # no run times: reports are byte-identical across runs
    else:
        sol = solve(problem, compiled.solver)
        checks = limit_checks(sol.t, sol.du, lset)
    return problem, sol, checks, extra
