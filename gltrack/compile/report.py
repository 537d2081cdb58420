"""``report.json``: the one place that writes it (the compile result, the weights the search
found or the hard-limit QP's verdict, and the export block's stream)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from .._version import __version__
from ..export.pipeline import export_report
from ..gls.problem import TrackingProblem

if TYPE_CHECKING:
    from ..spec.build import CompiledSpec
    from .result import CompileResult

__all__ = ["build_report"]


def build_report(compiled: CompiledSpec, problem: TrackingProblem, res: CompileResult, extra: dict) -> dict:
    """The report of ``res``, solved as ``problem`` (the weights chosen); ``extra`` holds the
    entries of the weights search or the hard-limit solve (:func:`~gltrack.limits.solve.solve_for_limits`)."""
    sol = res.solution
    mus = problem.mus
    weights = {"mu1": mus[0], "mu2": mus[1]}
    if len(mus) > 2:
        weights["mu3"] = mus[2]
    report = {
        "ok": res.ok,
        "spec": compiled.name,
        "spec_file": compiled.source.replace("\\", "/").split("/")[-1],
        "spec_sha256": compiled.sha256,
        "gltrack_version": __version__,
        "model": problem.model.kind,
        "inputs": list(problem.model.inputs),
        "outputs": list(problem.model.outputs),
        "states": list(problem.model.states),
        "n": int(problem.reference.n),
        "dt": problem.reference.dt,
        "duration": float(sol.t[-1]),
        "weights": weights,
        "solver": {"method": sol.method, "support": problem.support,
                   **({"fallback": sol.fallback} if sol.fallback else {})},
        "metrics": res.metrics,
        "limits": [c.as_dict() for c in res.limits],
        "violations": [c.as_dict() for c in res.limits if not c.ok],
        "residuals": {k: (v if math.isfinite(v) else None) for k, v in sorted(res.residuals.items())},
    }
    report.update(extra)
    if res.export is not None:
        report["export"] = export_report(res.export, problem.model.inputs)
    return report
