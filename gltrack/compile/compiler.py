"""Compile a spec: solve, derive the setpoints, check limits, compute metrics.

Pure: a :class:`~gltrack.spec.build.CompiledSpec` in, a :class:`CompileResult` out, no file I/O.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..constants import BLAS_THREADS, ERROR_ESTIMATE_MAX_N, SOLVE_THREADS
from ..export.pipeline import prepare_export
from ..gls.driver import accept, accept_discretisation
from ..gls.problem import Solution, TrackingProblem
from ..gls.threads import set_threads
from ..limits.checks import limit_checks, limit_set
from ..limits.solve import solve_for_limits
from ..spec.build import CompiledSpec
from .report import build_report
from .result import CompileResult

__all__ = ["compile_problem", "tracking_metrics", "hoist_view"]


def tracking_metrics(problem: TrackingProblem, sol: Solution) -> dict[str, float]:
    model = problem.model
    err = sol.x @ model.C.T - problem.reference.xi
    e = np.linalg.norm(err, axis=1)
    metrics = {"rms_error": float(np.sqrt(np.mean(e**2))), "max_error": float(e.max()),
               "max_error_t": float(sol.t[int(np.argmax(e))])}
    if model.kind == "crane2d":
        length = model.params["length"]
        load = sol.x[:, [0, 2]]
        offset = np.linalg.norm(load - sol.u, axis=1)
        tilt = np.degrees(np.arcsin(np.minimum(offset / length, 1.0)))
        metrics["max_tilt_deg"] = float(tilt.max())
    return metrics



def hoist_view(problem: TrackingProblem, sol: Solution) -> tuple[TrackingProblem, Solution]:
    """A crane3d solution as written: the horizontal motion (solved) and the hoist plan
    ``l(t)`` (its derivatives in closed form) as three axes xT, yT, l, with the load height
    ``zL = height - l`` as a fifth state and a third tracked output."""
    plan, p = problem.hoist, problem.model.params
    derivs = plan.derivatives(sol.t, len(sol.du))
    view = problem.written_model
    x = np.column_stack([sol.x, p["height"] - derivs[0]])
    lam = np.column_stack([sol.lam, np.zeros(len(sol.t))])
    du = [np.column_stack([d, derivs[k]]) for k, d in enumerate(sol.du)]
    out = Solution(sol.t, x, lam, du[0], du, dict(sol.residuals), sol.method, sol.fallback)
    out.residuals["hoist_blend_min_s"] = float(plan.widths.min()) if len(plan.widths) else 0.0
    return TrackingProblem(view, problem.reference3, problem.mus, problem.support), out


def compile_problem(compiled: CompiledSpec, progress: Callable[[str], None] | None = None,
                    blas_threads: int | None = BLAS_THREADS, solve_threads: int = SOLVE_THREADS) -> CompileResult:
    """Solve a :class:`~gltrack.spec.build.CompiledSpec` and derive everything the writers need.

    ``progress`` (optional) is called with the name of each stage as it starts (``"solve"``,
    ``"error estimate"``, ``"limits"``); ``blas_threads`` bounds the BLAS threads of the
    solves (:data:`~gltrack.constants.BLAS_THREADS`; the environment is not consulted), or None
    where the caller set them for the process (:func:`gltrack.cli.entry.main`);
    ``solve_threads`` the threads of a long banded solve (:func:`gltrack.gls.threads.set_threads`)."""
    old = set_threads(solve_threads)
    try:
        if blas_threads is None:  # set for the whole process before BLAS was loaded (the CLI)
            return _compile(compiled, progress or _quiet)
        from threadpoolctl import threadpool_limits  # noqa: PLC0415 - not loaded where the CLI set the threads

        with threadpool_limits(limits=blas_threads, user_api="blas"):
            return _compile(compiled, progress or _quiet)
    finally:
        set_threads(old)


def _quiet(stage: str) -> None:
    pass


def _compile(compiled: CompiledSpec, progress: Callable[[str], None]) -> CompileResult:
    progress("solve")
    problem, sol, limits, extra = solve_for_limits(compiled)  # given weights, weights: auto or hard
    accept(sol)
    want = compiled.spec.error_estimate
    if want is None:  # default: on, except for long programs (the second solve doubles the time)
        want = problem.reference.n <= ERROR_ESTIMATE_MAX_N
    if want and "hard" not in extra and "robust" not in extra:
        progress("error estimate")
        support = problem.support
        problem, sol = accept_discretisation(problem, sol, compiled.solver)
        if problem.support != support:  # a longer stencil was needed: check its setpoints
            limits = limit_checks(sol.t, sol.du, limit_set(compiled.spec.limits, problem.model.inputs))
    if problem.hoist is not None:  # crane3d: the hoist joins as the third axis, checked like the others
        problem, sol = hoist_view(problem, sol)
        limits = limit_checks(sol.t, sol.du, limit_set(compiled.spec.limits, problem.model.inputs))
    progress("limits")
    axes = problem.model.inputs
    metrics = tracking_metrics(problem, sol)
    setpoints = {ax: np.column_stack([sol.du[o][:, j] for o in range(4)]) for j, ax in enumerate(axes)}
    # the export block: resample to the controller cycle, check the limits on the stream
    export = prepare_export(compiled.spec, problem, sol)
    if export is not None:
        limits = limits + export.grid_checks
    res = CompileResult(compiled.name, sol, setpoints, limits, metrics, dict(sol.residuals), export=export,
                        view=problem if problem is not compiled.problem else None)
    res.report = build_report(compiled, problem, res, extra)
    return res
