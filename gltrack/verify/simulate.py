"""Simulators that drive *written* setpoints through a model, for verification.

Pure math: arrays in, arrays out, no file I/O.

* :class:`~gltrack.core.hermite.SetpointPath` is what a position controller makes of the setpoint stream
  ``(t_k, u_k, u'_k, u''_k)``:

  - ``linear``: positions joined by straight lines (C0). The velocity is constant on each
    sample interval and jumps at the samples, so the acceleration is a train of impulses;
    the pendulum simulators apply those impulses exactly (see :func:`simulate_spherical`).
  - ``cubic``: cubic Hermite through positions and velocities (C1).
  - ``quintic`` (default): quintic Hermite through positions, velocities and accelerations
    (C2, continuous acceleration).  A cubic cannot match position, velocity *and*
    acceleration at both ends of an interval (6 conditions, 4 coefficients); the lowest
    polynomial that uses all three written columns is the quintic.

  Before the first sample the path holds the first position, after the last sample the
  last one (at rest).

* :func:`simulate_linear`: ``x' = A x + B u(t)`` for any spec model, with ``solve_ivp``.
* :func:`simulate_spherical`: the exact spherical pendulum (no small-angle approximation)
  hanging from a pivot that moves in the horizontal plane, for crane models.

Spherical pendulum.  The state is the load position relative to the pivot, ``rho`` (3-D,
``z`` up) and its rate ``w``.  Newton for the load, ``m (a_P + rho'') = -T rho/|rho| + m g_vec
- b (v_P + w)`` (rope tension ``T``, viscous force ``-b v_load`` as in the linear model),
with the rope constraint ``c = (|rho|^2 - l^2)/2 = 0`` imposed through ``c'' + 2 k c' + k^2 c
= 0`` (Baumgarte stabilisation; on the constraint manifold this is the exact constraint
``c'' = 0``, and drift decays instead of growing)::

    f     = g_vec - (b/m)(v_P + w) - a_P
    lam   = (rho.f + w.w + 2 k rho.w + k^2 c) / |rho|^2       (= T / (m l) on the manifold)
    rho'' = f - lam rho

The hanging-down configuration is a regular point of these coordinates (no angles, no
singularity).  An impulsive pivot velocity change ``dv`` (linear interpolation) can only
be transmitted along the rope: the load velocity changes by ``(dv.n) n``, ``n = rho/|rho|``,
so ``w`` changes by ``-(I - n n^T) dv``.

A rope of varying length (a 3-axis path: pivot x, y and the rope length ``l(t)``, the hoist of
``crane3d``): the constraint is ``c = (|rho|^2 - l(t)^2)/2``, so ``c' = rho.w - l l'`` and
``c'' = rho.rho'' + w.w - l'^2 - l l''``, and the multiplier becomes

    lam   = (rho.f + w.w - l'^2 - l l'' + 2 k (rho.w - l l') + k^2 c) / |rho|^2.

The hoist path must be smooth (quintic or cubic interpolation; the linear one's speed steps
would be impulses along the rope).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from ..core.hermite import SetpointPath
from ..core.model import LinearModel
from ..errors import SolveError

__all__ = ["SimResult", "simulate_linear", "simulate_hoist_linear", "simulate_spherical", "tilt_deg_linear",
           "RTOL", "ATOL"]

#: integrator tolerances (relative, absolute): tight, so the simulators' own error is far
#: below any figure they report
RTOL = 1e-10
ATOL = 1e-12




@dataclass
class SimResult:
    """A simulated motion sampled at ``t``.

    ``y`` are the tracked outputs (for cranes the horizontal load position), ``u`` the
    interpolated input (trolley) at ``t``, ``tilt_deg`` the rope's angle from the vertical
    (``None`` for non-crane models).
    """

    t: np.ndarray
    y: np.ndarray
    u: np.ndarray
    tilt_deg: np.ndarray | None = None
    x: np.ndarray | None = None
    extra: dict = field(default_factory=dict)


def tilt_deg_linear(load: np.ndarray, trolley: np.ndarray, length: float) -> np.ndarray:
    """The linear crane's tilt: ``asin(|load - trolley| / l)`` (as ``report.json`` has it)."""
    off = np.linalg.norm(load - trolley, axis=1)
    return np.degrees(np.arcsin(np.minimum(off / length, 1.0)))


def _check(sol, what: str):
    if not sol.success:
        raise SolveError(f"{what} simulation failed: {sol.message}")
    return sol


def simulate_linear(model: LinearModel, path: SetpointPath, x0, t_eval, *, rtol: float = RTOL, atol: float = ATOL) -> SimResult:
    """Integrate ``x' = A x + B u(t)`` from ``x0`` over ``t_eval`` (``solve_ivp``, DOP853).

    Integration runs interval by interval between the breakpoints of ``path`` (the samples),
    so the integrator never steps across a kink of a piecewise polynomial.
    """
    A, B = np.asarray(model.A, dtype=float), np.asarray(model.B, dtype=float)
    t_eval = np.asarray(t_eval, dtype=float)

    def rhs(t, x):
        return A @ x + B @ path(t)[0]

    X = _piecewise_ivp(rhs, np.asarray(x0, dtype=float), t_eval, _chunks(path, t_eval), rtol, atol, "linear-model")
    U = path.sample(t_eval)[0]
    Y = X @ np.asarray(model.C, dtype=float).T
    tilt = None
    if model.kind == "crane2d":
        tilt = tilt_deg_linear(X[:, [0, 2]], U, model.params["length"])
    return SimResult(t_eval, Y, U, tilt, X)


def simulate_hoist_linear(path: SetpointPath, x0, t_eval, *, height: float, mass: float, damping: float = 0.0,
                          gravity: float = 9.81, rtol: float = RTOL, atol: float = ATOL) -> SimResult:
    """The crane3d model driven by a 3-axis path (xT, yT, l): ``xL'' = ((g - l'')/l)(xT - xL)
    - (b/m) xL'``, the same for y, with ``l, l''`` from the path as a controller plays it;
    outputs ``(xL, yL, zL = height - l)``, states ``(xL, vxL, yL, vyL, zL)``."""
    d = damping / mass
    t_eval = np.asarray(t_eval, dtype=float)

    def rhs(t, x):
        p, _, a = path(t)
        w2 = (gravity - (a[2] if path.t0 < t < path.t_end else 0.0)) / p[2]
        return [x[1], w2 * (p[0] - x[0]) - d * x[1], x[3], w2 * (p[1] - x[2]) - d * x[3]]

    X = _piecewise_ivp(rhs, np.asarray(x0, dtype=float)[:4], t_eval, _chunks(path, t_eval), rtol, atol,
                       "linear-model")
    U = path.sample(t_eval)[0]
    z = height - U[:, 2]
    Y = np.column_stack([X[:, 0], X[:, 2], z])
    off = np.linalg.norm(X[:, [0, 2]] - U[:, :2], axis=1)
    tilt = np.degrees(np.arcsin(np.minimum(off / U[:, 2], 1.0)))
    return SimResult(t_eval, Y, U, tilt, np.column_stack([X, z]))


def _chunks(path: SetpointPath, t_eval: np.ndarray) -> np.ndarray:
    """Integration interval ends: the breakpoints of the path, then the end of ``t_eval``.
    The quintic path is C2 at the samples, so its breakpoints are grouped 50 at a time (fewer
    ``solve_ivp`` calls); the linear and cubic paths have a jump in a derivative at every
    sample, and an adaptive integrator stepping across it wastes far more steps than one
    call per interval costs."""
    b = path.breakpoints()[::50 if path.mode == "quintic" else 1]
    ends = np.concatenate([[t_eval[0]], b[(b > t_eval[0]) & (b < t_eval[-1])], [path.t_end], [t_eval[-1]]])
    ends = np.unique(ends[(ends >= t_eval[0]) & (ends <= t_eval[-1])])
    return ends


def _piecewise_ivp(rhs, y0, t_eval, ends, rtol, atol, what, jump=None, max_step=np.inf, rhs_for=None):
    """``solve_ivp`` over consecutive intervals ``ends[i]..ends[i+1]``, recording ``t_eval``;
    ``jump(t, y) -> y`` is applied at every interior end (an impulse); ``rhs_for(a, b)``, if
    given, returns the right-hand side to use on ``[a, b]``."""
    out = np.empty((len(t_eval), len(y0)))
    y = y0.copy()
    idx = 0
    if len(t_eval) and t_eval[0] == ends[0]:
        out[0] = y
        idx = 1
    for i in range(len(ends) - 1):
        a, b = ends[i], ends[i + 1]
        if i > 0 and jump is not None:
            y = jump(a, y)
        j = idx
        while j < len(t_eval) and t_eval[j] <= b + 1e-12 * max(1.0, abs(b)):
            j += 1
        te = t_eval[idx:j]
        te = np.clip(te, a, b)
        if b > a:
            f = rhs_for(a, b) if rhs_for is not None else rhs
            sol = _check(solve_ivp(f, (a, b), y, method="DOP853", rtol=rtol, atol=atol, t_eval=te,
                                   dense_output=False, max_step=max_step), what)
            if j > idx:
                out[idx:j] = sol.y.T
            y = sol.y[:, -1] if sol.t.size and sol.t[-1] == b else _final(f, a, b, y, rtol, atol, what, max_step)
        elif j > idx:
            out[idx:j] = y
        idx = j
    if idx < len(t_eval):
        out[idx:] = y
    return out


def _final(rhs, a, b, y, rtol, atol, what, max_step):
    sol = _check(solve_ivp(rhs, (a, b), y, method="DOP853", rtol=rtol, atol=atol, max_step=max_step), what)
    return sol.y[:, -1]


def simulate_spherical(path: SetpointPath, t_eval, *, length: float, mass: float, damping: float = 0.0,
                       gravity: float = 9.81, rho0=None, w0=None, baumgarte: float | None = None,
                       rtol: float = RTOL, atol: float = ATOL) -> SimResult:
    """The exact spherical pendulum below a pivot moving along ``path`` (2 axes: x, y).

    Starts hanging at rest below the pivot unless ``rho0`` / ``w0`` (relative position and
    velocity of the load, 3-D, z up) are given.  Returns the horizontal load position as
    ``y``, the pivot as ``u``, the tilt, and in ``extra``: ``z`` (load height relative to the
    pivot), ``rho``/``w`` (the relative state) and ``constraint_max`` (max | |rho| - l |).
    """
    if path.q not in (2, 3):
        raise ValueError("the spherical pendulum needs a 2-axis pivot path (x, y), or 3 axes (x, y, rope length)")
    hoist = path.q == 3
    if hoist and path.mode == "linear":
        raise ValueError("a varying rope length needs a smooth path (quintic or cubic), not linear")
    if hoist:
        length = float(path.pos[0, 2])
    l, g, bm = float(length), float(gravity), float(damping) / float(mass)
    kappa = 4.0 * math.sqrt(g / l) if baumgarte is None else float(baumgarte)
    k2 = kappa * kappa
    l2 = l * l
    t_eval = np.asarray(t_eval, dtype=float)
    rho0 = np.array([0.0, 0.0, -l]) if rho0 is None else np.asarray(rho0, dtype=float)
    w0 = np.zeros(3) if w0 is None else np.asarray(w0, dtype=float)
    linear = path.mode == "linear"

    def make_rhs(pivot):
        def rhs(t, s):
            rx, ry, rz, wx, wy, wz = s
            vpx, vpy, apx, apy = pivot(t)
            fx = -bm * (vpx + wx) - apx
            fy = -bm * (vpy + wy) - apy
            fz = -g - bm * wz
            r2 = rx * rx + ry * ry + rz * rz
            rw = rx * wx + ry * wy + rz * wz
            lam = (rx * fx + ry * fy + rz * fz + wx * wx + wy * wy + wz * wz + 2 * kappa * rw
                   + k2 * 0.5 * (r2 - l2)) / r2
            return [wx, wy, wz, fx - lam * rx, fy - lam * ry, fz - lam * rz]

        def rhs_hoist(t, s):
            rx, ry, rz, wx, wy, wz = s
            vpx, vpy, apx, apy, lt, vl, al = pivot(t)
            fx = -bm * (vpx + wx) - apx
            fy = -bm * (vpy + wy) - apy
            fz = -g - bm * wz
            r2 = rx * rx + ry * ry + rz * rz
            rw = rx * wx + ry * wy + rz * wz
            lam = (rx * fx + ry * fy + rz * fz + wx * wx + wy * wy + wz * wz - vl * vl - lt * al
                   + 2 * kappa * (rw - lt * vl) + k2 * 0.5 * (r2 - lt * lt)) / r2
            return [wx, wy, wz, fx - lam * rx, fy - lam * ry, fz - lam * rz]
        return rhs_hoist if hoist else rhs

    def smooth_pivot(t):
        if hoist:
            p, v, a = path(t)
            if t <= path.t0 or t >= path.t_end:
                return 0.0, 0.0, 0.0, 0.0, float(p[2]), 0.0, 0.0
            return float(v[0]), float(v[1]), float(a[0]), float(a[1]), float(p[2]), float(v[2]), float(a[2])
        if t <= path.t0 or t >= path.t_end:
            return 0.0, 0.0, 0.0, 0.0
        _, v, a = path(t)
        return float(v[0]), float(v[1]), float(a[0]), float(a[1])

    def rhs_for(a, b):
        # on one sample interval use that interval's polynomial up to both ends: at the end
        # the next interval's acceleration (cubic) or velocity (linear) may differ, and an
        # integrator that sees it there keeps rejecting steps
        k = path.segment_index(a, b)
        if k is None:
            return rhs
        if linear:  # constant pivot velocity on the interval, no acceleration (impulses apart)
            _, v, _ = path.segment(k, 0.5 * (a + b))
            vx, vy = float(v[0]), float(v[1])
            return make_rhs(lambda t: (vx, vy, 0.0, 0.0))

        def pivot(t):
            p, v, acc = path.segment(k, t)
            if hoist:
                return (float(v[0]), float(v[1]), float(acc[0]), float(acc[1]), float(p[2]), float(v[2]),
                        float(acc[2]))
            return float(v[0]), float(v[1]), float(acc[0]), float(acc[1])
        return make_rhs(pivot)

    rhs = make_rhs(smooth_pivot)

    if linear:
        # interval by interval: the pivot moves at constant velocity in between, and every
        # sample carries an impulse that only the rope direction transmits
        ends = np.unique(np.concatenate([[t_eval[0]], path.breakpoints(), [t_eval[-1]]]))
        ends = ends[(ends >= t_eval[0]) & (ends <= t_eval[-1])]
        jt, jv = path.velocity_jumps()
        jumps = {round(float(t), 12): dv for t, dv in zip(jt, jv)}

        def jump(t, s):
            dv = jumps.get(round(float(t), 12))
            if dv is None:
                return s
            rho = s[:3]
            nvec = rho / np.linalg.norm(rho)
            d3 = np.array([dv[0], dv[1], 0.0])
            s = s.copy()
            s[3:] += -(d3 - nvec * (nvec @ d3))
            return s

        y0 = np.concatenate([rho0, w0])
        if t_eval[0] >= path.t0 and round(float(t_eval[0]), 12) in jumps:
            y0 = jump(t_eval[0], y0)
        S = _piecewise_ivp(rhs, y0, t_eval, ends, rtol, atol, "spherical-pendulum", jump=jump,
                           rhs_for=rhs_for)
    else:
        # one interval per sample: even the quintic path has a jump in its jerk at every sample,
        # so the right-hand side has a kink there that an 8th-order step across it trips over
        ends = np.unique(np.concatenate([[t_eval[0]], path.breakpoints(), [t_eval[-1]]]))
        ends = ends[(ends >= t_eval[0]) & (ends <= t_eval[-1])]
        S = _piecewise_ivp(rhs, np.concatenate([rho0, w0]), t_eval, ends, rtol, atol, "spherical-pendulum",
                           rhs_for=rhs_for)
    rho, w = S[:, :3], S[:, 3:]
    P = path.sample(t_eval)[0]
    lt = np.full(len(t_eval), l)
    if hoist:
        lt = P[:, 2]
        P = P[:, :2]
    load = P + rho[:, :2]
    r = np.linalg.norm(rho, axis=1)
    tilt = np.degrees(np.arccos(np.clip(-rho[:, 2] / r, -1.0, 1.0)))
    extra = {"z": rho[:, 2], "rho": rho, "w": w, "constraint_max": float(np.abs(r - lt).max()), "length": lt}
    return SimResult(t_eval, load, P, tilt, None, extra)


def pendulum_energy(res: SimResult, *, length: float, mass: float, gravity: float = 9.81,
                    pivot_velocity=None) -> np.ndarray:
    """Kinetic + potential energy of the load (J) along a :func:`simulate_spherical` result."""
    w = res.extra["w"].copy()
    if pivot_velocity is not None:
        w[:, :2] += pivot_velocity
    return 0.5 * mass * np.sum(w * w, axis=1) + mass * gravity * res.extra["z"]
