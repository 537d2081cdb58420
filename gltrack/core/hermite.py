"""Interpolation of sampled setpoints: the quintic Hermite (the one polynomial matching
position, velocity and acceleration at both ends of an interval, C² in time), shared by the
controller-stream resampler (:mod:`gltrack.export.resample`) and :class:`SetpointPath`, the
continuous setpoints the simulators and the output-folder reader evaluate."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["quintic_coefficients", "SetpointPath", "INTERPOLATIONS"]


def quintic_coefficients(p0, V0, A0, p1, V1, A1) -> list[np.ndarray]:
    """Coefficients ``c_0 .. c_5`` of ``p(s) = sum c_j s^j`` on the local coordinate
    ``s = (t - t_0) / h in [0, 1]`` with ``p(0) = p0, p(1) = p1`` and the end velocities and
    accelerations given in local units: ``V = h v``, ``A = h^2 a`` (arrays broadcast)."""
    c2 = 0.5 * A0
    P = p1 - p0 - V0 - c2
    Vd = V1 - V0 - A0
    Ad = A1 - A0
    return [p0, V0, c2, 10 * P - 4 * Vd + 0.5 * Ad, -15 * P + 7 * Vd - Ad, 6 * P - 3 * Vd + 0.5 * Ad]


INTERPOLATIONS = ("linear", "cubic", "quintic")


class SetpointPath:
    """Piecewise-polynomial interpolation of sampled setpoints on ``t_k = t0 + k dt``.

    ``pos, vel, acc`` are ``(n, q)``.  Call with a scalar ``t`` for ``(p, v, a)``, each
    ``(q,)``; :meth:`sample` evaluates many times at once.  With ``mode='linear'`` the
    acceleration returned is 0 (its impulses at the samples are :meth:`velocity_jumps`).
    """

    def __init__(self, dt: float, pos, vel=None, acc=None, mode: str = "quintic", t0: float = 0.0):
        if mode not in INTERPOLATIONS:
            raise ValueError(f"interpolation must be one of {', '.join(INTERPOLATIONS)}, got {mode!r}")
        pos = np.asarray(pos, dtype=float)
        if pos.ndim == 1:  # one axis given as a plain sequence
            pos = pos[:, None]
        n, q = pos.shape
        if n < 2:
            raise ValueError("a setpoint path needs at least 2 samples")
        h = float(dt)
        vel = np.zeros_like(pos) if vel is None else np.asarray(vel, dtype=float).reshape(n, q)
        acc = np.zeros_like(pos) if acc is None else np.asarray(acc, dtype=float).reshape(n, q)
        self.mode, self.dt, self.t0, self.n, self.q = mode, h, float(t0), n, q
        self.pos, self.vel, self.acc = pos, vel, acc
        p0, p1 = pos[:-1], pos[1:]
        if mode == "linear":
            c = np.stack([p0, p1 - p0], axis=1)
        elif mode == "cubic":
            v0, v1 = h * vel[:-1], h * vel[1:]
            c = np.stack([p0, v0, 3 * (p1 - p0) - 2 * v0 - v1, 2 * (p0 - p1) + v0 + v1], axis=1)
        else:
            c = np.stack(quintic_coefficients(p0, h * vel[:-1], h * h * acc[:-1], p1, h * vel[1:],
                                              h * h * acc[1:]), axis=1)
        self.coef = c  # (n-1, deg+1, q), polynomial in s = (t - t_k)/dt
        deg = c.shape[1] - 1
        j = np.arange(deg + 1, dtype=float)
        self._dcoef = (c[:, 1:] * j[1:, None]) / h
        self._ddcoef = (c[:, 2:] * (j[2:] * (j[2:] - 1))[:, None]) / (h * h) if deg >= 2 else None
        self._pows = np.arange(deg + 1, dtype=float)
        self.t_end = self.t0 + (n - 1) * h
        self.start = pos[0].copy()
        self.end = pos[-1].copy()

    # -- evaluation -------------------------------------------------------------------------
    def _locate(self, t):
        u = (np.asarray(t, dtype=float) - self.t0) / self.dt
        k = np.clip(np.floor(u).astype(int), 0, self.n - 2)
        return k, u - k

    def __call__(self, t: float):
        t = float(t)
        if t <= self.t0 or t >= self.t_end:
            z = np.zeros(self.q)
            return (self.start if t <= self.t0 else self.end).copy(), z, z.copy()
        k = min(int(math.floor((t - self.t0) / self.dt)), self.n - 2)
        return self.segment(k, t)

    def segment(self, k: int, t: float):
        """``(p, v, a)`` of the polynomial of interval ``k`` at ``t`` (also at its ends, where
        the neighbouring interval may have a different acceleration or velocity)."""
        s = (t - self.t0) / self.dt - k
        sp = s ** self._pows  # 1, s, s^2, ...
        c = self.coef[k]
        d = c.shape[0]
        p = sp[:d] @ c
        v = sp[:d - 1] @ self._dcoef[k]
        a = sp[:d - 2] @ self._ddcoef[k] if self._ddcoef is not None else np.zeros(self.q)
        return p, v, a

    def segment_index(self, a: float, b: float) -> int | None:
        """The interval holding ``[a, b]``, or None if it spans a sample or lies outside."""
        if a < self.t0 or b > self.t_end:
            return None
        k = int(np.clip(np.floor(((a + b) / 2 - self.t0) / self.dt), 0, self.n - 2))
        lo, hi = self.t0 + k * self.dt, self.t0 + (k + 1) * self.dt
        tol = 1e-9 * self.dt
        return k if (a >= lo - tol and b <= hi + tol) else None

    def sample(self, ts):
        """``(p, v, a)`` at many times, each ``(len(ts), q)``."""
        ts = np.asarray(ts, dtype=float)
        k, s = self._locate(ts)
        P = _horner_many(self.coef[k], s)
        V = _horner_many(self._dcoef[k], s)
        Acc = _horner_many(self._ddcoef[k], s) if self._ddcoef is not None else np.zeros_like(P)
        before, after = ts <= self.t0, ts >= self.t_end
        P[before], P[after] = self.start, self.end
        V[before | after] = 0.0
        Acc[before | after] = 0.0
        return P, V, Acc

    def velocity_jumps(self) -> tuple[np.ndarray, np.ndarray]:
        """Times and sizes ``(m,), (m, q)`` of the velocity jumps (only in ``linear`` mode):
        at each sample the slope of the next interval minus that of the previous one (the
        path is at rest before the first and after the last sample)."""
        if self.mode != "linear":
            return np.zeros(0), np.zeros((0, self.q))
        slopes = np.diff(self.pos, axis=0) / self.dt
        slopes = np.vstack([np.zeros((1, self.q)), slopes, np.zeros((1, self.q))])
        return self.t0 + np.arange(self.n) * self.dt, np.diff(slopes, axis=0)

    def breakpoints(self) -> np.ndarray:
        return self.t0 + np.arange(self.n) * self.dt


def _horner_many(c: np.ndarray, s: np.ndarray) -> np.ndarray:
    out = c[:, -1].copy()
    for j in range(c.shape[1] - 2, -1, -1):
        out = out * s[:, None] + c[:, j]
    return out
