"""Setpoint interpolation (linear, cubic and quintic Hermite) against polynomials it must reproduce."""

from __future__ import annotations

import numpy as np
import pytest

from gltrack.core.hermite import SetpointPath


def _poly(c, t, d=0):
    return np.polyval(np.polyder(c, d) if d else c, t)


@pytest.mark.parametrize("mode,deg", [("linear", 1), ("cubic", 3), ("quintic", 5)])
def test_interpolation_reproduces_polynomials_of_its_degree(mode, deg):
    rng = np.random.default_rng(deg)
    c = rng.normal(size=deg + 1)
    dt = 0.1
    tk = np.arange(11) * dt
    path = SetpointPath(dt, _poly(c, tk)[:, None], _poly(c, tk, 1)[:, None], _poly(c, tk, 2)[:, None], mode)
    ts = np.linspace(0.001, tk[-1] - 0.001, 257)
    P, V, A = path.sample(ts)
    assert np.allclose(P[:, 0], _poly(c, ts), atol=1e-12)
    assert np.allclose(V[:, 0], _poly(c, ts, 1), atol=1e-10)
    if mode != "linear":
        assert np.allclose(A[:, 0], _poly(c, ts, 2), atol=1e-8)
    # scalar calls agree with the vectorised ones
    p, v, a = path(ts[100])
    assert p[0] == pytest.approx(P[100, 0], abs=1e-14) and v[0] == pytest.approx(V[100, 0], abs=1e-12)


def test_quintic_acceleration_is_continuous_and_hits_the_written_values():
    rng = np.random.default_rng(0)
    n, dt = 30, 0.02
    pos, vel, acc = rng.normal(size=(n, 2)), rng.normal(size=(n, 2)), rng.normal(size=(n, 2))
    path = SetpointPath(dt, pos, vel, acc, "quintic")
    for k in range(1, n - 1):
        # the polynomials on both sides of sample k meet it with its position, velocity, acceleration
        for seg in (k - 1, k):
            p, v, a = path.segment(seg, k * dt)
            assert np.allclose(p, pos[k], atol=1e-12)
            assert np.allclose(v, vel[k], atol=1e-9)
            assert np.allclose(a, acc[k], atol=1e-6)


def test_one_axis_path_accepts_a_plain_sequence():
    p = SetpointPath(0.1, [0.0, 1.0, 2.0], mode="linear")
    assert p.q == 1 and p(0.15)[0][0] == pytest.approx(1.5)
