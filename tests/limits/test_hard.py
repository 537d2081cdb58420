"""limits.enforce: hard: the sparse convex QP."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse as sp
from support.cli import invoke
from support.limits import paper_spec, read_setpoints
from support.truth import zoh_tracking

from gltrack.core.model import crane2d, rest_state
from gltrack.core.reference import sample_path
from gltrack.gls.driver import solve
from gltrack.gls.problem import TrackingProblem
from gltrack.limits.checks import LimitSet, limit_set
from gltrack.limits.hard import build_qp, solve_hard
from gltrack.spec.build import load_spec

PAPER_W = [[0, 0], [0.30, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]]
PAPER_V = [0.25, 0.2, 0.25, 0.2]


def paper_problem(dt=0.01, mus=(0.5e-3, 0.5e-3)):
    return TrackingProblem(crane2d(1.316, 0.419), sample_path(PAPER_W, PAPER_V, [1.5, 1.5], dt), mus, 7)


def rms(problem, sol):
    e = np.linalg.norm(sol.x @ problem.model.C.T - problem.reference.xi, axis=1)
    return float(np.sqrt(np.mean(e**2)))


def test_no_active_limit_reproduces_gls():
    """Discretise-then-optimise vs optimise-then-discretise: equal up to discretisation error.

    Bound justified by the independent ZOH truth (test below): on this case GLS is 2.6e-6 m
    and the QP 4.9e-6 m from the continuous optimum, so they can differ by ~7.5e-6 m.
    """
    pr = paper_problem()
    g = solve(pr)
    h = solve_hard(pr, LimitSet(pr.model.inputs)).solution
    assert np.abs(h.u - g.u).max() < 1e-5
    assert np.abs(h.du[1] - g.du[1]).max() < 1e-4
    assert np.abs(h.du[2] - g.du[2]).max() < 1e-2  # of a 5.9 m/s^2 peak
    assert rms(pr, h) == pytest.approx(rms(pr, g), rel=2e-3)
    # with limits that are not reached, the same
    lset = LimitSet(pr.model.inputs, {"velocity": {"xT": 2.0, "yT": 2.0}, "acceleration": {"xT": 20.0}})
    hl = solve_hard(pr, lset)
    assert hl.active == [] and np.abs(hl.solution.u - h.u).max() < 1e-12


def test_qp_and_gls_against_truth():
    pr = paper_problem(dt=0.02)
    F = 8
    fine = sample_path(PAPER_W, PAPER_V, [1.5, 1.5], 0.02 / F, n=(pr.reference.n - 1) * F + 1)
    m = pr.model
    x0, u0 = rest_state(m, fine.xi[0])
    xf, uf = rest_state(m, fine.xi[-1])
    _, d = zoh_tracking(m.A, m.B, m.C, pr.mus, fine.xi, 0.02 / F, x0, u0, xf, uf)
    ut = d[0][::F]
    g = solve(pr)
    h = solve_hard(pr, LimitSet(m.inputs)).solution
    eg, eh = np.abs(g.u - ut).max(), np.abs(h.u - ut).max()
    assert eg < 3e-5 and eh < 3e-5, (eg, eh)


@pytest.fixture(scope="module")
def paper_hard(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("hard")
    hard = paper_spec(tmp, "hard", "{mu1: 0.5e-3, mu2: 0.5e-3}",
                      "{velocity: 0.5, acceleration: 3.0, enforce: hard}")
    auto = paper_spec(tmp, "auto", "auto", "{velocity: 0.5, acceleration: 3.0}")
    code, out, err = invoke("compile", str(hard), str(auto), "--out", str(tmp / "out"), "-q")
    assert code == 0, err
    return tmp, hard


def test_hard_meets_limits_on_written_file(paper_hard):
    tmp, spec = paper_hard
    header, data = read_setpoints(tmp / "out" / "hard")
    for ax in ("xT", "yT"):
        assert np.abs(data[:, header.index(f"{ax}_vel")]).max() <= 0.5 + 1e-6
        assert np.abs(data[:, header.index(f"{ax}_acc")]).max() <= 3.0 + 1e-6
    rep = json.loads((tmp / "out" / "hard" / "report.json").read_text())
    auto = json.loads((tmp / "out" / "auto" / "report.json").read_text())
    assert rep["metrics"]["rms_error"] <= auto["metrics"]["rms_error"]
    h = rep["hard"]
    assert h["status"] == "Solved" and h["polished"] and h["verdict"] == "solved"
    act = {(a["quantity"], a["axis"]) for a in h["active"]}
    assert ("acceleration", "xT") in act and ("velocity", "xT") in act
    for a in h["active"]:
        for t0, t1 in a["intervals"]:
            assert 0 <= t0 <= t1 <= rep["duration"]
    # the limit is reached exactly where the report says it is active
    k = int(round(h["active"][0]["intervals"][0][0] / 0.01))
    q = h["active"][0]["quantity"]
    col = header.index(h["active"][0]["axis"] + ("_vel" if q == "velocity" else "_acc"))
    assert abs(data[k, col]) == pytest.approx(0.5 if q == "velocity" else 3.0, rel=1e-9)


def test_kkt_certificate():
    """Independent optimality check of the polished QP solution: multipliers from least squares
    on the stationarity condition, nonnegative on the active inequalities, all others slack."""
    pr = TrackingProblem(crane2d(1.316, 0.419), sample_path([[0, 0], [0.30, 0.1]], 0.3, [0.6, 0.6], 0.02),
                         (0.5e-3, 0.5e-3), 7)
    lset = LimitSet(pr.model.inputs, {"velocity": {"xT": 0.4, "yT": 0.4}, "acceleration": {"xT": 2.0, "yT": 2.0}})
    res = solve_hard(pr, lset)
    qp = build_qp(pr, lset)
    v = res.vector  # the QP's unknowns (knot states and input derivatives, interval jerks)
    slack = qp.bin - qp.Ain @ v
    assert slack.min() >= -1e-12 * np.abs(qp.bin).max()
    act = slack <= 1e-9 * np.abs(qp.bin)
    assert act.sum() > 10
    A = sp.vstack([qp.Aeq, qp.Ain[act]]).toarray()
    g = qp.P @ v + qp.c
    mult, *_ = np.linalg.lstsq(A.T, -g, rcond=None)
    r = A.T @ mult + g
    assert np.linalg.norm(r) <= 1e-8 * np.linalg.norm(g)
    lam = mult[qp.Aeq.shape[0]:]
    assert lam.min() >= -1e-8 * np.abs(lam).max()
    assert np.abs(qp.Aeq @ v - qp.beq).max() < 1e-12


def test_position_jerk_and_norm_limits():
    pr = paper_problem(dt=0.02)
    ax = pr.model.inputs
    rails = solve_hard(pr, LimitSet(ax, {}, {"yT": (-0.001, 0.15)}))
    u = rails.solution.u
    assert u[:, 1].max() <= 0.15 + 1e-12 and u[:, 1].min() >= -0.001 - 1e-12
    assert any(a["quantity"] == "position" and a["axis"] == "yT" for a in rails.active)
    jerk = solve_hard(pr, LimitSet(ax, {"jerk": {"xT": 30.0, "yT": 30.0}}))
    assert np.abs(jerk.solution.du[3]).max() <= 30.0 * (1 + 1e-9)
    norm = solve_hard(pr, LimitSet(ax, {"velocity": {"norm": 0.4}}, norm=True))
    speed = np.linalg.norm(norm.solution.du[1], axis=1)
    assert speed.max() <= 0.4 and speed.max() > 0.4 * (1 - 1e-5)
    assert norm.active and norm.active[0]["axis"] == "norm"


def test_forward_simulation_matches_prediction():
    """The predicted states are those of the model driven by the written input (independent
    integration of x' = A x + B u with u interpolated by a cubic spline)."""
    from scipy.integrate import solve_ivp
    from scipy.interpolate import CubicSpline

    pr = paper_problem(dt=0.02)
    lset = LimitSet(pr.model.inputs, {"acceleration": {"xT": 2.0, "yT": 2.0}})
    sol = solve_hard(pr, lset).solution
    A, B = pr.model.A, pr.model.B
    us = CubicSpline(sol.t, sol.u)
    sim = solve_ivp(lambda t, x: A @ x + B @ us(t), (0, sol.t[-1]), sol.x[0], t_eval=sol.t,
                    rtol=1e-10, atol=1e-12)
    assert np.abs(sim.y.T - sol.x).max() < 1e-4


def test_infeasible_is_exit_1(tmp_path):
    spec = tmp_path / "far.yaml"
    spec.write_text("model: {type: crane2d, params: {length: 1.0, mass: 1.0}}\n"
                    "reference: {dt: 0.02, dwell: 0.5, waypoints: [[0, 0], [1, 0]], speeds: 1.0}\n"
                    "weights: {mu1: 1.0e-3, mu2: 1.0e-3}\nlimits: {velocity: 0.1, enforce: hard}\n")
    code, _, err = invoke("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 1
    assert "hard limits cannot be met: the QP solver (Clarabel) reports the problem infeasible" in err
    assert not (tmp_path / "out" / "far").exists()


def test_rest_outside_rails_is_exit_1(tmp_path):
    spec = paper_spec(tmp_path, "rails", "{mu1: 0.5e-3, mu2: 0.5e-3}",
                      "{position: {xT: [0.01, 0.4]}, enforce: hard}", dt=0.02)
    code, _, err = invoke("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 1
    assert "position limit [0.01, 0.4] on xT cannot be met: the rest position at the start" in err


def test_hard_with_jerk_weight():
    pr = replace(paper_problem(dt=0.02), mus=(0.5e-3, 0.5e-3, 1e-4))
    res = solve_hard(pr, LimitSet(pr.model.inputs, {"acceleration": {"xT": 3.0, "yT": 3.0}}))
    s = res.solution
    assert np.abs(s.du[2]).max() <= 3.0 * (1 + 1e-9)
    for k in (1, 2):  # rest at both ends with zero acceleration; the jerk is the natural boundary value
        assert np.abs(s.du[k][[0, -1]]).max() < 1e-8


def test_spec_limit_set_roundtrip(tmp_path):
    spec = paper_spec(tmp_path, "rt", "{mu1: 0.5e-3, mu2: 0.5e-3}",
                      "{velocity: {xT: 0.5}, jerk: 40, position: {yT: [-0.1, 0.2]}, enforce: hard}")
    c = load_spec(spec)
    ls = limit_set(c.spec.limits, c.problem.model.inputs)
    assert ls.rates == {"velocity": {"xT": 0.5}, "jerk": {"xT": 40.0, "yT": 40.0}}
    assert ls.position == {"yT": (-0.1, 0.2)} and ls.enforce == "hard" and not ls.norm
