"""Simulators against independent truth: closed forms, conservation laws, limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import ellipk

from gltrack.core.hermite import SetpointPath
from gltrack.core.model import LinearModel, crane2d
from gltrack.verify.simulate import pendulum_energy, simulate_linear, simulate_spherical

G = 9.81


def test_linear_model_matches_closed_form_first_order_lag():
    # x' = (u - x)/tau, u = ramp t: x = t - tau (1 - exp(-t/tau)) while the ramp lasts
    tau = 0.3
    model = LinearModel(np.array([[-1 / tau]]), np.array([[1 / tau]]), np.array([[1.0]]), ("x",), ("u",), ("x",))
    dt = 0.05
    tk = np.arange(41) * dt
    path = SetpointPath(dt, tk[:, None], np.ones((41, 1)), np.zeros((41, 1)), "linear")
    t = np.arange(0, 2.0 + 1e-9, 0.01)
    res = simulate_linear(model, path, [0.0], t)
    exact = t - tau * (1 - np.exp(-t / tau))
    assert np.abs(res.y[:, 0] - exact).max() < 1e-9


def _rest_path(x=0.0, y=0.0, n=3, dt=1.0):
    return SetpointPath(dt, np.tile([x, y], (n, 1)), mode="quintic")


def test_energy_is_conserved_without_damping_and_pivot_at_rest():
    l, m = 1.3, 0.4
    th, ph = math.radians(40), 0.3
    rho0 = l * np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), -math.cos(th)])
    # a velocity with a component out of the swing plane: a genuinely spherical orbit
    w0 = np.cross(rho0, [0.3, -0.8, 0.2])
    t = np.linspace(0, 10, 2001)
    res = simulate_spherical(_rest_path(), t, length=l, mass=m, damping=0.0, gravity=G, rho0=rho0, w0=w0)
    E = pendulum_energy(res, length=l, mass=m, gravity=G)
    assert np.ptp(E) / abs(E[0] - m * G * (-l)) < 1e-8
    assert res.extra["constraint_max"] < 1e-9
    # the load visits the whole annulus, not one plane
    assert np.ptp(res.y[:, 1]) > 0.2 and np.ptp(res.y[:, 0]) > 0.2
    # angular momentum about the vertical is conserved too (gravity and tension have no moment about it)
    Lz = m * (res.extra["rho"][:, 0] * res.extra["w"][:, 1] - res.extra["rho"][:, 1] * res.extra["w"][:, 0])
    assert np.ptp(Lz) < 1e-9


@pytest.mark.parametrize("theta0_deg", [10.0, 60.0, 120.0])
def test_large_amplitude_period_is_the_elliptic_integral(theta0_deg):
    # exact period of the plane pendulum: T = 4 sqrt(l/g) K(sin^2(theta0/2)) (no small-angle approximation)
    l = 1.0
    th = math.radians(theta0_deg)
    rho0 = l * np.array([math.sin(th), 0.0, -math.cos(th)])
    T = 4 * math.sqrt(l / G) * ellipk(math.sin(th / 2) ** 2)
    t = np.linspace(0, 3.2 * T, 6001)
    res = simulate_spherical(_rest_path(), t, length=l, mass=1.0, rho0=rho0)
    x = res.extra["rho"][:, 0]
    idx = np.nonzero((x[:-1] > 0) & (x[1:] <= 0))[0]  # downward zero crossings, once per period
    tc = t[idx] - x[idx] * (t[idx + 1] - t[idx]) / (x[idx + 1] - x[idx])
    # linear interpolation of the crossings on a fine grid: accurate to ~1e-6 s
    periods = np.diff(tc)
    assert len(periods) >= 2
    assert np.allclose(periods, T, rtol=2e-6)
    if theta0_deg >= 60:
        assert abs(T / (2 * math.pi * math.sqrt(l / G)) - 1) > 0.05  # clearly not the linear period


def test_damping_acts_on_the_load_velocity_steady_trail_angle():
    # pivot moving at constant v for long: the damping force -b v balances the rope's
    # horizontal pull: tan(theta) = b v / (m g), the load trailing behind the pivot
    l, m, b, v = 1.0, 0.5, 1.0, 0.5
    dt = 0.1
    tk = np.arange(0, 30 + 1e-9, dt)
    path = SetpointPath(dt, np.column_stack([v * tk, 0 * tk]), mode="linear")
    t = np.arange(0, 29.0, 0.05)
    res = simulate_spherical(path, t, length=l, mass=m, damping=b)
    expect = math.degrees(math.atan(b * v / (m * G)))
    assert res.tilt_deg[-1] == pytest.approx(expect, abs=1e-5)
    assert res.y[-1, 0] < res.u[-1, 0]  # trailing


def test_small_oscillation_decay_rate_is_b_over_2m():
    l, m, b = 1.0, 0.5, 0.1
    th = math.radians(0.5)
    rho0 = l * np.array([math.sin(th), 0.0, -math.cos(th)])
    t = np.linspace(0, 20, 40001)
    res = simulate_spherical(_rest_path(), t, length=l, mass=m, damping=b, rho0=rho0)
    x = res.extra["rho"][:, 0]
    pk = np.nonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:]) & (x[1:-1] > 0))[0] + 1
    ratios = x[pk[1:]] / x[pk[:-1]]
    wn = math.sqrt(G / l)
    zeta = b / m / (2 * wn)
    Td = 2 * math.pi / (wn * math.sqrt(1 - zeta**2))
    assert np.allclose(ratios, math.exp(-b / (2 * m) * Td), rtol=2e-4)


def test_linear_interpolation_impulse_transmits_only_along_the_rope():
    # a pivot velocity step dv with the load hanging: the load keeps its velocity (the rope is
    # vertical), then swings with amplitude dv / w about the moving pivot
    l = 1.0
    dv = 0.1
    dt = 0.05
    tk = np.arange(0, 8 + 1e-9, dt)
    path = SetpointPath(dt, np.column_stack([dv * tk, 0 * tk]), mode="linear")
    t = np.arange(0, 7.0, 0.01)
    res = simulate_spherical(path, t, length=l, mass=1.0)
    assert np.abs(res.extra["w"][0, :2] + [dv, 0]).max() < 1e-12
    rel = res.y[:, 0] - res.u[:, 0]
    w = math.sqrt(G / l)
    assert np.abs(rel).max() == pytest.approx(dv / w, rel=2e-3)  # amplitude, up to O(theta^2)


def test_nonlinear_pendulum_converges_quadratically_to_the_linear_model():
    # the same setpoints scaled by s: the relative deviation between the exact pendulum and
    # the small-angle model shrinks like s^2 (the first neglected term is theta^3)
    l, m = 1.0, 0.5
    model = crane2d(l, m)
    dt = 0.02
    tk = np.arange(0, 4 + 1e-9, dt)
    # a smooth rest-to-rest move with its exact derivatives
    tau = np.clip((tk - 0.5) / 2.0, 0, 1)
    sh = tau**3 * (10 - 15 * tau + 6 * tau**2)
    dsh = 30 * tau**2 * (1 - tau) ** 2 / 2.0 * ((tk > 0.5) & (tk < 2.5))
    ddsh = 60 * tau * (1 - tau) * (1 - 2 * tau) / 4.0 * ((tk > 0.5) & (tk < 2.5))
    dirv = np.array([1.0, 0.6])
    t = np.arange(0, 5.0 + 1e-9, dt)
    rel = []
    scales = [0.4, 0.2, 0.1, 0.05]
    for s in scales:
        path = SetpointPath(dt, s * sh[:, None] * dirv, s * dsh[:, None] * dirv, s * ddsh[:, None] * dirv, "quintic")
        lin = simulate_linear(model, path, np.zeros(4), t)
        sph = simulate_spherical(path, t, length=l, mass=m)
        rel.append(np.linalg.norm(sph.y - lin.y, axis=1).max() / s)
    slopes = np.diff(np.log(rel)) / np.diff(np.log(scales))
    assert np.all((slopes > 1.9) & (slopes < 2.1)), slopes
    assert max(np.abs(lin.tilt_deg - sph.tilt_deg)) < 0.01 * max(lin.tilt_deg)
