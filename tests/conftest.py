"""Shared fixtures: the paper's case and small helpers."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

PAPER_WAYPOINTS = [[0, 0], [0.30, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]]
PAPER_SPEEDS = [0.25, 0.2, 0.25, 0.2]
PAPER_MUS = (0.5e-3, 0.5e-3)


@pytest.fixture(scope="session")
def paper_problem():
    from gltrack.core.model import crane2d
    from gltrack.core.reference import sample_path
    from gltrack.gls.problem import TrackingProblem

    ref = sample_path(PAPER_WAYPOINTS, PAPER_SPEEDS, (1.5, 1.5), 0.01)
    return TrackingProblem(crane2d(1.316, 0.419), ref, PAPER_MUS, 7)


@pytest.fixture(scope="session")
def paper_solution(paper_problem):
    from gltrack.gls.driver import solve

    return solve(paper_problem, "sparse")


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
