"""The hoist plan of a crane whose rope length changes: ``l(t)`` from the z waypoints.

The load height reference is piecewise linear in time (``zL = height - l``), so the rope
length reference ``l_ref(t) = l_0 + sum_j v_j (t - t_j)_+`` has a step in speed at every
kink ``t_j``.  The hoist has no swing of its own, but its acceleration ``l''`` enters the
horizontal dynamics (``xL'' = ((g - l'')/l)(xT - xL)``), so a step in speed (an impulse in
``l''``) is not acceptable.  Each kink is blended with the triweight kernel

    K_h(tau) = 35 / (32 h) (1 - (tau/h)^2)^3,  |tau| < h,

i.e. ``l = l_ref * K_h`` locally: ``l(t) = l_0 + sum_j v_j h_j F2((t - t_j)/h_j)`` with
``F2`` the second primitive of the unit kernel.  The plan is a closed-form function of
``t`` (any grid, any derivative), C4 (``l''`` is C2), equal to the reference outside the
blends, and never leaves the range of the reference (a convolution with a positive kernel).
Peak speed is the reference's; peak acceleration ``|v_j| 35/(32 h_j)`` and peak jerk
``|v_j| max|K'| / h_j^2`` at an isolated blend, so ``h_j`` is chosen as the smallest
half-width meeting the hoist's acceleration and jerk limits (and at least the requested
blend), clipped to the time before the first and after the last kink (the plan starts and
ends at rest within the horizon).  Overlapping blends superpose; the limits are checked on
the sampled plan by the caller.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import Polynomial

__all__ = ["HoistPlan", "blend_plan", "KERNEL_PEAK", "KERNEL_SLOPE_PEAK"]

#: the unit triweight kernel k(s) = 35/32 (1 - s^2)^3 on [-1, 1]
_K = Polynomial([35 / 32, 0, -3 * 35 / 32, 0, 3 * 35 / 32, 0, -35 / 32])
_F1 = _K.integ(lbnd=-1)  # int_{-1}^s k
_F2 = _F1.integ(lbnd=-1)  # int_{-1}^s F1
_DK = _K.deriv()
_DDK = _DK.deriv()
#: max k = k(0)
KERNEL_PEAK = 35 / 32
#: max |k'| (at s = 1/sqrt(5))
KERNEL_SLOPE_PEAK = float(abs(_DK(1 / np.sqrt(5))))


@dataclass(frozen=True)
class HoistPlan:
    """``l(t) = l0 + sum_j jumps_j R_j(t - kink_times_j)`` with ``R_j`` the blended ramp of
    half-width ``widths_j`` (s); ``jumps`` are the steps of the reference speed (m/s)."""

    l0: float
    kink_times: np.ndarray
    jumps: np.ndarray
    widths: np.ndarray

    def derivatives(self, t: np.ndarray, count: int = 5) -> list[np.ndarray]:
        """``[l, l', l'', ...]`` (``count`` of them) at the times ``t``."""
        t = np.asarray(t, dtype=float)
        out = [np.full(t.shape, float(self.l0))] + [np.zeros(t.shape) for _ in range(count - 1)]
        for tj, vj, h in zip(self.kink_times, self.jumps, self.widths):
            if vj == 0.0:
                continue
            tau = t - tj
            s = np.clip(tau / h, -1.0, 1.0)
            inside = np.abs(tau) < h
            after = tau >= h
            ramp = np.where(after, tau, np.where(inside, h * _F2(s), 0.0))
            parts = [ramp, np.where(after, 1.0, np.where(inside, _F1(s), 0.0))]
            for order in range(2, count):
                poly = _K.deriv(order - 2) if order > 2 else _K
                parts.append(np.where(inside, poly(s) / h ** (order - 1), 0.0))
            for k in range(count):
                out[k] += vj * parts[k]
        return out

    def length(self, t: np.ndarray) -> np.ndarray:
        return self.derivatives(t, 1)[0]


def blend_plan(t_kinks: np.ndarray, jumps: np.ndarray, l0: float, horizon: float, blend: float,
               acceleration: float | None = None, jerk: float | None = None) -> HoistPlan:
    """The hoist plan of the piecewise-linear rope-length reference ``l0 + sum_j jumps_j
    (t - t_kinks_j)_+`` on ``[0, horizon]`` (see the module docstring): each kink blended over
    ``+- h_j`` with ``h_j = max(blend, h_acc, h_jerk)`` clipped to stay inside the horizon."""
    t_kinks = np.asarray(t_kinks, dtype=float)
    jumps = np.asarray(jumps, dtype=float)
    a = np.abs(jumps)
    h = np.full(len(t_kinks), float(blend))
    if acceleration is not None and acceleration > 0:
        h = np.maximum(h, KERNEL_PEAK * a / acceleration)
    if jerk is not None and jerk > 0:
        h = np.maximum(h, np.sqrt(KERNEL_SLOPE_PEAK * a / jerk))
    room = np.minimum(t_kinks, horizon - t_kinks)
    h = np.minimum(h, np.maximum(room, 1e-12))
    keep = a > 0
    return HoistPlan(float(l0), t_kinks[keep], jumps[keep], h[keep])
