"""The cheaper error estimate (issue 13): one defect-correction step with the kept banded
factors, against the two-solve estimate it replaces (solve again with the stencil two points
longer), on the industrial suite and on seeded random systems; and the kept factorisation
against the factor-and-solve sweep."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from support.industrial import CASES
from support.systems import random_stable_system

from gltrack.constants import DISCRETISATION_TOLERANCE
from gltrack.core.model import LinearModel, crane2d
from gltrack.core.reference import sample_path
from gltrack.gls import banded
from gltrack.gls.driver import accept_discretisation, discretisation_error_estimate, solve_accepted
from gltrack.gls.problem import TrackingProblem
from gltrack.spec.build import load_spec


def paper(repeat: int = 1) -> TrackingProblem:
    """The paper's path repeated (both axes coupled in one system: the banded layer's input)."""
    pts = [[0.30, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]]
    ref = sample_path([[0, 0]] + pts * repeat, [0.25, 0.2, 0.25, 0.2] * repeat, (1.5, 1.5), 0.01)
    return TrackingProblem(crane2d(1.316, 0.419), ref, (0.5e-3, 0.5e-3))


def random_problem(seed: int, p: int, q: int) -> TrackingProblem:
    A, B, C = random_stable_system(seed, p, q)
    model = LinearModel(A, B, C, tuple(f"x{i}" for i in range(p)), tuple(f"u{i}" for i in range(q)),
                        tuple(f"y{i}" for i in range(q)))
    rng = np.random.default_rng(seed)
    wp = np.vstack([np.zeros(q), rng.uniform(-1, 1, (3, q))])
    ref = sample_path(wp, [0.5] * 3, (1.0, 1.0), 0.01)
    return TrackingProblem(model, ref, (float(10 ** rng.uniform(-2.5, -1)),) * 2)


def both_estimates(problem: TrackingProblem) -> tuple[dict, dict, dict]:
    """(solve figures with the defect step, the two-solve estimate, the estimate accepted)."""
    sol = solve_accepted(problem, estimate=True)
    raw = dict(sol.residuals)
    full = discretisation_error_estimate(problem, solve_accepted(problem))
    try:
        _, acc = accept_discretisation(problem, sol, None)
        accepted = acc.residuals
    except Exception:  # noqa: BLE001 - a refusal is a decision too
        accepted = {}
    return raw, full, accepted


def check_agreement(raw: dict, full: dict, accepted: dict) -> None:
    fe, rel = full["discretisation_error_estimate"], full["discretisation_error_rel"]
    q1, q2 = raw["defect_u_change"], raw["defect_u_second"]
    # above roundoff (1e-8 of the motion), where a second step confirms the first (the
    # iteration contracts), the one step is the second solve's figure within 25 %
    if rel > 1e-8 and q2 <= 0.5 * q1:
        assert 0.75 < q1 / fe < 1.25, (q1, fe)
    # the estimate taken without the second solve is never one the second solve would refuse
    if "discretisation_error_defect_check" in accepted:
        assert rel <= DISCRETISATION_TOLERANCE
        assert accepted["discretisation_error_estimate"] == q1


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_defect_step_matches_second_solve_on_the_industrial_suite(tmp_path, case):
    path = tmp_path / f"{case.name}.yaml"
    path.write_text(case.spec())
    problem = load_spec(path).problem
    check_agreement(*both_estimates(problem))


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("p,q", [(2, 1), (4, 2), (3, 3)])
def test_defect_step_matches_second_solve_on_random_systems(seed, p, q):
    check_agreement(*both_estimates(random_problem(seed, p, q)))


def test_a_refused_grid_is_refused_with_or_without_the_defect_step(tmp_path):
    """Where the estimate is above the tolerance the one step does not decide: the longer
    stencils are tried and the outcome is the two-solve path's."""
    case = next(c for c in CASES if c.name == "velocity-drive")
    path = tmp_path / "v.yaml"
    path.write_text(case.spec())
    problem = load_spec(path).problem
    p1, s1 = accept_discretisation(problem, solve_accepted(problem, estimate=True), None)
    p2, s2 = accept_discretisation(problem, solve_accepted(problem), None)
    assert p1.support == p2.support > problem.support
    assert "discretisation_error_defect_check" not in s1.residuals
    assert np.array_equal(s1.u, s2.u)


def test_kept_factors_solve_like_the_sweep(monkeypatch):
    """The whole factorisation kept (:class:`banded.Factors`) and the factor-and-solve sweep
    that keeps only upper factors are the same elimination: the same solution to rounding,
    for the right-hand side and for another one."""
    prob = paper(repeat=6)
    sysm = banded.banded_system(prob)
    plan = banded._plan(sysm.n, sysm.w, sysm.bw, sysm.support)
    F = banded.Factors(sysm, plan)
    rng = np.random.default_rng(3)
    for f in (sysm.f, rng.normal(size=sysm.f.shape)):
        y_sweep, _, _ = banded._pass(sysm, plan, f, banded.STORE_BUDGET)
        y_kept = F.solve(f)
        assert np.abs(y_kept - y_sweep).max() <= 1e-11 * np.abs(y_sweep).max()
        # backward stable: the residual is roundoff of the terms
        assert np.abs(sysm.matvec(y_kept) - f).max() <= 1e-13 * sysm.norm_inf() * np.abs(y_kept).max()
    monkeypatch.setattr(banded, "FACTOR_BUDGET", 0)
    z0, i0 = banded.solve_banded(prob)
    monkeypatch.undo()
    z1, i1 = banded.solve_banded(prob)
    assert np.abs(z1 - z0).max() <= 1e-12 * np.abs(z0).max()


def test_defect_step_runs_only_where_the_factors_are_kept(monkeypatch):
    prob = paper(repeat=2)
    _, info = banded.solve_banded(prob, estimate_support=prob.support + 2)
    assert info["defect_support"] == prob.support + 2 and info["defect_u_change"] > 0
    monkeypatch.setattr(banded, "FACTOR_BUDGET", 0)
    _, info = banded.solve_banded(prob, estimate_support=prob.support + 2)
    assert "defect_u_change" not in info


def test_defect_step_of_the_same_system_is_zero():
    """Defect correction of a system towards itself changes nothing (up to roundoff)."""
    prob = paper(repeat=1)
    sysm = banded.banded_system(prob)
    z, _, F = banded._solve_system(sysm)
    first, second = banded.defect_correction(F, sysm, sysm, z, slice(2 * prob.model.p, None))
    assert first <= 1e-12 * np.abs(z).max() and second <= 1e-12 * np.abs(z).max()
    other = banded.banded_system(replace(prob, support=prob.support + 2))
    z2, _ = banded.solve_banded_system(other)
    first, _ = banded.defect_correction(F, sysm, other, z, slice(2 * prob.model.p, None))
    w, p = sysm.w, prob.model.p
    true = np.abs(z2.reshape(-1, w)[:, 2 * p:] - z.reshape(-1, w)[:, 2 * p:]).max()
    assert abs(first - true) <= 0.05 * true
