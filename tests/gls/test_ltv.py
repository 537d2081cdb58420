"""The linear time-varying solve (a crane hoisting while it travels, ``crane3d``).

Checked against independent truth: with a constant rope the model is ``crane2d`` and must give
its setpoints; banded and sparse agree; and both converge to the optimum of an independent
direct transcription (tests/support/truth.py ``zoh_tracking_ltv``: exact-ZOH on each interval
with ``A, B`` frozen at the midpoint), whose own second-order convergence is measured first.
"""

from __future__ import annotations

import numpy as np
import pytest
from support.truth import zoh_tracking_ltv

from gltrack.core.hoist import HoistPlan, blend_plan
from gltrack.core.model import crane2d, crane3d
from gltrack.core.reference import sample_path
from gltrack.gls.discretise import refine_reference
from gltrack.gls.driver import accept, discretisation_error_estimate, solve
from gltrack.gls.problem import TrackingProblem

G, MASS = 9.81, 0.419
MUS = (0.5e-3, 0.5e-3)
W = [[0, 0], [0.3, 0], [0.3, 0.15]]
V = [0.25, 0.25]
DWELL = (1.0, 1.0)
DT = 0.02


@pytest.fixture(scope="module")
def case():
    ref = sample_path(W, V, DWELL, DT)
    T = float(ref.t[-1])
    # the hoist lowers from 1.0 m in two steps; the second blend (1.5 .. 2.5 s) covers the
    # path's corner at 2.2 s, so the kink correction there sees a varying M (M' != 0)
    plan = blend_plan(np.array([1.0, 2.0, T - 1.0]), np.array([0.15, 0.15, -0.3]), 1.0, T, 0.5)
    return ref, plan, crane3d(plan, T, 3.0, MASS)


def _truth(ref, plan, k):
    """The transcription on a grid ``k`` times finer, at the coarse samples."""
    n, h = (ref.n - 1) * k + 1, ref.dt / k
    fine = sample_path(W, V, DWELL, h, n)
    l, _, acc = plan.derivatives(fine.t[:-1] + h / 2, 3)
    w2 = (G - acc) / l  # the model as stated in the issue, written out here independently
    As = np.zeros((n - 1, 4, 4))
    Bs = np.zeros((n - 1, 4, 2))
    As[:, 0, 1] = As[:, 2, 3] = 1.0
    As[:, 1, 0] = As[:, 3, 2] = -w2
    Bs[:, 1, 0] = Bs[:, 3, 1] = w2
    C = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
    end = np.array(W[-1], dtype=float)
    xf = np.array([end[0], 0, end[1], 0])
    _, d = zoh_tracking_ltv(As, Bs, C, MUS, fine.xi, h, np.zeros(4), np.zeros(2), xf, end)
    return d[0][::k]


@pytest.fixture(scope="module")
def truth(case):
    ref, plan, _ = case
    return {k: _truth(ref, plan, k) for k in (4, 8, 16)}


@pytest.mark.parametrize("method", ["banded", "sparse"])
def test_constant_hoist_is_crane2d(method):
    """A hoist plan that never moves: the time-varying path gives crane2d's setpoints."""
    ref = sample_path([[0, 0], [0.30, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]], [0.25, 0.2, 0.25, 0.2],
                      (1.5, 1.5), 0.01)
    still = HoistPlan(1.316, np.array([]), np.array([]), np.array([]))
    m3 = crane3d(still, float(ref.t[-1]), 3.0, MASS)
    assert m3.time_varying
    s2 = solve(TrackingProblem(crane2d(1.316, MASS), ref, MUS), method)
    s3 = solve(TrackingProblem(m3, ref, MUS), method)
    accept(s3)
    assert np.abs(s3.u - s2.u).max() < 1e-11
    assert np.abs(s3.x - s2.x).max() < 1e-11


def test_banded_matches_sparse(case):
    ref, _, model = case
    sb = solve(TrackingProblem(model, ref, MUS), "banded")
    ss = solve(TrackingProblem(model, ref, MUS), "sparse")
    accept(sb)
    accept(ss)
    assert np.abs(sb.u - ss.u).max() < 1e-10
    for key in ("dynamics_rel", "costate_rel", "input_rel"):
        assert sb.residuals[key] < 1e-12


def test_truth_converges_at_second_order(truth):
    """The independent transcription converges at order 2 (midpoint freeze of A(t))."""
    d1 = np.abs(truth[4] - truth[8]).max()
    d2 = np.abs(truth[8] - truth[16]).max()
    assert 3.6 < d1 / d2 < 4.4


def test_gls_converges_to_the_transcription(case, truth):
    """GLS on dt and dt/2 against the Richardson-extrapolated transcription: the error falls at
    fourth order (the stencils' and the frozen-M kink correction's, O(dt^4)), and the a
    posteriori estimate (support 7 vs 9) bounds it."""
    ref, _, model = case
    best = truth[16] + (truth[16] - truth[8]) / 3  # second-order Richardson
    floor = np.abs(truth[16] - truth[8]).max() / 3  # what remains of the transcription's error
    errs = []
    for k in (1, 2):
        problem = TrackingProblem(model, refine_reference(ref, k), MUS)
        sol = solve(problem, "banded")
        err = np.abs(sol.u[::k] - best).max()
        errs.append(err)
        est = discretisation_error_estimate(problem, sol, "banded")["discretisation_error_estimate"]
        assert err <= est
    assert errs[0] < 5e-6  # metres, on a 0.3 m motion
    assert errs[1] < errs[0] / 10  # order >= 3.3 (measured: 4.0)
    assert floor < errs[1] / 10  # the truth is accurate enough to tell


def test_hoist_plan_smooth_and_within_limits():
    """The blends meet the acceleration and jerk limits they were sized for, the speed never
    exceeds the reference's, the plan stays in the reference's range and starts/ends at rest;
    its derivatives are the derivatives (finite differences on a fine grid)."""
    T = 6.0
    v = 0.4
    plan = blend_plan(np.array([1.0, 5.0]), np.array([v, -v]), 1.0, T, 0.1, acceleration=1.0, jerk=5.0)
    t = np.linspace(0.0, T, 60001)
    d = plan.derivatives(t)
    assert np.abs(d[1]).max() <= v + 1e-12
    assert np.abs(d[2]).max() <= 1.0 + 1e-9
    assert np.abs(d[3]).max() <= 5.0 + 1e-9
    assert d[0].min() >= 1.0 - 1e-12 and d[0].max() <= 1.0 + 4 * v + 1e-12
    for k in range(1, 4):
        assert abs(d[k][0]) < 1e-12 and abs(d[k][-1]) < 1e-12
    h = t[1] - t[0]
    for k in range(4):
        fd = np.diff(d[k]) / h
        mid = 0.5 * (d[k + 1][1:] + d[k + 1][:-1])
        assert np.abs(fd - mid).max() < 1e-6 * max(1.0, np.abs(d[k + 1]).max()) * 10 ** k
    # a blend needing more room than the dwell leaves is clipped, and then breaks its limit
    tight = blend_plan(np.array([0.1]), np.array([v]), 1.0, T, 0.1, acceleration=0.1)
    assert tight.widths[0] == pytest.approx(0.1)
    assert np.abs(tight.derivatives(t, 3)[2]).max() > 0.1
