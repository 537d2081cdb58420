"""ZV/ZVD shapers: the analytic residual-vibration properties, checked by simulation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gltrack.core.hermite import SetpointPath
from gltrack.core.model import crane2d
from gltrack.verify.shaping import crane_mode, design, shape_samples
from gltrack.verify.simulate import simulate_linear

G = 9.81


def test_impulses_sum_to_one_and_sit_at_half_periods():
    w = 2.5
    for kind, m in (("zv", 2), ("zvd", 3)):
        s = design(kind, w, 0.1)
        assert len(s.amplitudes) == m and sum(s.amplitudes) == pytest.approx(1.0)
        wd = w * math.sqrt(1 - 0.01)
        assert np.allclose(np.diff(s.times), math.pi / wd)
    with pytest.raises(ValueError):
        design("zvdd", 1.0)


@pytest.mark.parametrize("r", [0.8, 0.95, 1.0, 1.1])
def test_residual_ratio_formula_matches_the_textbook_closed_forms(r):
    s_zv, s_zvd = design("zv", 1.0), design("zvd", 1.0)
    c = abs(math.cos(math.pi * r / 2))
    assert s_zv.residual_ratio(r) == pytest.approx(c, abs=1e-12)
    assert s_zvd.residual_ratio(r) == pytest.approx(c * c, abs=1e-12)


def _residual_amplitude(length, cmd, dt, b=0.0, m=1.0):
    model = crane2d(length, m, b, G)
    n = len(cmd)
    path = SetpointPath(dt, np.column_stack([cmd, 0 * cmd]), mode="linear")
    t = np.arange(n + int(2.5 / dt)) * dt  # more than a period after the move
    res = simulate_linear(model, path, np.zeros(4), t)
    after = t > t[n - 1]
    return np.abs(res.x[after, 0] - res.u[after, 0]).max()


@pytest.mark.parametrize("kind", ["zv", "zvd"])
@pytest.mark.parametrize("r", [1.0, 1.1, 0.9])
def test_shaped_move_leaves_the_predicted_fraction_of_sway(kind, r):
    # a ramp move 0 -> 0.3 m; the pendulum's true frequency is r times the design frequency:
    # residual sway (shaped / unshaped) = |cos(pi r / 2)| (ZV), cos^2 (ZVD).  The design half
    # period is 1 s and the ramp starts and ends on the grid, so every kink of the shaped
    # command is a sample and its linear interpolation is exact.
    w0 = math.pi
    l_design = G / w0**2
    l_true = l_design / r**2
    dt = 0.01
    times = np.array([0.5, 0.5 + 0.3 / 0.25])
    wps = np.array([[0.0], [0.3]])
    t_end = times[-1] + 0.5
    sh = design(kind, w0)
    _, shaped = shape_samples(sh, times, wps, dt, t_end)
    plain = np.interp(np.arange(len(shaped)) * dt, times, wps[:, 0])[:, None]  # the bare ramp
    n = max(len(shaped), len(plain))
    pad = lambda c: np.concatenate([c[:, 0], np.full(n - len(c), c[-1, 0])])  # noqa: E731
    a_shaped = _residual_amplitude(l_true, pad(shaped), dt)
    a_plain = _residual_amplitude(l_true, pad(plain), dt)
    expect = sh.residual_ratio(math.sqrt(G / l_true))
    assert a_plain > 1e-2
    assert a_shaped / a_plain == pytest.approx(expect, abs=2e-4)
    if r == 1.0:
        assert a_shaped < 1e-5 * a_plain


def test_damped_design_cancels_damped_sway():
    l, m, b = 1.0, 0.5, 0.4
    w, z = crane_mode(l, m, b, G)
    assert z == pytest.approx(b / m / (2 * w))
    dt = 0.01
    times = np.array([0.2, 1.4])
    wps = np.array([[0.0], [0.3]])
    for kind in ("zv", "zvd"):
        _, cmd = shape_samples(design(kind, w, z), times, wps, dt, times[-1] + 0.2)
        undamped_design = design(kind, w, 0.0)
        _, cmd0 = shape_samples(undamped_design, times, wps, dt, times[-1] + 0.2)
        assert _residual_amplitude(l, cmd[:, 0], dt, b, m) < 0.1 * _residual_amplitude(l, cmd0[:, 0], dt, b, m)
