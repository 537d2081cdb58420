"""The GLS solve against independent truth: an exact-ZOH transcription of the same
continuous problem on a finer grid, an ODE integration of the model, analytic limits."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline
from support.paper import PAPER_MUS, PAPER_SPEEDS, PAPER_WAYPOINTS
from support.systems import random_stable_system
from support.truth import zoh_tracking

from gltrack.core.model import LinearModel, crane2d, rest_state
from gltrack.core.reference import sample_path
from gltrack.errors import IllPosedError
from gltrack.gls.driver import solve
from gltrack.gls.problem import TrackingProblem


def _truth(problem, rho, waypoints, speeds, dwell):
    """ZOH solution on a grid rho times finer over the same horizon, sampled on the coarse grid."""
    ref = problem.reference
    fine = sample_path(waypoints, speeds, dwell, ref.dt / rho, (ref.n - 1) * rho + 1)
    m = problem.model
    x0, u0 = rest_state(m, fine.xi[0])
    xf, uf = rest_state(m, fine.xi[-1])
    x, d = zoh_tracking(m.A, m.B, m.C, problem.mus, fine.xi, fine.dt, x0, u0, xf, uf)
    return x[::rho], [dk[::rho] for dk in d]


@pytest.fixture(scope="module")
def paper_truth(paper_problem):
    return _truth(paper_problem, 8, PAPER_WAYPOINTS, PAPER_SPEEDS, (1.5, 1.5))


def test_matches_exact_zoh_transcription_of_the_continuous_problem(paper_solution, paper_truth):
    x, (u, du, ddu) = paper_truth
    s = paper_solution
    # measured 2.6e-6 m / 8e-5 m/s / 2.3e-3 m/s^2 (boundary layer of u''=0), against ranges of
    # 0.33 m, 0.67 m/s, 5.9 m/s^2
    assert np.abs(s.u - u).max() < 1e-5
    assert np.abs(s.x - x).max() < 1e-5
    assert np.abs(s.du[1] - du).max() < 3e-4
    assert np.abs(s.du[2] - ddu).max() < 1e-2
    inner = (s.t > 0.3) & (s.t < s.t[-1] - 0.3)
    assert np.abs(s.du[2] - ddu)[inner].max() < 1e-3


def test_boundary_conditions_exact(paper_problem, paper_solution):
    s = paper_solution
    x0, u0 = rest_state(paper_problem.model, paper_problem.reference.xi[0])
    xf, uf = rest_state(paper_problem.model, paper_problem.reference.xi[-1])
    for got, want in ((s.x[0], x0), (s.x[-1], xf), (s.u[0], u0), (s.u[-1], uf)):
        assert np.abs(got - want).max() < 1e-9
    # m = 2: u' = 0 at the ends; u'' is the natural boundary value of the optimum (not forced)
    assert np.abs(s.du[1][[0, -1]]).max() * 0.01 < 1e-13  # roundoff of D_1 ~ 1/dt
    assert 1e-3 < np.abs(s.du[2][[0, -1]]).max() < 0.1  # small with a dwell: the trolley pre-moves gently
    assert s.residuals["boundary_max"] < 1e-9


def test_residuals_reported_and_small(paper_solution):
    r = paper_solution.residuals
    for key in ("lsq_residual_rel", "dynamics_rel", "costate_rel", "input_rel", "condition_estimate"):
        assert key in r
    assert r["lsq_residual_rel"] < 1e-10
    assert r["dynamics_rel"] < 1e-10


def test_no_grid_scale_ripple_in_written_positions(paper_solution):
    """What a controller sees: second differences of the positions vs the written acceleration."""
    s, dt = paper_solution, 0.01
    dd = (s.u[2:] - 2 * s.u[1:-1] + s.u[:-2]) / dt**2
    # a 0.1 mm period-2 ripple would show as 4 m/s^2; the O(dt^2) stencil difference is ~7e-3
    assert np.abs(dd - s.du[2][1:-1]).max() < 0.02
    cd = (s.u[2:] - s.u[:-2]) / (2 * dt)
    assert np.abs(cd - s.du[1][1:-1]).max() < 1e-3
    # the alternating component of u is at roundoff level
    alt = np.convolve(s.u[:, 0], [0.25, -0.5, 0.25], mode="valid")
    smooth_part = dt**2 / 4 * s.du[2][1:-1, 0]
    assert np.abs(alt - smooth_part).max() < 1e-6


def test_grid_convergence_dt_halved_twice():
    model = crane2d(1.316, 0.419)
    wps = [[0, 0], [0.2, 0.1], [0.35, 0.0]]
    errs = []
    sols = []
    for dt in (0.02, 0.01, 0.005):
        ref = sample_path(wps, 0.2, (1.0, 1.0), dt, int(round(4.12 / dt)) + 1)
        sols.append((dt, solve(TrackingProblem(model, ref, PAPER_MUS, 7))))
    ref = sample_path(wps, 0.2, (1.0, 1.0), 0.0025, int(round(4.12 / 0.0025)) + 1)
    finest = solve(TrackingProblem(model, ref, PAPER_MUS, 7))
    for dt, s in sols:
        step = int(round(dt / 0.0025))
        errs.append(np.abs(s.u - finest.u[::step]).max())
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 2e-5


def _simulate(model, t, u, du, x0, dense_t):
    """Integrate x' = A x + B u(t) with u interpolated as a position controller does
    (cubic Hermite through the written positions and velocities)."""
    spl = CubicHermiteSpline(t, u, du, axis=0)
    sol = solve_ivp(lambda tt, x: model.A @ x + model.B @ spl(tt), (t[0], t[-1]), x0,
                    t_eval=dense_t, rtol=1e-10, atol=1e-12, method="DOP853")
    return sol.y.T


def test_model_integrated_under_written_setpoints_reproduces_prediction(paper_problem, paper_solution):
    s = paper_solution
    m = paper_problem.model
    x = _simulate(m, s.t, s.u, s.du[1], s.x[0], s.t)
    y_sim, y_pred = x @ m.C.T, s.x @ m.C.T
    # interpolation error of the cubic Hermite (dt^4 u''''/384 ~ 1e-7) and the O(dt^6) GLS error
    assert np.abs(y_sim - y_pred).max() < 2e-5


def test_paper_metrics_in_expected_range(paper_problem, paper_solution):
    s = paper_solution
    e = np.linalg.norm(s.x @ paper_problem.model.C.T - paper_problem.reference.xi, axis=1)
    assert 1e-4 < np.sqrt(np.mean(e**2)) < 5e-3
    assert 0.6 < np.abs(s.du[1]).max() < 0.75  # the issue: "near 0.7 m/s"
    assert 5 < np.abs(s.du[2]).max() < 7.5


def test_fully_actuated_tiny_mu_tracks_almost_exactly():
    """C = I, B invertible: x can follow xi exactly except where its velocity jumps (the
    corners), where the error shrinks with mu; away from them it is ~0."""
    A = np.array([[-1.0, 0.3], [0.0, -2.0]])
    model = LinearModel(A, np.eye(2), np.eye(2), ("a", "b"), ("ua", "ub"), ("a", "b"))
    ref = sample_path([[0, 0], [1, 0.5], [0.2, 1.0]], 0.5, (1.0, 1.0), 0.01)
    peaks = []
    for mu in (1e-3, 1e-4, 1e-5):
        s = solve(TrackingProblem(model, ref, (mu, mu), 7))
        err = np.abs(s.x - ref.xi).max(axis=1)
        peaks.append(err.max())
    assert peaks[0] > peaks[1] > peaks[2]
    far = np.min(np.abs(ref.t[:, None] - ref.kink_times[None, :]), axis=1) > 0.15
    assert err[far].max() < 3e-4
    assert np.median(err) < 1e-6


def test_fine_grid_and_large_mu_solve_accurately():
    """1/mu^2 and 1/dt^4 scales: the direct factorisation keeps the residual at roundoff."""
    A = np.array([[-1.0, 0.3], [0.0, -2.0]])
    model = LinearModel(A, np.eye(2), np.eye(2), ("a", "b"), ("ua", "ub"), ("a", "b"))
    sols = []
    for dt in (0.01, 0.002):
        ref = sample_path([[0, 0], [1, 0.5], [0.2, 1.0]], 0.5, (1.0, 1.0), dt, int(round(5.612 / dt)) + 1)
        s = solve(TrackingProblem(model, ref, (1e-2, 1e-2), 7))
        assert s.residuals["lsq_residual_rel"] < 1e-12
        sols.append(s)
    assert np.abs(sols[0].u - sols[1].u[::5]).max() < 1e-3 * np.abs(sols[1].u).max()


def test_larger_mu_lowers_peak_acceleration_monotonically(paper_problem):
    peaks, errs = [], []
    for mu in (2e-4, 5e-4, 1e-3, 3e-3, 1e-2):
        s = solve(TrackingProblem(paper_problem.model, paper_problem.reference, (mu, mu), 7))
        peaks.append(np.abs(s.du[2]).max())
        errs.append(np.sqrt(np.mean((s.x @ paper_problem.model.C.T - paper_problem.reference.xi) ** 2)))
    assert all(a > b for a, b in zip(peaks, peaks[1:]))
    assert all(a < b for a, b in zip(errs, errs[1:]))


RANDOM_CASES = [(2, 4, 2), (3, 4, 2), (6, 2, 1), (7, 4, 2), (8, 5, 2)]
SLOW_TRUTH = {(2, 4, 2), (3, 4, 2)}  # the ZOH truth of these takes > 5 s


def _random_problem(seed, p, q, support=7):
    A, B, C = random_stable_system(seed, p, q)
    A = A - 1.5 * np.eye(p)
    names = tuple(f"s{i}" for i in range(p))
    model = LinearModel(A, B, C, names, tuple(f"u{i}" for i in range(q)), tuple(f"y{i}" for i in range(q)))
    wps = np.random.default_rng(seed).uniform(-1, 1, size=(4, q))
    ref = sample_path(wps, 0.6, (2.0, 2.0), 0.01)
    return TrackingProblem(model, ref, (3e-3, 1e-3), support), wps


@pytest.mark.parametrize("seed,p,q", [pytest.param(*c, marks=pytest.mark.slow) if c in SLOW_TRUTH else c
                                      for c in RANDOM_CASES])
def test_random_stable_systems_against_zoh_truth(seed, p, q):
    prob, wps = _random_problem(seed, p, q)
    s = solve(prob)
    x, d = _truth(prob, 8, wps, 0.6, (2.0, 2.0))
    scale = np.abs(d[0]).max()
    # measured 0.7e-5 .. 4.7e-5 relative
    assert np.abs(s.u - d[0]).max() < 2e-4 * scale
    assert s.residuals["boundary_max"] < 1e-9
    assert np.all(np.isfinite(s.u))


@pytest.mark.parametrize("seed,p,q", [(5, 3, 1), (1, 3, 1), (4, 3, 1), pytest.param(2, 4, 2, marks=pytest.mark.slow)])
def test_error_estimate_tracks_the_true_error(seed, p, q):
    """The a posteriori estimate (a second solve with a longer stencil) is within an order of
    magnitude of the error against the truth, on well and badly conditioned systems alike
    (condition estimates 1e10..4e11); residuals alone (~1e-14) cannot tell these apart."""
    from gltrack.gls.driver import discretisation_error_estimate

    prob, wps = _random_problem(seed, p, q)
    s = solve(prob)
    x, d = _truth(prob, 8, wps, 0.6, (2.0, 2.0))
    err = np.abs(s.u - d[0]).max()
    est = discretisation_error_estimate(prob, s)["discretisation_error_estimate"]
    assert s.residuals["lsq_residual_rel"] < 1e-12
    assert err / 30 < est < 3 * err  # measured err/est ~ 9..11


@pytest.mark.parametrize("seed,p,q", RANDOM_CASES[:3])
def test_error_estimate_small_on_well_conditioned_systems(seed, p, q):
    from gltrack.constants import DISCRETISATION_TOLERANCE
    from gltrack.gls.driver import discretisation_error_estimate

    prob, _ = _random_problem(seed, p, q)
    est = discretisation_error_estimate(prob, solve(prob))
    assert est["discretisation_error_rel"] < DISCRETISATION_TOLERANCE / 10


def test_mu3_extends_boundary_conditions_and_matches_truth():
    model = crane2d(1.0, 1.0)
    wps = [[0, 0], [0.2, 0.1]]
    ref = sample_path(wps, 0.2, (1.5, 1.5), 0.01)
    prob = TrackingProblem(model, ref, (1e-3, 1e-3, 1e-4), 9)
    s = solve(prob)
    for k in (1, 2):  # m = 3: u', u'' = 0 at the ends, u''' natural
        assert np.abs(s.du[k][[0, -1]]).max() * 0.01**k < 1e-13  # roundoff of D_k ~ 1/dt^k
    x, d = _truth(prob, 8, wps, 0.2, (1.5, 1.5))
    assert np.abs(s.u - d[0]).max() < 1e-4 * np.abs(d[0]).max()


def test_crane_and_equivalent_linear_model_agree(paper_problem, paper_solution):
    m = paper_problem.model
    lin = LinearModel(m.A.copy(), m.B.copy(), m.C.copy(), m.states, m.inputs, m.outputs)
    s = solve(TrackingProblem(lin, paper_problem.reference, PAPER_MUS, 7))
    assert np.abs(s.u - paper_solution.u).max() < 1e-12


def test_output_the_input_cannot_move_is_an_error():
    # state s1 is decoupled from the input and from s0; tracking it is impossible
    A = np.array([[-1.0, 0.0], [0.0, -1.0]])
    B = np.array([[1.0], [0.0]])
    C = np.array([[0.0, 1.0]])
    model = LinearModel(A, B, C, ("s0", "s1"), ("u",), ("y",))
    ref = sample_path([[0.0], [1.0]], 0.5, (1.0, 1.0), 0.01)
    with pytest.raises(IllPosedError):
        solve(TrackingProblem(model, ref, (1e-3, 1e-3), 7))


def test_kinks_closer_than_the_stencil_accumulate():
    """A 23 ms segment puts two kinks inside one stencil window: both corrections must add
    (an overwrite once injected a truncation error that ill-conditioned systems amplified)."""
    model = crane2d(1.316, 0.419)
    wps = [[0, 0], [0.3, 0], [0.305, 0.003], [0.45, 0.2]]
    ref = sample_path(wps, 0.25, (1.5, 1.5), 0.01)
    prob = TrackingProblem(model, ref, PAPER_MUS, 7)
    gaps = np.diff(ref.kink_times)
    assert gaps.min() < 0.03
    from dataclasses import replace

    from gltrack.gls.discretise import chain_matrices, input_equation_coeffs, kink_corrections

    chain = chain_matrices(ref.n, ref.dt, 7, 2)
    coeffs = input_equation_coeffs(PAPER_MUS)
    total = kink_corrections(prob, chain, coeffs)
    parts = sum(kink_corrections(replace(prob, reference=replace(ref, kink_times=ref.kink_times[[j]],
                                                                   kink_jumps=ref.kink_jumps[[j]])),
                                 chain, coeffs) for j in range(len(ref.kink_times)))
    assert np.abs(total - parts).max() <= 1e-12 * np.abs(parts).max()
    s = solve(prob)
    x, d = _truth(prob, 8, wps, 0.25, (1.5, 1.5))
    assert np.abs(s.u - d[0]).max() < 1e-5


def test_cost_matches_the_exact_zoh_optimum(paper_problem, paper_solution, paper_truth):
    """The continuous cost of the GLS trajectory equals that of the finer exact-ZOH optimum:
    a discrete optimum carrying a ripple or a wrong boundary treatment would cost more."""
    x, (u, du, ddu) = paper_truth
    prob, s = paper_problem, paper_solution
    C, xi, dt = prob.model.C, prob.reference.xi, prob.reference.dt
    mu1, mu2 = prob.mus

    def cost(xx, d1, d2):
        f = 0.5 * np.sum((xx @ C.T - xi) ** 2, axis=1) + 0.5 * mu1**2 * np.sum(d1**2, axis=1) \
            + 0.5 * mu2**2 * np.sum(d2**2, axis=1)
        return dt * (f.sum() - 0.5 * (f[0] + f[-1]))

    j_gls, j_zoh = cost(s.x, s.du[1], s.du[2]), cost(x, du, ddu)
    assert abs(j_gls - j_zoh) < 1e-4 * j_zoh  # measured ~1e-5 relative
