"""The tracking problem and its solution: what every solver takes and returns.

Problem (paper eq. 9), for a model ``(A, B, C)`` and a sampled reference ``xi``::

    min 1/2 int |C x - xi|^2 dt + sum_j mu_j^2/2 int |u^(j)|^2 dt   s.t.  x' = A x + B u
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..constants import DEFAULT_SUPPORT
from ..core.hoist import HoistPlan
from ..core.model import LinearModel, crane3d_view
from ..core.reference import Reference

__all__ = ["TrackingProblem", "Solution"]


@dataclass(frozen=True)
class TrackingProblem:
    """Everything the solve needs: model, sampled reference, weights, stencil."""

    model: LinearModel
    reference: Reference
    mus: tuple[float, ...]
    support: int = DEFAULT_SUPPORT
    #: a crane hoisting while it travels (``crane3d``): the hoist plan ``l(t)``, planned before
    #: the solve, and the 3-D reference (xL, yL, zL); ``model``/``reference`` are then the
    #: horizontal motion's (the time-varying model and the xL, yL columns)
    hoist: HoistPlan | None = None
    reference3: Reference | None = None

    @property
    def m(self) -> int:
        return len(self.mus)

    @property
    def written_model(self) -> LinearModel:
        """The model the written files follow: ``model``, or for crane3d the three-axis view
        (inputs xT, yT, l; states with zL; outputs xL, yL, zL) at the mean rope length."""
        if self.hoist is None:
            return self.model
        p = self.model.params
        lmean = float(np.mean(self.hoist.length(self.reference.t)))
        return crane3d_view(lmean, p["height"], p["mass"], p["damping"], p["gravity"])


@dataclass
class Solution:
    """The optimal trajectory on the grid, with its accuracy figures."""

    t: np.ndarray
    x: np.ndarray  # (n, p) predicted states
    lam: np.ndarray  # (n, p) co-states
    u: np.ndarray  # (n, q) input positions
    du: list[np.ndarray]  # du[k] = k-th derivative of u, (n, q), k = 0..2m
    residuals: dict[str, float] = field(default_factory=dict)
    method: str = "sparse"
    #: why the default method's answer was not taken (the other method's is), or None
    fallback: str | None = None
