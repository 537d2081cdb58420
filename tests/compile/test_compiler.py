"""compile_problem on a CompiledSpec built from parse_spec/compile_spec: the solve, the limit
checks, the metrics and the report, each recomputed here from the solution arrays and the
model (not from the compiler's own helpers)."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest
from support.export import crane_spec
from support.verify import SHORT_CRANE, SHORT_LINEAR

from gltrack import __version__
from gltrack.compile.compiler import compile_problem
from gltrack.gls.driver import solve
from gltrack.spec.build import CompiledSpec, compile_spec, parse_spec

QUANTITIES = {"velocity": 1, "acceleration": 2, "jerk": 3}  # derivative order of each rate limit
G = 9.81


def compiled_from_text(text: str, source: str = "spec.yaml", name: str = "short") -> CompiledSpec:
    spec, lines = parse_spec(text, source)
    problem = compile_spec(spec, lines, source)
    raw = text.encode()
    return CompiledSpec(spec, name, source, hashlib.sha256(raw).hexdigest(), problem, "banded", raw)


def crane(velocity: float = 1.5, acceleration: float = 12.0) -> CompiledSpec:
    text = SHORT_CRANE.format(name="short", damping=0.0, a=0.2, b=0.1).replace(
        "limits: {velocity: 1.5, acceleration: 12.0}", f"limits: {{velocity: {velocity}, acceleration: {acceleration}}}")
    return compiled_from_text(text)


@pytest.fixture(scope="module")
def within():
    c = crane()
    return c, compile_problem(c)


def test_the_solution_is_the_driver_solve_of_the_spec_problem(within):
    c, res = within
    direct = solve(c.problem, "banded")
    for o in range(4):
        assert np.array_equal(res.solution.du[o], direct.du[o])
    assert np.array_equal(res.solution.x, direct.x)
    # the setpoints per axis are the solution's derivatives, column by column, bit for bit
    assert list(res.setpoints) == ["xT", "yT"]
    for j, ax in enumerate(("xT", "yT")):
        assert res.setpoints[ax].shape == (c.problem.reference.n, 4)
        for o in range(4):
            assert np.array_equal(res.setpoints[ax][:, o], direct.du[o][:, j])


def test_limit_checks_are_the_peaks_of_the_solution(within):
    c, res = within
    sol = res.solution
    lim = {"velocity": 1.5, "acceleration": 12.0, "jerk": None}
    got = {(chk.quantity, chk.axis): chk for chk in res.limits}
    assert set(got) == {(q, ax) for q in QUANTITIES for ax in ("xT", "yT")}  # jerk reported, no limit
    for (q, ax), chk in got.items():
        col = np.abs(sol.du[QUANTITIES[q]][:, ("xT", "yT").index(ax)])
        assert chk.peak == col.max() and chk.k == int(np.argmax(col)) and chk.t == sol.t[chk.k]
        assert chk.limit == lim[q]
        assert chk.ok == bool(lim[q] is None or col.max() <= lim[q])
    assert res.ok and all(chk.ok for chk in res.limits)


def test_a_limit_below_the_peak_fails_only_that_check():
    c = crane(velocity=0.2)
    res = compile_problem(c)
    vx = np.abs(res.solution.du[1][:, 0]).max()
    assert vx > 0.2  # the path moves xT faster than 0.2 m/s: a violation, not an error
    failed = [(chk.quantity, chk.axis) for chk in res.limits if not chk.ok]
    assert ("velocity", "xT") in failed and all(q == "velocity" for q, _ in failed)
    assert res.ok is False and res.report["ok"] is False
    assert res.report["violations"] == [chk.as_dict() for chk in res.limits if not chk.ok]


def test_metrics_from_the_predicted_outputs_and_the_pendulum(within):
    c, res = within
    sol, model, ref = res.solution, c.problem.model, c.problem.reference
    e = np.linalg.norm(sol.x @ model.C.T - ref.xi, axis=1)
    assert res.metrics["rms_error"] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-12)
    assert res.metrics["max_error"] == pytest.approx(e.max(), rel=1e-12)
    assert res.metrics["max_error_t"] == sol.t[int(np.argmax(e))]
    # the load's acceleration from the model's equations of motion (undamped: a = g/l (u - x_L)),
    # so sin(tilt) = |a| / g: an independent route to the rope angle
    xdot = sol.x @ model.A.T + sol.u @ model.B.T
    acc = np.hypot(xdot[:, 1], xdot[:, 3])
    assert res.metrics["max_tilt_deg"] == pytest.approx(np.degrees(np.arcsin(acc.max() / G)), rel=1e-9)


def test_a_linear_model_has_no_tilt_metric():
    c = compiled_from_text(SHORT_LINEAR.format(name="axis"), name="axis")
    res = compile_problem(c)
    assert set(res.metrics) == {"rms_error", "max_error", "max_error_t"}
    assert list(res.setpoints) == ["u"]


def test_report_keys_and_values(within):
    c, res = within
    rep = res.report
    assert list(rep) == ["ok", "spec", "spec_file", "spec_sha256", "gltrack_version", "model", "inputs", "outputs",
                         "states", "n", "dt", "duration", "weights", "solver", "metrics", "limits", "violations",
                         "residuals", "limit_mode"]
    n = c.problem.reference.n
    assert rep["ok"] is True and rep["spec"] == "short" and rep["spec_file"] == "spec.yaml"
    assert rep["spec_sha256"] == hashlib.sha256(c.raw).hexdigest() and rep["gltrack_version"] == __version__
    assert rep["model"] == "crane2d" and rep["inputs"] == ["xT", "yT"] and rep["outputs"] == ["xL", "yL"]
    assert rep["states"] == ["xL", "vxL", "yL", "vyL"]
    assert rep["n"] == n == len(res.solution.t) and rep["dt"] == 0.02
    assert rep["duration"] == pytest.approx((n - 1) * 0.02, abs=1e-12)
    assert rep["weights"] == {"mu1": 0.5e-3, "mu2": 0.5e-3}
    assert rep["solver"] == {"method": "banded", "support": 7}
    assert rep["metrics"] == res.metrics
    assert rep["limits"] == [chk.as_dict() for chk in res.limits] and rep["violations"] == []
    assert set(rep["residuals"]) >= {"condition_estimate", "dynamics_rel", "boundary_max"}
    assert rep["limit_mode"] == "per-axis"
    # what report.json will hold: strict JSON (no NaN), the same values after a round trip
    assert json.loads(json.dumps(rep, allow_nan=False)) == rep


def test_an_export_block_adds_the_stream_checks_and_its_report():
    c = compiled_from_text(crane_spec("cycle: 0.004"), name="crane")
    res = compile_problem(c)
    plain = compile_problem(compiled_from_text(crane_spec(), name="crane"))
    assert res.export is not None and plain.export is None
    assert len(res.limits) > len(plain.limits)  # the grid checks plus those on the 4 ms stream
    assert res.limits[:len(plain.limits)] == plain.limits
    assert res.report["export"]["resampled"] is True and "export" not in plain.report
    s = res.export.stream
    assert np.allclose(np.diff(s.t), 0.004, rtol=0, atol=1e-12)
