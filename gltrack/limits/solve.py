"""Solve a compiled spec the way its ``weights`` and ``limits.enforce`` ask: fixed weights,
``weights: auto`` (:mod:`.auto`) or hard limits (:mod:`.hard`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..gls.driver import check_controllable, solve_accepted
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
    check_controllable(problem)  # an output the inputs cannot move is refused by name, before any solve
    w = spec.weights
    if getattr(w, "mode", None) == "auto":
        res = auto_weights(problem, lset, ratio=w.ratio, mu_range=tuple(w.range), method=compiled.solver)
        problem, sol, checks = res.problem, res.solution, res.checks
        extra["weights"] = res.report()
    elif lset.enforce == "hard":
        hard = solve_hard(problem, lset)
        sol = hard.solution
        checks = limit_checks(sol.t, sol.du, lset)
        extra["hard"] = hard.report()  # no run times: reports are byte-identical across runs
    else:
        sol = solve_accepted(problem, compiled.solver)
        checks = limit_checks(sol.t, sol.du, lset)
    return problem, sol, checks, extra
