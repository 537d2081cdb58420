"""The nonlinear spherical pendulum on a rope of varying length (a 3-axis path: pivot x, y and
the rope length), checked against independent truth."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gltrack.core.hermite import SetpointPath
from gltrack.core.hoist import blend_plan
from gltrack.verify.simulate import simulate_spherical

G = 9.81
DT = 0.01
T = 6.0


def _plan():
    return blend_plan(np.array([1.0, 4.0]), np.array([0.3, -0.3]), 1.0, T, 0.5)


def _path(x, y, plan, t):
    d = plan.derivatives(t, 3)
    z = np.zeros_like(t)
    return SetpointPath(DT, np.column_stack([x, y, d[0]]), np.column_stack([z, z, d[1]]),
                        np.column_stack([z, z, d[2]]), "quintic")


def test_constant_rope_is_the_two_axis_pendulum():
    t = np.arange(int(round(T / DT)) + 1) * DT
    x = 0.2 * (1 - np.cos(np.pi * t / T)) / 2
    v = 0.2 * np.pi / (2 * T) * np.sin(np.pi * t / T)
    a = 0.2 * (np.pi / T) ** 2 / 2 * np.cos(np.pi * t / T)
    zero = np.zeros_like(t)
    two = SetpointPath(DT, np.column_stack([x, zero]), np.column_stack([v, zero]), np.column_stack([a, zero]))
    three = SetpointPath(DT, np.column_stack([x, zero, zero + 1.2]), np.column_stack([v, zero, zero]),
                         np.column_stack([a, zero, zero]))
    r2 = simulate_spherical(two, t, length=1.2, mass=1.0)
    r3 = simulate_spherical(three, t, length=99.0, mass=1.0)  # the length comes from the path
    assert np.abs(r2.y - r3.y).max() < 1e-10


def test_hoisting_straight_down_keeps_the_load_below_the_pivot():
    t = np.arange(int(round(T / DT)) + 1) * DT
    plan = _plan()
    res = simulate_spherical(_path(0 * t, 0 * t, plan, t), t, length=1.0, mass=1.0)
    assert np.abs(res.y).max() < 1e-12
    assert np.abs(res.extra["z"] + plan.length(t)).max() < 1e-8  # the constraint |rho| = l(t)
    assert res.extra["constraint_max"] < 1e-8


def test_small_swing_follows_the_time_varying_linearisation():
    """A 1 mm swing while the rope is paid out and hauled in: the load obeys
    xL'' = -((g - l'')/l) xL (pivot at rest) up to O(theta^3) -- integrated here independently."""
    t = np.arange(int(round(T / DT)) + 1) * DT
    plan = _plan()
    amp = 1e-3
    res = simulate_spherical(_path(0 * t, 0 * t, plan, t), t, length=1.0, mass=1.0,
                             rho0=[amp, 0.0, -np.sqrt(1.0 - amp**2)])

    def rhs(tt, s):
        l, _, acc = plan.derivatives(np.array([tt]), 3)
        return [s[1], -((G - acc[0]) / l[0]) * s[0]]

    lin = solve_ivp(rhs, (0, T), [amp, 0.0], t_eval=t, rtol=1e-11, atol=1e-14, method="DOP853")
    err = np.abs(res.y[:, 0] - lin.y[0]).max()
    assert err < 2e-8, err  # theta^2 ~ 1e-6 of the 1 mm swing (and 2e-11 for the integrators)
    # and the varying rope matters: the frozen-length linearisation is far off
    frozen = solve_ivp(lambda tt, s: [s[1], -G * s[0]], (0, T), [amp, 0.0], t_eval=t, rtol=1e-11, atol=1e-14)
    assert np.abs(res.y[:, 0] - frozen.y[0]).max() > 100 * err


def test_mujoco_slide_joint_is_the_spherical_pendulum():
    """MuJoCo's crane with a slide joint along the rope, driven by the hoist path, against the
    spherical-pendulum ODE with the rope-length constraint (two independent formulations)."""
    pytest.importorskip("mujoco")
    from gltrack.verify.mjsim import simulate_mujoco

    t = np.arange(int(round(T / DT)) + 1) * DT
    plan = _plan()
    d = plan.derivatives(t, 3)
    x = 0.2 * (1 - np.cos(np.pi * t / T)) / 2
    v = 0.2 * np.pi / (2 * T) * np.sin(np.pi * t / T)
    a = 0.2 * (np.pi / T) ** 2 / 2 * np.cos(np.pi * t / T)
    z = np.zeros_like(t)
    path = SetpointPath(DT, np.column_stack([x, z, d[0]]), np.column_stack([v, z, d[1]]),
                        np.column_stack([a, z, d[2]]))
    te = np.arange(int(round((T + 2) / DT)) + 1) * DT
    s = simulate_spherical(path, te, length=1.0, mass=0.5)
    m = simulate_mujoco(path, te, length=1.0, mass=0.5)
    assert m.extra["pivot_error_max"] < 1e-7  # trolley and rope length follow the path
    assert np.abs(s.y - m.y).max() < 1e-6  # measured 1.4e-8 m
    assert np.abs(s.extra["z"] - m.extra["z"]).max() < 1e-6


def test_energy_balance_with_the_hoist_working():
    """A 0.2 rad swing (far from small-angle) while the rope is paid out and hauled in, pivot at
    rest: the load's energy changes by exactly the work of the rope tension, ``dE/dt = -T l'``
    with ``T = m lam l`` from the simulated state."""
    from scipy.integrate import cumulative_trapezoid

    t = np.arange(int(round(T / DT)) + 1) * DT
    plan = _plan()
    path = _path(0 * t, 0 * t, plan, t)
    mass, th = 0.5, 0.2
    te = np.linspace(0.0, T, 12001)
    res = simulate_spherical(path, te, length=1.0, mass=mass, rho0=[np.sin(th), 0.0, -np.cos(th)])
    rho, w = res.extra["rho"], res.extra["w"]
    lv, dl, al = (c[:, 2] for c in path.sample(te))
    # the multiplier on the constraint manifold (Baumgarte terms vanish there)
    lam = (rho[:, 2] * -G + np.sum(w * w, axis=1) - dl**2 - lv * al) / np.sum(rho * rho, axis=1)
    energy = 0.5 * mass * np.sum(w * w, axis=1) + mass * G * rho[:, 2]
    work = cumulative_trapezoid(-mass * lam * lv * dl, te, initial=0.0)
    assert np.abs(work).max() > 1.0  # J: the hoist does real work
    assert np.abs(energy - energy[0] - work).max() < 1e-5 * mass * G  # trapezoid error ~1e-6 J
