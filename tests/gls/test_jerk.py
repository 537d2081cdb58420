"""A jerk weight (weights.mu3): the GLS solve against the independent truth."""

from __future__ import annotations

import numpy as np
from support.truth import zoh_tracking

from gltrack.core.model import crane2d, rest_state
from gltrack.core.reference import sample_path
from gltrack.gls.driver import solve
from gltrack.gls.problem import TrackingProblem

W = [[0, 0], [0.3, 0], [0.32, 0.16]]
V = [0.25, 0.2]
MUS = (1e-3, 5e-4, 2e-4)


def test_mu3_against_truth_and_rest_conditions():
    """u, u', u'' at rest at both ends (the jerk is the natural boundary value); setpoints and
    jerk close to the continuous optimum of the problem as stated."""
    m = crane2d(1.316, 0.419)
    dt, F = 0.02, 8
    ref = sample_path(W, V, [1, 1], dt)
    sol = solve(TrackingProblem(m, ref, MUS, 9))  # the default support with a jerk weight
    for k in (1, 2):
        assert np.abs(sol.du[k][[0, -1]]).max() < 1e-8
    fine = sample_path(W, V, [1, 1], dt / F, n=(ref.n - 1) * F + 1)
    x0, u0 = rest_state(m, fine.xi[0])
    xf, uf = rest_state(m, fine.xi[-1])
    _, d = zoh_tracking(m.A, m.B, m.C, MUS, fine.xi, dt / F, x0, u0, xf, uf)
    assert np.abs(sol.u - d[0][::F]).max() < 2e-5
    assert np.abs(sol.du[3] - d[3][::F]).max() < 0.05 * np.abs(d[3]).max()
    assert np.abs(sol.du[3][[0, -1]] - d[3][[0, -1]]).max() < 0.05 * np.abs(d[3]).max()  # natural end jerk


