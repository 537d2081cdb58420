"""Input shapers (ZV, ZVD): the industrial anti-sway baseline to compare GLS against.

A shaper is a train of impulses ``(A_i, t_i)`` with ``sum A_i = 1``; the shaped command is
``u(t) = sum_i A_i xi(t - t_i)``.  For a mode of natural frequency ``w`` and damping ratio
``z`` (``K = exp(-z pi / sqrt(1 - z^2))``, damped half period ``T/2 = pi / (w sqrt(1 - z^2))``):

* ZV:  ``A = [1, K] / (1 + K)`` at ``t = [0, T/2]``: no residual vibration at the design
  frequency (Singhose et al. 1995);
* ZVD: ``A = [1, 2K, K^2] / (1 + K)^2`` at ``t = [0, T/2, T]``: also zero derivative of the
  residual vibration with respect to the frequency, so more robust to modelling errors, at
  twice the delay.

For an undamped mode at the frequency ratio ``r = w_true / w_design`` the residual vibration
relative to the unshaped command is ``|cos(pi r / 2)|`` (ZV) and ``cos(pi r / 2)^2`` (ZVD),
whatever the command.

Used as a crane baseline the reference path of the *load* is shaped and sent directly as the
trolley command (no model inversion), which is how input shaping is used on cranes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..constants import SHAPERS

__all__ = ["Shaper", "design", "shape_samples", "crane_mode", "SHAPERS"]


@dataclass(frozen=True)
class Shaper:
    kind: str
    amplitudes: tuple[float, ...]
    times: tuple[float, ...]
    frequency: float  # rad/s (undamped natural frequency of the design)
    damping_ratio: float

    @property
    def duration(self) -> float:
        return self.times[-1]

    def as_dict(self) -> dict:
        return {"kind": self.kind, "amplitudes": list(self.amplitudes), "times": list(self.times),
                "frequency_rad_s": self.frequency, "frequency_hz": self.frequency / (2 * math.pi),
                "damping_ratio": self.damping_ratio, "delay_s": self.duration}

    def residual_ratio(self, w: float, z: float = 0.0) -> float:
        """Residual vibration of a mode ``(w, z)`` relative to the unshaped command:
        ``|sum_i A_i exp((z w + i w_d) t_i)| / exp(z w t_N)`` (the standard percentage
        vibration, e.g. Singhose et al.)."""
        wd = w * math.sqrt(max(0.0, 1 - z * z))
        tn = self.times[-1]
        s = sum(a * np.exp(z * w * (t - tn)) * np.exp(1j * wd * t) for a, t in zip(self.amplitudes, self.times))
        return float(abs(s))


def design(kind: str, frequency: float, damping_ratio: float = 0.0) -> Shaper:
    """ZV or ZVD shaper for the mode ``frequency`` (rad/s, undamped) and ``damping_ratio``."""
    kind = kind.lower()
    if kind not in SHAPERS:
        raise ValueError(f"unknown shaper {kind!r} (expected one of {', '.join(SHAPERS)})")
    if not frequency > 0:
        raise ValueError("the shaper's design frequency must be > 0")
    z = float(damping_ratio)
    if not 0 <= z < 1:
        raise ValueError(f"input shaping needs an oscillatory mode (damping ratio < 1), got {z:.3g}")
    K = math.exp(-z * math.pi / math.sqrt(1 - z * z))
    half = math.pi / (frequency * math.sqrt(1 - z * z))
    if kind == "zv":
        amps = (1 / (1 + K), K / (1 + K))
        times = (0.0, half)
    else:
        d = (1 + K) ** 2
        amps = (1 / d, 2 * K / d, K * K / d)
        times = (0.0, half, 2 * half)
    return Shaper(kind, amps, times, float(frequency), z)


def crane_mode(length: float, mass: float, damping: float = 0.0, gravity: float = 9.81) -> tuple[float, float]:
    """Natural frequency (rad/s) and damping ratio of the linear crane, eq. (2):
    ``x'' + (b/m) x' + (g/l) x = (g/l) u``."""
    w = math.sqrt(gravity / length)
    return w, damping / mass / (2 * w)


def shape_samples(shaper: Shaper, times: np.ndarray, waypoints: np.ndarray, dt: float,
                  t_end: float) -> tuple[np.ndarray, np.ndarray]:
    """The shaped piecewise-linear path ``sum A_i xi(t - t_i)`` sampled on ``k dt`` until the
    command is at rest (``t_end + duration``).  ``xi`` passes ``waypoints (m, r)`` at
    ``times (m,)`` and holds its ends.  Returns ``t (n,)`` and the command ``(n, r)``."""
    n = int(math.ceil((t_end + shaper.duration) / dt - 1e-9)) + 1
    t = np.arange(n) * dt
    W = np.asarray(waypoints, dtype=float)
    out = np.zeros((n, W.shape[1]))
    for a, ti in zip(shaper.amplitudes, shaper.times):
        for j in range(W.shape[1]):
            out[:, j] += a * np.interp(t - ti, times, W[:, j])
    return t, out
