"""Benchmark of the time-varying solve (crane3d) against the LTI crane2d, not a test:

    PYTHONPATH=. python bench/ltv.py

The paper's path (n ~ 700) and the path repeated 10 times (n ~ 4 300) while the rope is
lowered from 1.0 to 1.8 m over the motion (crane3d hoist plan, corner blends 0.5 s); the
same path on crane2d (rope 1.4 m).  Best of 5 solves (``gltrack.gls.driver.solve``, so the
shift and unpacking are included), banded and sparse.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from gltrack.core.hoist import blend_plan
from gltrack.core.model import crane2d, crane3d
from gltrack.core.reference import sample_path
from gltrack.gls.driver import solve
from gltrack.gls.problem import TrackingProblem

LOOP = [[0, 0], [0.30, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]]
SPEEDS = [0.25, 0.2, 0.25, 0.2]
MUS = (0.5e-3, 0.5e-3)


def best(problem, method, reps=5):
    solve(problem, method)
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        solve(problem, method)
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    print("| n | method | crane2d (LTI) s | crane3d (LTV) s | ratio |")
    print("|---|---|---|---|---|")
    for loops in (1, 10):
        wp = LOOP + [p for _ in range(loops - 1) for p in LOOP[1:]]
        ref = sample_path(wp, SPEEDS * loops, (1.5, 1.5), 0.01)
        T = float(ref.t[-1])
        plan = blend_plan(np.array([1.5, T - 1.5]), np.array([0.8, -0.8]) / (T - 3.0), 1.0, T, 0.5)
        ltv = TrackingProblem(crane3d(plan, T, 3.0, 0.419), ref, MUS)
        lti = replace(ltv, model=crane2d(1.4, 0.419))
        for method in ("banded", "sparse"):
            a, b = best(lti, method), best(ltv, method)
            print(f"| {ref.n} | {method} | {a:.4f} | {b:.4f} | {b / a:.2f} |")


if __name__ == "__main__":
    main()
