"""What compiling one spec gives: the solution, the setpoints per axis, the limit checks,
the metrics and the report."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..export.pipeline import ExportResult
from ..gls.problem import Solution, TrackingProblem
from ..limits.checks import LimitCheck

__all__ = ["CompileResult"]


@dataclass
class CompileResult:
    name: str
    solution: Solution
    setpoints: dict[str, np.ndarray]  # axis -> (n, 4): position, velocity, acceleration, jerk
    limits: list[LimitCheck]
    metrics: dict[str, float]
    residuals: dict[str, float]
    report: dict = field(default_factory=dict)
    export: ExportResult | None = None  # with an export block
    #: the problem as written (crane3d: the three axes xT, yT, l), where it is not compiled.problem
    view: TrackingProblem | None = None

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.limits)
