"""The measurement behind ``weights: auto``'s grid spacing (constants.TAU_GRID_RATIO).

Dense scans (ratio 1.01 in tau, mu1 = tau, mu2 = tau**2) of the peak velocity, acceleration
and jerk on three cranes, then a replay of the search (log grid from the bottom, coarse where
every limit is exceeded 1000-fold, golden-section look into valleys below 3x the limit,
bisection) for random limits on each table: how often does the grid miss a feasible tau more
than 5 % below the first feasible one of the dense scan?

    PYTHONPATH=. python bench/auto_grid.py            # about 10 min on one core

Measured (2026-12-15, before the default solver's acceptance fix; refused solves skipped),
share of 2000 random limit draws per case where the grid misses:

    grid ratio                     1.1        1.2        1.5
    hoist 2.5 m, vel/acc           1.2 %      1.8 %      4.2 %
    hoist, with jerk limits        1.2 %      5.2 %      42 %
    trolley 25 m, vel/acc          0.4 %      4.2 %      5.8 %
    trolley, with jerk limits      0.3 %      5.1 %      58 %
    paper crane, vel/acc           18.6 %     10.7 %     19.1 %   (0.0 / 0.1 / 0.2 % below tau = 0.47 s)

The misses are limits within a fraction of a percent of a local minimum of a peak curve
(feasible islands narrower than the grid); on the paper's crane nearly all are isolated
accepted solves among refused ones above tau = 0.47 s, which a dense scan hits and a grid
skips (the acceptance fix removes those refusals).
"""

from __future__ import annotations

import sys
from dataclasses import replace

import numpy as np

from gltrack.core.model import crane2d
from gltrack.core.reference import sample_path
from gltrack.errors import SolveError
from gltrack.gls.driver import accept, solve
from gltrack.gls.problem import TrackingProblem

CASES = {
    "paper": (1.316, 0.419, [[0, 0], [0.3, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]], [0.25, 0.2, 0.25, 0.2], 0.01, 1.5),
    "hoist2.5": (2.5, 50, [[0, 0], [3, 0], [3, 2]], 0.5, 0.01, 2.0),
    "trolley25": (25, 40000, [[0, 0], [40, 0], [40, 20]], 2.0, 0.02, 5.0),
}


def dense(name: str) -> np.ndarray:
    length, mass, wp, v, dt, dwell = CASES[name]
    prob = TrackingProblem(crane2d(length, mass), sample_path(wp, v, (dwell, dwell), dt), (1e-3, 1e-3), 7)
    rows = []
    for tau in np.exp(np.arange(np.log(1e-4), np.log(30) + 1e-9, np.log(1.01))):
        p = replace(prob, mus=(tau, tau * tau))
        try:
            with np.errstate(all="ignore"):
                sol = solve(p)
                accept(sol)
        except SolveError:
            rows.append([tau, np.nan, np.nan, np.nan, 0])
            continue
        rows.append([tau, *(float(np.abs(sol.du[k]).max()) for k in (1, 2, 3)), 1])
    return np.array(rows)


def replay(g: np.ndarray, ok: np.ndarray, step: int) -> int | None:
    """The search on a table: index of the tau it returns (steps of 1.01)."""
    n = len(g)

    def feas(i):
        return ok[i] and g[i] <= 1

    seen, prev_bad, i = [], None, 0
    while True:
        if feas(i):
            lo, hi = (prev_bad if prev_bad is not None else -1), i
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if feas(mid):
                    hi = mid
                else:
                    lo = mid
            return hi
        if ok[i]:
            seen.append(i)
            if len(seen) >= 3:
                a, b, c = seen[-3:]
                if g[b] < g[a] and g[b] < g[c] and g[b] < 3.0:
                    lo_, hi_ = a, c
                    while hi_ - lo_ > 2:
                        m1, m2 = lo_ + (hi_ - lo_) // 3, hi_ - (hi_ - lo_) // 3
                        g1 = g[m1] if ok[m1] else np.inf
                        g2 = g[m2] if ok[m2] else np.inf
                        if feas(m1) or feas(m2):
                            break
                        if g1 < g2:
                            hi_ = m2
                        else:
                            lo_ = m1
                    hits = [j for j in range(lo_, hi_ + 1) if feas(j) and j in (lo_, hi_, m1, m2)]
                    if hits:
                        return min(hits)
            prev_bad = i
        if i == n - 1:
            return None
        st = 41 if (ok[i] and g[i] > 1e3) else step
        i = min(i + st, n - 1)


def main(names):
    rng = np.random.default_rng(1)
    for name in names:
        d = dense(name)
        tau, peaks, ok = d[:, 0], d[:, 1:4], d[:, 4] == 1
        good = ok & (peaks[:, 0] < 1e3)
        for withj in (False, True):
            miss = {}
            for trial in range(2000):
                lim = [np.exp(rng.uniform(np.log(peaks[good, i].min()), np.log(np.percentile(peaks[good, i], 90))))
                       for i in range(3)]
                if not withj:
                    lim[2] = np.inf
                if trial % 2:
                    lim[0] = np.inf
                g = np.max(peaks / np.array(lim), axis=1)
                g[~ok] = np.inf
                feasible = ok & (g <= 1)
                if not feasible.any():
                    continue
                first = int(np.argmax(feasible))
                for ratio in (1.1, 1.2, 1.5):
                    k = replay(g, ok, int(round(np.log(ratio) / np.log(1.01))))
                    miss.setdefault(ratio, []).append(k is None or tau[k] > 1.05 * tau[first])
            print(name, "with jerk limits" if withj else "velocity/acceleration",
                  {r: f"{100 * np.mean(v):.1f}% of {len(v)}" for r, v in miss.items()}, flush=True)


if __name__ == "__main__":
    main(sys.argv[1:] or list(CASES))
