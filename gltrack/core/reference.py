"""Reference paths: straight segments at constant speed, dwelling at rest at both ends."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Reference", "sample_path", "path_duration", "whole_ns"]


@dataclass(frozen=True)
class Reference:
    """A sampled reference ``xi`` of shape ``(n, r)`` at ``t_k = k * dt``."""

    t: np.ndarray
    xi: np.ndarray
    dt: float
    #: times at which the reference passes each waypoint (s), shape (m,)
    waypoint_times: np.ndarray
    #: the kinks of the continuous path: times (s), shape (k,), and the jump of the
    #: reference velocity at each, shape (k, r).  ``xi(t) = xi(0) + sum_j jump_j (t - t_j)_+``
    kink_times: np.ndarray | None = None
    kink_jumps: np.ndarray | None = None

    @property
    def n(self) -> int:
        return len(self.t)


def _segment_times(waypoints: np.ndarray, speeds: np.ndarray) -> np.ndarray:
    lengths = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    return lengths / speeds


def path_duration(waypoints, speeds, dwell) -> float:
    """Total duration (s): dwell at the start, the segments, dwell at the end."""
    w = np.asarray(waypoints, dtype=float)
    return float(dwell[0] + _segment_times(w, np.broadcast_to(speeds, (len(w) - 1,))).sum() + dwell[1])


def sample_path(waypoints, speeds, dwell, dt: float, n: int | None = None) -> Reference:
    """Sample the piecewise-linear path.

    ``waypoints (m, r)``, ``speeds`` one per segment (m/s along the segment) or a scalar,
    ``dwell = (start, end)`` seconds at rest.  The grid is ``t_k = k dt`` with the last
    sample the first one at or after the end of the final dwell, so the path ends at rest
    for at least ``dwell[1]``.  ``n`` overrides the number of samples (a longer final
    dwell), e.g. to put a refined grid on the same horizon.
    """
    w = np.asarray(waypoints, dtype=float)
    v = np.broadcast_to(np.asarray(speeds, dtype=float), (len(w) - 1,))
    seg = _segment_times(w, v)
    tw = dwell[0] + np.concatenate([[0.0], np.cumsum(seg)])
    total = tw[-1] + dwell[1]
    if n is None:
        n = int(np.ceil(total / dt - 1e-9)) + 1
    t = np.arange(n) * dt
    xi = np.empty((n, w.shape[1]))
    for j in range(w.shape[1]):
        xi[:, j] = np.interp(t, tw, w[:, j])
    vel = np.diff(w, axis=0) / np.where(seg > 0, seg, np.inf)[:, None]
    vel = np.vstack([np.zeros((1, w.shape[1])), vel, np.zeros((1, w.shape[1]))])
    jumps = np.diff(vel, axis=0)
    return Reference(t, xi, float(dt), tw, tw.copy(), jumps)


def whole_ns(seconds: float) -> int | None:
    """``seconds`` as a whole number of nanoseconds (a ROS 2 duration), or None if it is not one."""
    ns = round(seconds * 1e9)
    return int(ns) if abs(seconds * 1e9 - ns) <= max(1e-6, 1e-12 * ns) and ns > 0 else None
