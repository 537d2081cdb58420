"""Resampling the grid solution to a controller cycle.

The solve gives, at every grid sample ``t_i = i dt``, the input position ``u_i`` and its
derivatives ``u'_i = (D_1 u)_i``, ``u''_i = (D_2 u)_i``.  Between samples gltrack uses the
piecewise *quintic Hermite* interpolant that matches position, velocity and acceleration at
both ends of every interval.  It is C² in time, its value and first two derivatives at the
grid samples are exactly the solved ones, and the resampled velocities and accelerations
are the derivatives of the resampled positions (consistent by construction: a controller
that differentiates the position stream reads the written velocity and acceleration).

The controller stream is ``t_k = k · cycle`` from the integer ``k`` (no accumulated float
drift).  The first sample is the first grid sample.  If the horizon ``(n - 1) dt`` is a
multiple of the cycle the last sample is the last grid sample; otherwise the final dwell
(the end is a rest state) is extended to the next multiple of the cycle, holding the final
position at zero velocity and acceleration, and :attr:`Stream.extended` says by how much.

The jerk of the stream is the third derivative of the quintic (piecewise quadratic, what
the controller actually plays between grid samples); at samples that fall on the grid it is
the solved ``(D_3 u)_i``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.hermite import quintic_coefficients

__all__ = ["Stream", "resample", "grid_stream", "quintic_hermite", "on_grid_tolerance"]

#: |k·cycle/dt − round(...)| below which a stream sample is taken to be a grid sample
on_grid_tolerance = 1e-7


@dataclass
class Stream:
    """Setpoints on the controller cycle, in SI units, ``(N, q)`` per quantity."""

    k: np.ndarray  # (N,) int64 sample index
    t: np.ndarray  # (N,) s, k * cycle rounded to 1e-12
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    cycle: float
    grid_dt: float
    #: seconds by which the final dwell was extended to reach a multiple of the cycle
    extended: float = 0.0
    #: False when the stream is the grid itself (cycle == dt)
    resampled: bool = False

    @property
    def n(self) -> int:
        return len(self.k)

    def derivs(self) -> dict[str, np.ndarray]:
        return {"velocity": self.velocity, "acceleration": self.acceleration, "jerk": self.jerk}


def stream_times(k: np.ndarray, cycle: float) -> np.ndarray:
    """``t_k = k · cycle`` rounded to 1e-12 s (0.012 reads 0.012, not 0.012000000000000002)."""
    return np.round(np.asarray(k, dtype=np.int64) * cycle, 12)


def quintic_hermite(p0, v0, a0, p1, v1, a1, h: float, tau: np.ndarray, orders=(0, 1, 2, 3)):
    """Evaluate the quintic matching ``(p, v, a)`` at both ends of an interval of length
    ``h`` at local coordinates ``tau in [0, 1]`` (arrays broadcast: ``tau (N, 1)``, ends
    ``(N, q)``).  Returns the requested time derivatives, in the order asked."""
    c = quintic_coefficients(p0, v0 * h, a0 * h * h, p1, v1 * h, a1 * h * h)
    out = []
    for o in orders:
        acc = np.zeros(np.broadcast_shapes(np.shape(tau), np.shape(p0)))
        # Horner on the o-th derivative of sum c_j tau^j
        for j in range(5, o - 1, -1):
            fac = 1.0
            for i in range(o):
                fac *= j - i
            acc = acc * tau + fac * c[j]
        out.append(acc / h**o)
    return out


def grid_stream(t: np.ndarray, du: list[np.ndarray], dt: float) -> Stream:
    """The grid solution itself as a stream (no resampling)."""
    n = len(t)
    k = np.arange(n, dtype=np.int64)
    jerk = du[3] if len(du) > 3 else np.zeros_like(du[0])
    return Stream(k, stream_times(k, dt), du[0], du[1], du[2], jerk, float(dt), float(dt), 0.0, False)


def same_period(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-12 * max(abs(a), abs(b))


def resample(du: list[np.ndarray], dt: float, cycle: float) -> Stream:
    """Resample ``du = [u, u', u'', u''' ...]`` (each ``(n, q)`` on ``t_i = i dt``) to
    ``t_k = k · cycle``; see the module docstring."""
    u, v, a = (np.asarray(du[i], dtype=float) for i in range(3))
    j3 = np.asarray(du[3], dtype=float) if len(du) > 3 else np.zeros_like(u)
    n, q = u.shape
    t_grid = np.arange(n) * dt
    if same_period(cycle, dt):
        return grid_stream(t_grid, [u, v, a, j3], dt)
    horizon = (n - 1) * dt
    ratio = horizon / cycle
    last = int(round(ratio))
    extended = 0.0
    if abs(ratio - last) > on_grid_tolerance:
        last = int(np.ceil(ratio))
        extended = float(np.round(last * cycle - horizon, 12))
    k = np.arange(last + 1, dtype=np.int64)
    s = k * (cycle / dt)  # position in grid intervals
    i = np.floor(s + on_grid_tolerance).astype(np.int64)
    on_grid = np.abs(s - np.round(s)) <= on_grid_tolerance
    beyond = i >= n - 1
    i = np.minimum(i, n - 2)
    tau = np.clip(s - i, 0.0, 1.0)[:, None]
    P, V, A, J = quintic_hermite(u[i], v[i], a[i], u[i + 1], v[i + 1], a[i + 1], dt, tau)
    # samples on the grid: the solved values exactly
    g = np.round(s[on_grid]).astype(np.int64)
    inside = g <= n - 1
    idx = np.flatnonzero(on_grid)[inside]
    g = g[inside]
    P[idx], V[idx], A[idx], J[idx] = u[g], v[g], a[g], j3[g]
    # past the horizon: the final rest state
    rest = beyond & ~np.isin(np.arange(len(k)), idx)
    if rest.any():
        P[rest] = u[-1]
        V[rest] = 0.0
        A[rest] = 0.0
        J[rest] = 0.0
    return Stream(k, stream_times(k, cycle), P, V, A, J, float(cycle), float(dt), extended, True)
