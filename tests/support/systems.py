"""Random test systems."""

from __future__ import annotations

import numpy as np


def random_stable_system(seed: int, p: int, q: int):
    """A random stable (A, B, C) with r = q tracked outputs whose DC gain is invertible."""
    rng = np.random.default_rng(seed)
    while True:
        A = rng.normal(size=(p, p))
        ev = np.linalg.eigvals(A)
        A = A - (ev.real.max() + rng.uniform(0.3, 1.5)) * np.eye(p)  # shift into the left half plane
        B = rng.normal(size=(p, q))
        C = rng.normal(size=(q, p))
        G0 = -C @ np.linalg.solve(A, B)
        if np.linalg.cond(G0) < 50:
            return A, B, C
