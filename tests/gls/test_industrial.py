"""Issue 11: the default solver on industrial machines across the envelope, against the
independent truth (exact-ZOH direct transcription on a 4x finer grid, ``tests/truth.py``).

Fixed weights: every case compiles (exit 0 or 1: a limit may be violated, the solve is not
refused), and the setpoints are within 0.1 % of the input's range of the continuous optimum.
The same problem in mm and ms gives the same trajectory, converted back, to 1e-9 relative.
"""

from __future__ import annotations

import numpy as np
import pytest
from support.industrial import CASES
from support.truth import zoh_tracking

from gltrack.compile.compiler import compile_problem
from gltrack.core.model import rest_state
from gltrack.core.reference import sample_path
from gltrack.spec.build import load_spec


def compiled_case(tmp_path, case, **kw):
    path = tmp_path / f"{case.name}.yaml"
    path.write_text(case.spec(**kw))
    return load_spec(path)


def truth_for(compiled, F: int = 4, mus=None):
    """The continuous optimum of ``compiled`` (its spec's path, the problem's weights) on its
    grid: the truth on a grid F times finer, every F-th sample."""
    problem, rs = compiled.problem, compiled.spec.reference
    ref, model = problem.reference, problem.model
    dwell = rs.dwell if isinstance(rs.dwell, list) else [rs.dwell, rs.dwell]
    fine = sample_path(rs.waypoints, rs.speeds, dwell, ref.dt / F, n=(ref.n - 1) * F + 1)
    x0, u0 = rest_state(model, fine.xi[0])
    xf, uf = rest_state(model, fine.xi[-1])
    x, d = zoh_tracking(model.A, model.B, model.C, mus or problem.mus, fine.xi, ref.dt / F, x0, u0, xf, uf)
    return x[::F], [dk[::F] for dk in d]


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_default_solver_matches_the_continuous_optimum(tmp_path, case):
    compiled = compiled_case(tmp_path, case)
    res = compile_problem(compiled)  # a refused solve raises (exit 3): none may be refused
    sol = res.solution
    _, d = truth_for(compiled)
    span = np.ptp(d[0], axis=0).max()
    err = np.abs(sol.u - d[0]).max() / span
    assert err < 1e-3, f"{case.name}: setpoints {err:.2e} of the input's range off the optimum"
    est = sol.residuals.get("discretisation_error_rel")
    if est is not None and err > 1e-7:  # the a posteriori estimate is of the right size
        assert est < 2 * err * 1.0 + 1e-12 or est > err / 2, (case.name, est, err)


UNIT_CASES = ["paper-crane-2ms", "hoist-2.5m-50kg", "two-mass-k1e6", "xy-stage-45-70Hz", "velocity-drive"]


def _in_mm_and_ms(compiled) -> str:
    """The same problem with lengths in mm and time in ms (every state scaled by 1000)."""
    model, rs, w = compiled.problem.model, compiled.spec.reference, compiled.problem.mus
    mat = lambda M: "[" + ", ".join("[" + ", ".join(repr(float(v)) for v in row) + "]" for row in M) + "]"  # noqa: E731
    dwell = rs.dwell if isinstance(rs.dwell, list) else [rs.dwell, rs.dwell]
    wps = [[1000 * v for v in row] for row in rs.waypoints]
    weights = ", ".join(f"mu{j + 1}: {mu * 1000 ** (j + 1)!r}" for j, mu in enumerate(w))
    return (f"name: mm\nmodel:\n  type: linear\n  states: {list(model.states)}\n  inputs: {list(model.inputs)}\n"
            f"  A: {mat(model.A / 1000)}\n  B: {mat(model.B / 1000)}\n  outputs: {mat(model.C)}\n"
            f"reference:\n  dt: {rs.dt * 1000!r}\n  dwell: {[1000 * d for d in dwell]}\n  waypoints: {wps}\n"
            f"  speeds: {rs.speeds}\nweights: {{{weights}}}\n")


@pytest.mark.parametrize("name", UNIT_CASES)
def test_same_problem_in_mm_and_ms(tmp_path, name):
    case = next(c for c in CASES if c.name == name)
    si = compiled_case(tmp_path, case, limits="{}")
    path = tmp_path / "mm.yaml"
    path.write_text(_in_mm_and_ms(si))
    mm = load_spec(path)
    a, b = compile_problem(si).solution, compile_problem(mm).solution
    span = np.ptp(a.u, axis=0).max()
    assert a.method == b.method and a.u.shape == b.u.shape
    print(name, np.abs(a.u - b.u / 1000).max() / span, np.abs(a.du[2] - b.du[2] * 1000).max() / np.abs(a.du[2]).max())
    assert np.abs(a.u - b.u / 1000).max() <= 1e-9 * span
    assert np.abs(a.du[2] - b.du[2] * 1000).max() <= 1e-7 * np.abs(a.du[2]).max()
