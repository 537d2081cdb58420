"""Resampling to a controller cycle: consistency, exactness, extension."""

from __future__ import annotations

import numpy as np
import pytest
from support.export import robot_result

from gltrack.export.resample import quintic_hermite, resample


def _poly(t, c, order):
    return np.polyval(np.polyder(c, order) if order else c, t)


def test_quintic_hermite_reproduces_quintics():
    rng = np.random.default_rng(1)
    c = rng.normal(size=6)
    h = 0.37
    t0 = 0.2
    tau = np.linspace(0, 1, 11)[:, None]
    ends = [np.array([[_poly(t0 + s * h, c, o)]]) for s in (0, 1) for o in range(3)]
    out = quintic_hermite(*ends[:3], *ends[3:], h, tau)
    for o in range(4):
        np.testing.assert_allclose(out[o][:, 0], _poly(t0 + tau[:, 0] * h, c, o), rtol=1e-11, atol=1e-11)


def test_resample_polynomial_exact_between_grid_points():
    dt, n = 0.01, 101
    t = np.arange(n) * dt
    c = np.array([3.0, -2.0, 1.5, 0.3, -0.7, 0.1])
    du = [np.column_stack([_poly(t, c, o), -_poly(t, c, o)]) for o in range(4)]
    s = resample(du, dt, 0.003)
    assert s.resampled and s.k[-1] == int(np.ceil(1.0 / 0.003))
    inside = s.t <= t[-1]
    for o, arr in enumerate((s.position, s.velocity, s.acceleration, s.jerk)):
        np.testing.assert_allclose(arr[inside, 0], _poly(s.t[inside], c, o), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(arr[inside, 1], -arr[inside, 0])


def test_same_cycle_reproduces_the_grid():
    compiled, res = robot_result()
    sol = res.solution
    s = resample(sol.du, 0.01, 0.01)
    assert not s.resampled and s.extended == 0.0
    for o, arr in enumerate((s.position, s.velocity, s.acceleration, s.jerk)):
        assert np.array_equal(arr, sol.du[o])
    np.testing.assert_array_equal(s.t, np.round(np.arange(len(sol.t)) * 0.01, 12))


@pytest.mark.parametrize("cycle", [0.004, 0.002, 0.02, 0.012])
def test_stream_exact_on_grid_and_at_both_ends(cycle):
    _, res = robot_result()
    sol, dt = res.solution, 0.01
    s = resample(sol.du, dt, cycle)
    assert s.t[0] == 0.0
    assert np.array_equal(s.position[0], sol.u[0]) and np.array_equal(s.velocity[0], sol.du[1][0])
    assert np.array_equal(s.position[-1], sol.u[-1])
    # every stream sample that falls on the grid carries the solved values exactly
    r = cycle / dt
    for kk in range(0, s.n, 7):
        g = kk * r
        if abs(g - round(g)) < 1e-9 and round(g) < len(sol.t):
            i = int(round(g))
            for o, arr in enumerate((s.position, s.velocity, s.acceleration)):
                assert np.array_equal(arr[kk], sol.du[o][i])
    # t from the integer k, no drift
    np.testing.assert_array_equal(s.t, np.round(np.arange(s.n) * cycle, 12))


def test_extension_when_the_horizon_is_not_a_multiple():
    _, res = robot_result()
    sol, dt = res.solution, 0.01
    horizon = (len(sol.t) - 1) * dt  # 7.02 s
    s = resample(sol.du, dt, 0.008)  # 7.02 / 0.008 = 877.5
    assert s.extended == pytest.approx(878 * 0.008 - horizon, abs=1e-12) and s.extended > 0
    assert s.t[-1] == pytest.approx(878 * 0.008)
    assert np.array_equal(s.position[-1], sol.u[-1])
    assert not s.velocity[-1].any() and not s.acceleration[-1].any()


def test_velocity_and_acceleration_are_derivatives_of_the_positions():
    _, res = robot_result()
    sol, dt = res.solution, 0.01
    for cycle in (0.004, 0.0005):
        s = resample(sol.du, dt, cycle)
        fd_v = (s.position[2:] - s.position[:-2]) / (2 * cycle)
        fd_a = (s.velocity[2:] - s.velocity[:-2]) / (2 * cycle)
        fd_a2 = (s.position[2:] - 2 * s.position[1:-1] + s.position[:-2]) / cycle**2
        jmax = np.abs(s.jerk).max()
        # central differences of a C2 curve: error <= c^2/6 max|u'''| (+ c^2/12 max|u''''| for fd_a2)
        tol_v = cycle**2 / 6 * jmax * 1.5 + 1e-12
        assert np.abs(fd_v - s.velocity[1:-1]).max() <= tol_v
        # the jerk changes at grid samples, so the difference of accelerations is first order there
        assert np.abs(fd_a - s.acceleration[1:-1]).max() <= cycle * jmax
        assert np.abs(fd_a2 - s.acceleration[1:-1]).max() <= cycle * jmax
    # at a fine cycle the consistency is tight (relative to the peaks)
    s = resample(sol.du, dt, 0.0005)
    fd_v = (s.position[2:] - s.position[:-2]) / (2 * 0.0005)
    assert np.abs(fd_v - s.velocity[1:-1]).max() < 1e-5 * np.abs(s.velocity).max()
