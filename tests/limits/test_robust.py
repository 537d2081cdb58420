"""Robust programs (``robust:``, :mod:`gltrack.limits.robust`).

Truth: an independent CVXPY model of the same QP (each scenario its own copy of the
hard-limit QP's unknowns, the inputs tied by equalities, the crane's residual written with
the pendulum's sway amplitude, not the modal code); the nominal program (one scenario at
the nominal value is the hard-limit program without limits, and the GLS program to its
discretisation error); ODE integration of the written setpoints on perturbed models
(:func:`gltrack.verify.simulate.simulate_linear`) for the paper-crane target of issue 15.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from support.cli import invoke
from support.limits import PAPER_MODEL, PAPER_REF
from support.paper import ROOT
from support.systems import random_stable_system

from gltrack.compile.compiler import compile_problem
from gltrack.core.hermite import SetpointPath
from gltrack.core.model import LinearModel, crane2d
from gltrack.errors import IllPosedError, LimitUnattainable, SpecError
from gltrack.gls.driver import solve_accepted
from gltrack.gls.problem import TrackingProblem
from gltrack.limits.checks import LimitSet, limit_set
from gltrack.limits.hard import build_qp, solve_hard
from gltrack.limits.robust import _solve_once, free_residual, residual_bound, residual_groups, solve_robust
from gltrack.spec.build import compile_spec, load_spec, parse_spec, robust_setup
from gltrack.verify.simulate import simulate_linear

ROBUST = "robust:\n  params: {length: ['-20%', '+20%']}\n  residual: 0.005\n"
WEIGHTS = "weights: {mu1: 0.5e-3, mu2: 0.5e-3}\n"
LIMITS = "limits: {velocity: 1.0, acceleration: 8.0}\n"


def _spec(robust: str = ROBUST, dt: float = 0.01, limits: str = LIMITS, weights: str = WEIGHTS):
    text = f"name: rb\n{PAPER_MODEL}{PAPER_REF.replace('dt: 0.01', f'dt: {dt}')}{weights}{limits}{robust}"
    spec, lines = parse_spec(text, "rb.yaml")
    return spec, lines, compile_spec(spec, lines, "rb.yaml"), robust_setup(spec, lines, "rb.yaml")


# --------------------------------------------------------------------------- the spec


@pytest.mark.parametrize("block, where, words", [
    ("robust:\n  params: {rope: [-20%, +20%]}\n", "robust.params.rope", "unknown model parameter"),
    ("robust:\n  params: {length: [-20%, 'x%']}\n", "robust.params", "neither a number nor a percentage"),
    ("robust:\n  params: {length: [1.5, 1.0]}\n", "robust.params.length", "lo <= hi"),
    ("robust:\n  params: {length: [-120%, 0%]}\n", "robust.params.length", "not a valid crane"),
    ("robust:\n  params: {length: [-20%, 20%]}\n  objective: max\n", "robust.objective", "must be one of"),
    ("robust:\n  params: {length: [-20%, 20%]}\n  residual: -1\n", "robust.residual", "must be >"),
    ("robust:\n  params: {length: [-20%, 20%]}\n  scenarios: 0\n", "robust.scenarios", "must be >="),
    ("robust:\n  params: {length: [-20%, 20%]}\n  sceanrios: 3\n", "robust.sceanrios", "did you mean 'scenarios'"),
])
def test_robust_block_errors_are_located(tmp_path, block, where, words):
    path = tmp_path / "bad.yaml"
    path.write_text(f"name: bad\n{PAPER_MODEL}{PAPER_REF}{WEIGHTS}{block}")
    with pytest.raises(SpecError) as exc:
        load_spec(path)
    msg = str(exc.value)
    assert where in msg and words in msg and "\n" not in msg, msg
    assert msg.startswith(f"{path}:") and msg.split(":")[1].isdigit(), msg  # file:line: key: message


@pytest.mark.slow
def test_auto_weights_are_the_nominal_search(tmp_path):
    """``weights: auto`` with ``robust:``: the weights are those the nominal program's search
    picks (the spec without ``robust:``, compiled on its own), the robust program is solved
    with them, and the limits hold on the written setpoints (checked here from the arrays)."""
    text = f"{PAPER_MODEL}{PAPER_REF.replace('dt: 0.01', 'dt: 0.02')}weights: auto\n{LIMITS}"
    (tmp_path / "rb.yaml").write_text(f"name: rb\n{text}{ROBUST}")
    (tmp_path / "nom.yaml").write_text(f"name: nom\n{text}")
    res = compile_problem(load_spec(tmp_path / "rb.yaml"))
    nom = compile_problem(load_spec(tmp_path / "nom.yaml"))
    w, wn = res.report["weights"], nom.report["weights"]
    assert w["mode"] == "auto" and "nominal program" in w["for"]
    assert (w["tau"], w["mu1"], w["mu2"]) == (wn["tau"], wn["mu1"], wn["mu2"])
    assert w["mu1"] == pytest.approx(w["tau"]) and w["mu2"] == pytest.approx(w["tau"] ** 2)
    # the robust program was solved with them: its nominal-model figures are not the nominal program's
    rb = res.report["robust"]
    assert rb["nominal"]["rms_error"] > 5 * nom.report["metrics"]["rms_error"]
    assert rb["worst_residual_range"]["bound"] <= 0.005 * (1 + 1e-4)
    du = res.solution.du
    assert res.ok and np.abs(du[1]).max() <= 1.0 * (1 + 1e-9) and np.abs(du[2]).max() <= 8.0 * (1 + 1e-9)
    c = load_spec(tmp_path / "rb.yaml")
    r = c.robust
    direct = solve_robust(replace(c.problem, mus=(w["mu1"], w["mu2"])), r.models,
                          limit_set(c.spec.limits, c.problem.model.inputs), residual=r.residual, values=r.values,
                          check_models=r.check_models, check_values=r.check_values, dense_models=r.dense_models,
                          dense_values=r.dense_values, dense_shape=r.dense_shape, model_at=r.model_at)
    assert np.abs(direct.solution.du[0] - du[0]).max() <= 1e-9


def test_relative_and_absolute_ranges_and_grid():
    _, _, _, rb = _spec("robust:\n  params: {length: ['-20%', '+20%'], mass: [0.3, 0.5]}\n  scenarios: 3\n")
    assert rb.names == ("length", "mass")
    assert len(rb.values) == 9 and len(rb.check_values) == 0  # no residual: no points between
    lengths = sorted({v["length"] for v in rb.values})
    assert np.allclose(lengths, [1.316 * 0.8, 1.316, 1.316 * 1.2])
    assert sorted({v["mass"] for v in rb.values}) == [0.3, 0.4, 0.5]
    assert {md.params["length"] for md in rb.models} == set(lengths)
    _, _, _, rb = _spec()
    # residual: also the 12 quarter points between the scenarios (none of them a scenario)
    assert len(rb.values) == 5 and len(rb.check_values) == 12
    scen = np.array([v["length"] for v in rb.values])
    quarters = np.linspace(scen[0], scen[-1], 17)
    assert np.allclose(sorted(v["length"] for v in rb.check_values), np.delete(quarters, np.arange(0, 17, 4)))
    # the dense grid where the bound is verified: 12 per interval, over the whole range
    assert rb.dense_shape == (49,) and len(rb.dense_models) == 49
    assert np.allclose([v["length"] for v in rb.dense_values], np.linspace(0.8, 1.2, 49) * 1.316)
    _, _, _, rb = _spec(ROBUST + "  scenarios: 1\n")  # one scenario: the bound is still the range's
    assert rb.dense_shape == (13,) and rb.dense_values[0]["length"] == pytest.approx(0.8 * 1.316)
    _, _, _, rb = _spec("robust:\n  params: {length: ['-20%', '+20%'], mass: [0.3, 0.5]}\n  scenarios: 5\n"
                        "  residual: 0.005\n")
    assert rb.dense_shape == (41, 41)  # 12 per interval would be 49 x 49 > 2000: 10


def test_linear_model_params_are_re_evaluated():
    text = ("name: lin\nmodel:\n  type: linear\n  params: {k: 4.0}\n  states: [x, v]\n  inputs: [u]\n"
            "  A: [[0, 1], ['-k', -0.4]]\n  B: [[0], ['k']]\n  outputs: [x]\n"
            "reference:\n  dt: 0.02\n  dwell: [1.0, 1.0]\n  waypoints: [[0], [0.5]]\n  speeds: 0.5\n"
            "weights: {mu1: 0.01, mu2: 0.01}\nrobust:\n  params: {k: [-25%, +25%]}\n  scenarios: 3\n"
            "  residual: 0.002\n")
    spec, lines = parse_spec(text, "lin.yaml")
    prob = compile_spec(spec, lines, "lin.yaml")
    rb = robust_setup(spec, lines, "lin.yaml")
    assert [md.A[1, 0] for md in rb.models] == [-3.0, -4.0, -5.0]
    assert [md.B[1, 0] for md in rb.models] == [3.0, 4.0, 5.0]
    res = solve_robust(prob, rb.models, LimitSet(prob.model.inputs), residual=rb.residual, values=rb.values,
                       check_models=rb.check_models, check_values=rb.check_values)
    for sc in res.scenarios + res.info["residual_checks"]:
        assert sc["residual"] <= 0.002 * (1 + 1e-5)
        assert sc["residual_bound"] <= 0.002 * (1 + 1e-5)


# --------------------------------------------------------------------------- the residual bound


def test_crane_residual_bound_is_the_sway_amplitude():
    md = crane2d(1.3, 0.4)
    w = np.sqrt(9.81 / 1.3)
    e = np.array([0.003, -0.01, 0.002, 0.004])  # load offsets and velocities (trolley at rest)
    amp = np.hypot(np.hypot(e[0], e[1] / w), np.hypot(e[2], e[3] / w))
    assert residual_bound(residual_groups(md), e) == pytest.approx(amp, rel=1e-12)
    one = np.array([0.003, -0.01, 0.0, 0.0])  # one axis: the bound is the exact largest distance
    assert free_residual(md, one) == pytest.approx(residual_bound(residual_groups(md), one), rel=1e-5)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_residual_bound_holds_for_random_stable_models(seed):
    A, B, C = random_stable_system(seed, 4, 2)
    md = LinearModel(A, B, C, ("a", "b", "c", "d"), ("u1", "u2"), ("y1", "y2"))
    e = np.random.default_rng(seed).normal(size=4)
    bound = residual_bound(residual_groups(md), e)
    assert free_residual(md, e) <= bound * (1 + 1e-9)
    assert np.linalg.norm(C @ e) <= bound * (1 + 1e-9)


def test_residual_refused_for_a_drifting_model():
    md = LinearModel(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]),
                     ("x", "v"), ("u",), ("x",))
    with pytest.raises(IllPosedError, match="defective"):
        residual_groups(md)


# --------------------------------------------------------------------------- nominal property


def test_one_scenario_at_the_nominal_value_is_the_nominal_program():
    spec, lines, prob, rb = _spec("robust:\n  params: {length: [0%, 0%]}\n  scenarios: 1\n", dt=0.01, limits="")
    res = solve_robust(prob, rb.models, LimitSet(prob.model.inputs), values=rb.values)
    hard = solve_hard(prob, LimitSet(prob.model.inputs))  # the hard-limit program, no limit active
    scale = np.abs(hard.solution.u).max()
    assert np.abs(res.solution.u - hard.solution.u).max() <= 1e-7 * scale
    assert np.abs(res.solution.du[2] - hard.solution.du[2]).max() <= 1e-6 * np.abs(hard.solution.du[2]).max()
    gls = solve_accepted(prob, "sparse")  # the GLS program: to its discretisation error at 10 ms
    assert np.abs(res.solution.u - gls.u).max() <= 1e-6
    assert res.scenarios[0]["rms_error"] == pytest.approx(res.nominal["rms_error"], rel=1e-9)


# --------------------------------------------------------------------------- independent CVXPY model


def _cvxpy_robust(prob, models, lset, residual, objective="mean"):
    cp = pytest.importorskip("cvxpy")
    ref = prob.reference
    n = ref.n
    qps = [build_qp(TrackingProblem(md, ref, prob.mus, prob.support), lset) for md in models]
    g = qps[0].grid
    p, nz = g.p, g.nz
    state = np.zeros(g.size, bool)
    state[(np.arange(n)[:, None] * nz + np.arange(p)).ravel()] = True
    vs = [cp.Variable(g.size) for _ in models]
    cons = []
    costs = []
    for s, (qp, v) in enumerate(zip(qps, vs)):
        A = qp.Aeq.toarray()
        rows = []
        for i in range(A.shape[0]):
            j = int(np.nonzero(A[i])[0][0]) if i >= qp.dyn_rows else -1
            last_state = i >= qp.dyn_rows and state[j] and j >= (n - 1) * nz
            if not (residual is not None and last_state):
                rows.append(i)
        cons.append(qp.Aeq[rows] @ v == qp.beq[rows])
        if s:
            cons.append(v[~state] == vs[0][~state])  # one input for all
        L = models[s].params["length"]
        w = np.sqrt(models[s].params["gravity"] / L)
        x_end = v[(n - 1) * nz + np.arange(p)]
        xf = np.zeros(p)
        xf[[0, 2]] = ref.xi[-1]
        if residual is not None:  # sway amplitudes of both axes: |(ex, evx / w, ey, evy / w)| <= residual
            cons.append(cp.norm(cp.multiply(np.array([1, 1 / w, 1, 1 / w]), x_end - xf)) <= residual)
        Psym = 0.5 * (qp.P + qp.P.T)
        costs.append(0.5 * cp.quad_form(v, cp.psd_wrap(Psym)) + qp.c @ v + qp.const)
    if qps[0].Ain.shape[0]:
        cons.append(qps[0].Ain @ vs[0] <= qps[0].bin)
    # worst: the penalty is the same in every scenario (one input), so max_s (J_s + J_pen) = J_pen + max_s J_s
    goal = sum(costs) / len(models) if objective == "mean" else cp.maximum(*costs)
    problem = cp.Problem(cp.Minimize(goal), cons)
    tol = 1e-11 if objective == "mean" else 1e-8  # the epigraph form stalls at 1e-11
    extra = {} if objective == "mean" else {"static_regularization_constant": 1e-7}
    problem.solve(solver="CLARABEL", tol_gap_abs=tol, tol_gap_rel=tol, tol_feas=tol, max_iter=400, **extra)
    assert problem.status in ("optimal", "optimal_inaccurate"), problem.status
    return problem.value, np.asarray(vs[0].value)


def test_against_an_independent_cvxpy_model():
    spec, lines, prob, rb = _spec("robust:\n  params: {length: ['-20%', '+20%']}\n  scenarios: 3\n"
                                  "  residual: 0.005\n", dt=0.05)
    lset = limit_set(spec.limits, prob.model.inputs)
    res = solve_robust(prob, rb.models, lset, residual=rb.residual, values=rb.values)  # no midpoints here
    value, v0 = _cvxpy_robust(prob, rb.models, lset, rb.residual)
    assert res.objective == pytest.approx(value, rel=1e-6)  # measured 8e-8
    qp = build_qp(prob, lset)
    u_cvx = v0.reshape(-1)[:qp.grid.n * qp.grid.nz].reshape(qp.grid.n, qp.grid.nz)[:, qp.grid.p:qp.grid.p + 2]
    # the cost is flat to 1e-8 along some input directions (small weights): measured 2.7e-4 relative
    assert np.abs(res.solution.u - u_cvx).max() <= 1e-3 * np.abs(u_cvx).max()
    for sc in res.scenarios:
        assert sc["residual_bound"] <= 0.005 * (1 + 1e-6)


def test_worst_objective_against_the_cvxpy_model():
    spec, lines, prob, rb = _spec("robust:\n  params: {length: ['-20%', '+20%']}\n  scenarios: 3\n"
                                  "  objective: worst\n  residual: 0.005\n", dt=0.05)
    lset = limit_set(spec.limits, prob.model.inputs)
    worst = solve_robust(prob, rb.models, lset, objective="worst", residual=rb.residual, values=rb.values)
    mean = solve_robust(prob, rb.models, lset, objective="mean", residual=rb.residual, values=rb.values)
    value, _ = _cvxpy_robust(prob, rb.models, lset, rb.residual, objective="worst")
    assert worst.info["scenario_count"] == 3 and len(worst.scenarios) == 3  # whatever the active set
    # CVXPY's epigraph solve stops short (Clarabel through CVXPY reaches only 6 % above): its
    # point is feasible for the same problem, so it bounds the optimum from above
    assert worst.objective <= value * (1 + 1e-6)
    assert worst.vector[-1] == pytest.approx(worst.info["worst_tracking_cost"], rel=1e-6)  # the epigraph is tight
    for sc in worst.scenarios:  # feasible: the residual of the written input, by ODE integration
        _, resid = _simulate(prob, worst.solution, sc["params"]["length"])
        assert resid <= 0.005 * (1 + 1e-3)
    # each program is optimal for its own objective
    assert worst.info["worst_tracking_cost"] <= mean.info["worst_tracking_cost"] * (1 + 1e-6)
    assert mean.info["mean_tracking_cost"] <= worst.info["mean_tracking_cost"] * (1 + 1e-6)


def test_worst_active_set_equals_the_full_epigraph():
    """``objective: worst`` solves the epigraph on an active set of scenarios (first the grid's
    corners) and adds those above the worst: the result is the full epigraph program's (every
    scenario's J_s <= t).  The scenarios are labelled so that the worst one (the shortest rope)
    is not a corner: the exchange has to add it."""
    spec, lines, prob, rb = _spec(dt=0.05)
    lset = limit_set(spec.limits, prob.model.inputs)
    L0 = prob.model.params["length"]
    models = [crane2d(L0 * f, 0.419) for f in (1.0, 1.2, 0.8)]
    labels = [{"k": 0.0}, {"k": 2.0}, {"k": 1.0}]
    ex = solve_robust(prob, models, lset, objective="worst", residual=0.005, values=labels)
    full = _solve_once(prob, models, lset, objective="worst", residual=0.005, values=labels)
    assert ex.info["worst_rounds"] >= 1 and ex.info["active_scenarios"] == 3 and ex.info["scenario_count"] == 3
    assert ex.objective == pytest.approx(full.objective, rel=1e-6)
    assert ex.info["worst_tracking_cost"] == pytest.approx(full.info["worst_tracking_cost"], rel=1e-6)
    assert [sc["params"] for sc in ex.scenarios] == labels
    for a, b in zip(ex.scenarios, full.scenarios):
        assert a["tracking_cost"] == pytest.approx(b["tracking_cost"], rel=1e-5)
    # without a residual bound the passive scenarios end at rest (rows of their end map)
    ex0 = solve_robust(prob, models, lset, objective="worst", values=labels)
    full0 = _solve_once(prob, models, lset, objective="worst", values=labels)
    assert ex0.objective == pytest.approx(full0.objective, rel=1e-6)
    assert max(sc["residual"] for sc in ex0.scenarios) <= 1e-6
    # a shorter range whose worst is a corner: one solve, the corners only
    two = solve_robust(prob, models[:2], lset, objective="worst", residual=0.005, values=labels[:2])
    assert two.info["worst_rounds"] == 0 and two.info["scenario_count"] == 2


# --------------------------------------------------------------------------- hold and the paper target


def _simulate(prob, sol, length):
    ref = prob.reference
    md = crane2d(length, 0.419)
    x0 = np.zeros(4)
    x0[[0, 2]] = ref.xi[0]
    sim = simulate_linear(md, SetpointPath(ref.dt, sol.du[0], sol.du[1], sol.du[2]), x0, sol.t)
    xf = np.zeros(4)
    xf[[0, 2]] = ref.xi[-1]
    rms = float(np.sqrt(np.mean(np.sum((sim.y - ref.xi) ** 2, axis=1))))
    return rms, free_residual(md, sim.x[-1] - xf)


def _sway_amplitude(prob, sol, length):
    """The crane's sway amplitude after the end, ``hypot`` of both axes' ``hypot(e, e'/w)``,
    from an ODE integration of the written setpoints (not the modal code)."""
    ref = prob.reference
    md = crane2d(length, 0.419)
    x0 = np.zeros(4)
    x0[[0, 2]] = ref.xi[0]
    sim = simulate_linear(md, SetpointPath(ref.dt, sol.du[0], sol.du[1], sol.du[2]), x0, sol.t)
    e = sim.x[-1].copy()
    e[[0, 2]] -= ref.xi[-1]
    w = np.sqrt(9.81 / length)
    return float(np.hypot(np.hypot(e[0], e[1] / w), np.hypot(e[2], e[3] / w)))


@pytest.mark.slow
def test_residual_bound_holds_between_the_constraint_points():
    """The exchange rounds: with them the sway amplitude of the written setpoints (ODE) stays
    within the bound on 39 lengths off every grid (no scenario, quarter or dense point);
    without them (the bound at the scenarios and the quarter points between them only) it does
    not, and with the midpoints only it rises to about 5.16 mm between 1.0 and 1.05 of nominal."""
    spec, lines, prob, rb = _spec(dt=0.01)
    lset = limit_set(spec.limits, prob.model.inputs)
    kw = dict(residual=rb.residual, values=rb.values, check_models=rb.check_models, check_values=rb.check_values)
    res = solve_robust(prob, rb.models, lset, dense_models=rb.dense_models, dense_values=rb.dense_values,
                       dense_shape=rb.dense_shape, model_at=rb.model_at, **kw)
    old = solve_robust(prob, rb.models, lset, **kw)  # the quarter points, no exchange
    mid = [i for i in range(len(rb.check_values)) if i % 3 == 1]  # the midpoints of the quarters
    kw_mid = dict(kw, check_models=[rb.check_models[i] for i in mid], check_values=[rb.check_values[i] for i in mid])
    old_mid = solve_robust(prob, rb.models, lset, **kw_mid)
    L0 = prob.model.params["length"]
    offs = np.linspace(0.8, 1.2, 41)[1:-1] + 0.2 / 480  # between the dense points
    assert np.abs(offs[:, None] - np.linspace(0.8, 1.2, 49)[None, :]).min() > 1e-4
    after = [_sway_amplitude(prob, res.solution, L0 * f) for f in offs]
    before = [_sway_amplitude(prob, old.solution, L0 * f) for f in offs]
    before_mid = [_sway_amplitude(prob, old_mid.solution, L0 * f) for f in offs]
    assert max(after) <= 0.005 * (1 + 1e-4), max(after)
    assert max(before) > 0.005 * (1 + 1e-3), max(before)  # the quarter points alone are not enough
    assert max(before_mid) > 0.005 * 1.02, max(before_mid)  # nor, by more, the midpoints alone
    rng = res.info["worst_residual_range"]
    assert rng["exchange_rounds"] >= 1 and rng["bound"] <= 0.005 * (1 + 1e-4)
    assert max(after) <= rng["bound"] * (1 + 1e-4)  # the refined peaks are the largest


def test_exchange_refuses_a_bound_it_cannot_keep():
    """Rounds capped at zero: the broken bound between the scenarios is refused with the figure."""
    spec, lines, prob, rb = _spec(dt=0.02)
    with pytest.raises(LimitUnattainable, match=r"cannot be kept over the whole parameter range.*length = "):
        solve_robust(prob, rb.models, limit_set(spec.limits, prob.model.inputs), residual=rb.residual,
                     values=rb.values, check_models=[], dense_models=rb.dense_models, dense_values=rb.dense_values,
                     dense_shape=rb.dense_shape, max_rounds=0)


def test_hold_bounds_the_input_during_the_dwells():
    spec, lines, prob, rb = _spec(ROBUST + "  hold: 0.01\n", dt=0.02)
    res = solve_robust(prob, rb.models, limit_set(spec.limits, prob.model.inputs), residual=rb.residual,
                       hold=rb.hold, values=rb.values, check_models=rb.check_models)
    ref = prob.reference
    path = SetpointPath(ref.dt, res.solution.du[0], res.solution.du[1], res.solution.du[2])
    t0, t1 = ref.waypoint_times[0], ref.waypoint_times[-1]
    for a, b, y in ((0.0, t0, ref.xi[0]), (t1, ref.t[-1], ref.xi[-1])):
        tt = np.linspace(a, b, 2001)  # the played signal between the samples too
        assert np.abs(path.sample(tt)[0] - y).max() <= 0.01 * (1 + 1e-6)
    assert res.info["dwell_excursion"] <= 0.01 * (1 + 1e-6)


@pytest.mark.slow
def test_paper_crane_target_of_issue_15(tmp_path):
    """±20 % rope length, residual 5 mm: worst residual over 13 lengths on the linear model
    within the bound (ZVD: 4.86 mm), nominal rms <= 26 mm, the limits met.  (The compile-time
    ratio is a benchmark figure, not asserted here: speed is measured in benchmarks.)"""
    spec_path = ROOT / "specs" / "paper-crane-robust.yaml"
    nominal = load_spec(ROOT / "specs" / "paper-crane.yaml")
    robust = load_spec(spec_path)
    results = {name: compile_problem(c) for name, c in (("nominal", nominal), ("robust", robust))}
    res = results["robust"]
    prob = robust.problem
    assert res.ok  # every limit of paper-crane.yaml met
    L0 = prob.model.params["length"]
    figs = [_simulate(prob, res.solution, L0 * f) for f in np.linspace(0.8, 1.2, 13)]
    worst = max(r for _, r in figs)
    rms = figs[6][0]
    assert worst <= 0.005 * (1 + 1e-4), worst
    assert worst <= 4.86e-3  # ZVD's 4.86 mm (gltrack verify --sweep's zvd_linear_residual_dev: 4.856 mm)
    assert rms <= 0.026, rms
    rep = res.report["robust"]
    assert rep["worst_residual"] <= 0.005 * (1 + 1e-4)
    assert len(rep["scenarios"]) == 5 and rep["objective"] == "mean"
    assert rep["nominal"]["rms_error"] == pytest.approx(rms, rel=1e-3)


def test_report_json_has_the_robust_block(tmp_path):
    spec = tmp_path / "rb.yaml"
    text = f"name: rb\n{PAPER_MODEL}{PAPER_REF.replace('dt: 0.01', 'dt: 0.02')}{WEIGHTS}{LIMITS}{ROBUST}"
    spec.write_text(text)
    code, out, err = invoke("compile", spec, "-o", tmp_path / "out")
    assert code == 0, err
    rep = json.loads((tmp_path / "out" / "rb" / "report.json").read_text())
    rb = rep["robust"]
    # the summary says what err is and what the bound gives (one line, wrapped by the console)
    said = " ".join(out.split())
    assert "rb: robust over length (5 scenarios, objective mean); err is the nominal model's" in said, out
    rng = rb["worst_residual_range"]
    assert (f"residual <= 5 mm over the range: worst {1e3 * rng['residual']:.3g} mm at length = "
            f"{rng['params']['length']:.4g} ({rng['points']} models checked") in said, out
    assert rb["objective"] == "mean" and rb["scenario_count"] == 5 and rb["residual_limit"] == 0.005
    assert {"rms_error", "max_error", "residual", "residual_bound", "dwell_excursion"} <= set(rb["nominal"])
    for sc in rb["scenarios"]:
        assert {"params", "rms_error", "max_error", "residual", "tracking_cost"} <= set(sc)
        assert sc["residual"] <= 0.005 * (1 + 1e-5)
    rng = rb["worst_residual_range"]
    assert rng["points"] == 49 + rng["refined"] and rng["grid"] == [49] and 0 <= rng["exchange_rounds"] <= 4
    # the midpoints, then the points each exchange round added
    assert len(rb["residual_checks"]) == 12 + len(rng["added"])
    assert [c["params"] for c in rb["residual_checks"][12:]] == rng["added"]
    assert rng["bound"] <= 0.005 * (1 + 1e-4) and rng["residual"] <= rng["bound"] * (1 + 1e-9)
    assert rb["worst_residual"] == pytest.approx(
        max([rng["residual"]] + [s["residual"] for s in rb["scenarios"] + rb["residual_checks"]]), rel=1e-9)
    assert rep["ok"] is True
