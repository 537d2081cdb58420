"""Hard limits across the industrial envelope (issue 11, items 3, 7, 9).

Each case is compiled through the CLI (``limits.enforce: hard``) and judged on what it
writes, against an independent QP on a 3x finer grid (:mod:`support.finegrid`: first-order-hold
input, exact transitions, divided differences; no code shared with the compiler):

* exit 0, the limits hold on ``setpoints.csv`` (written columns exactly; central
  differences of the written positions within 1 %, what a controller differentiating them
  sees);
* the rms tracking error is within 3 % of the fine QP's;
* no chatter: the written acceleration changes sign no more often than the fine QP's
  (a handful per active arc), where the previous discretisation flipped it at almost every
  sample (574 times on the 2.5 m hoist);
* nothing but gltrack's own lines reaches stdout or stderr (no BLAS/LAPACK text: captured at
  the file-descriptor level), and no polish warning.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from support.cli import invoke, run_cli
from support.finegrid import fine_hard_qp, sign_changes
from support.limits import read_setpoints

from gltrack.core.model import rest_state
from gltrack.core.reference import sample_path
from gltrack.gls.discretise import rest_conditions
from gltrack.spec.build import load_spec

FINE = 3
QUANT = {"velocity": 1, "acceleration": 2, "jerk": 3}


@dataclass
class Case:
    name: str
    model: str  # the spec's model block
    waypoints: list
    speeds: object
    dwell: float
    dt: float
    mus: tuple
    limits: dict  # quantity -> limit (every axis)
    slow: bool = False
    extra: dict = field(default_factory=dict)

    def spec_text(self) -> str:
        w = ", ".join(f"mu{i + 1}: {m!r}" for i, m in enumerate(self.mus))
        lim = ", ".join(f"{k}: {v!r}" for k, v in self.limits.items())
        return (f"name: {self.name}\n{self.model}"
                f"reference:\n  dt: {self.dt!r}\n  dwell: [{self.dwell!r}, {self.dwell!r}]\n"
                f"  waypoints: {self.waypoints!r}\n  speeds: {self.speeds!r}\n"
                f"weights: {{{w}}}\nlimits: {{{lim}, enforce: hard}}\n")


def crane(length, mass):
    return f"model:\n  type: crane2d\n  params: {{length: {length!r}, mass: {mass!r}}}\n"


# a stiff two-mass drive (a general linear model): a drive with a 5 ms lag moves the motor
# side z; the load x (100 kg) hangs on a 1e6 N/m coupling with light damping (16 Hz mode)
TWO_MASS = ("model:\n  type: linear\n  params: {tau: 0.005, k: 1.0e6, m: 100.0, c: 200.0}\n"
            "  states: [z, x, v]\n  inputs: [u]\n"
            "  A: [[-1/tau, 0, 0], [0, 0, 1], [k/m, -k/m, -c/m]]\n  B: [[1/tau], [0], [0]]\n"
            "  outputs: [x]\n")

PAPER_W = [[0, 0], [0.30, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]]
CASES = [
    # the hoist: 574 sign changes, a failed polish and DTRSV text before
    Case("hoist-2.5m-50kg", crane(2.5, 50.0), [[0, 0], [3, 0], [3, 2]], 0.5, 2.0, 0.01,
         (5e-4, 5e-4), {"velocity": 0.6, "acceleration": 0.8}),
    # a lab pendulum, short rope, 1 ms
    Case("lab-0.3m-1ms", crane(0.3, 0.1), [[0, 0], [0.25, 0], [0.25, 0.1]], 0.35, 0.4, 0.001,
         (1e-4, 1e-4), {"velocity": 0.4, "acceleration": 2.0}, slow=True),
    # an 8 m / 5 t gantry at 20 ms, tight acceleration
    Case("gantry-8m-5t", crane(8.0, 5000.0), [[0, 0], [10, 0], [10, 3]], 1.0, 4.0, 0.02,
         (0.02, 0.02), {"velocity": 1.2, "acceleration": 0.3}),
    # a 30 m rope, 50 t, 20 ms
    Case("trolley-30m-50t", crane(30.0, 5.0e4), [[0, 0], [20, 0], [20, 5]], 1.5, 12.0, 0.02,
         (0.1, 0.1), {"velocity": 1.7, "acceleration": 0.4}, slow=True),
    # the general linear model at 1 ms
    Case("two-mass-1ms", TWO_MASS, [[0], [0.2], [0.05]], [0.5, 0.3], 0.3, 0.001,
         (1e-3, 1e-4), {"velocity": 0.6, "acceleration": 6.0}),
    # the paper's crane with a jerk limit at 5 ms
    Case("paper-jerk-5ms", crane(1.316, 0.419), PAPER_W, [0.25, 0.2, 0.25, 0.2], 1.5, 0.005,
         (5e-4, 5e-4), {"velocity": 0.5, "acceleration": 3.0, "jerk": 40.0}),
    # the paper's crane at 2 ms (Clarabel stopped with InsufficientProgress before)
    Case("paper-2ms", crane(1.316, 0.419), PAPER_W, [0.25, 0.2, 0.25, 0.2], 1.5, 0.002,
         (5e-4, 5e-4), {"velocity": 0.5, "acceleration": 3.0}, slow=True),
]


def fine_reference(case: Case, problem):
    ref = problem.reference
    n = (ref.n - 1) * FINE + 1
    return sample_path(case.waypoints, case.speeds, [case.dwell, case.dwell], case.dt / FINE, n=n)


def evaluate(case: Case, tmp: Path) -> dict:
    """Compile ``case`` through the CLI and solve the fine QP; every figure the tests judge."""
    spec = tmp / f"{case.name}.yaml"
    spec.write_text(case.spec_text())
    t0 = time.perf_counter()
    code, out, err = invoke("compile", spec, "--out", tmp / "out", "-q")
    elapsed = time.perf_counter() - t0
    res = {"code": code, "out": out, "err": err, "time": elapsed}
    if code not in (0, 1):
        return res
    folder = tmp / "out" / case.name
    header, data = read_setpoints(folder)
    rep = json.loads((folder / "report.json").read_text())
    problem = load_spec(spec).problem
    m = problem.model
    fref = fine_reference(case, problem)
    x0, u0 = rest_state(m, fref.xi[0])
    xf, uf = rest_state(m, fref.xi[-1])
    t1 = time.perf_counter()
    xF, uF, accF = fine_hard_qp(m.A, m.B, m.C, problem.mus, fref.t, fref.xi, x0, u0, xf, uf,
                                {QUANT[k]: v for k, v in case.limits.items()}, rest_conditions(problem).orders)
    res["fine_time"] = time.perf_counter() - t1
    eF = np.linalg.norm(xF @ m.C.T - fref.xi, axis=1)
    res["rms"], res["rms_fine"] = rep["metrics"]["rms_error"], float(np.sqrt(np.mean(eF**2)))
    res["max"], res["max_fine"] = rep["metrics"]["max_error"], float(eF.max())
    # the written positions against the fine QP's, at the coarse samples
    U = np.column_stack([data[:, header.index(ax)] for ax in m.inputs])
    res["u_dev"] = float(np.abs(U - uF[::FINE]).max() / max(np.ptp(U, axis=0).max(), 1e-300))
    La = case.limits["acceleration"]
    res["signs"] = [sign_changes(data[:, header.index(f"{ax}_acc")], La) for ax in m.inputs]
    res["signs_fine"] = [sign_changes(accF[:, j], La) for j in range(m.q)]
    res["header"], res["data"], res["report"] = header, data, rep
    return res


def _run(case, tmp_path, capfd):
    r = evaluate(case, tmp_path)
    out, err = capfd.readouterr()
    r["fd_out"], r["fd_err"] = out, err
    return r


@pytest.mark.parametrize("case", [pytest.param(c, id=c.name, marks=[pytest.mark.slow] if c.slow else [])
                                  for c in CASES])
def test_hard_industrial(case, tmp_path, capfd):
    r = _run(case, tmp_path, capfd)
    assert r["code"] == 0, r["err"]
    rep = r["report"]["hard"]
    assert rep["status"] == "Solved" and rep["warnings"] == [], rep
    # limits on the written file: the columns exactly ...
    header, data = r["header"], r["data"]
    axes = [h for h in header[2:] if not h.endswith(("_vel", "_acc"))]
    for ax in axes:
        for q, col in (("velocity", "_vel"), ("acceleration", "_acc")):
            if q in case.limits:
                assert np.abs(data[:, header.index(ax + col)]).max() <= case.limits[q] * (1 + 1e-9), (ax, q)
        # ... and central differences of the positions within 1 %
        u = data[:, header.index(ax)]
        dt = case.dt
        fd = {"velocity": (u[2:] - u[:-2]) / (2 * dt), "acceleration": (u[2:] - 2 * u[1:-1] + u[:-2]) / dt**2,
              "jerk": (u[4:] - 2 * u[3:-1] + 2 * u[1:-3] - u[:-4]) / (2 * dt**3)}
        for q, L in case.limits.items():
            assert np.abs(fd[q]).max() <= 1.01 * L, (ax, q, np.abs(fd[q]).max())
    # the independent finer-grid QP
    assert abs(r["rms"] - r["rms_fine"]) <= 0.03 * r["rms_fine"], (r["rms"], r["rms_fine"])
    # no chatter: as many sign changes as the fine QP's, up to a threshold crossing or two
    for s, sf in zip(r["signs"], r["signs_fine"]):
        assert s <= sf + 2, (r["signs"], r["signs_fine"])
    # no solver text: the captured file descriptors hold nothing but what gltrack wrote
    text = r["fd_out"] + r["fd_err"] + r["out"] + r["err"]
    assert "On entry" not in text and "illegal value" not in text
    assert r["out"].strip() == "" and r["err"].strip() == ""


def test_hoist_subprocess_prints_no_lapack_text(tmp_path):
    """The hoist compiled in a fresh interpreter: no '** On entry to DTRSV' (SuperLU meeting
    a singular KKT matrix) on either stream, whatever Python's buffers do."""
    case = CASES[0]
    spec = tmp_path / "hoist.yaml"
    spec.write_text(case.spec_text())
    p = run_cli("compile", spec, "--out", tmp_path / "out")
    assert p.code == 0, p.stderr
    for stream in (p.stdout, p.stderr):
        assert "** On entry" not in stream and "illegal value" not in stream
    assert "warning" not in p.stderr


# ---------------------------------------------------------------------------- units, polish, GLS


def _crane_case(length, mass, W, v, dwell, dt, mus, limits, f=1.0, g=1.0):
    """The problem with lengths in units of 1/f m and time in units of 1/g s (f = g = 1000:
    mm and ms), the model, path, weights and limits converted to match."""
    from gltrack.core.model import crane2d
    from gltrack.gls.problem import TrackingProblem
    from gltrack.limits.checks import LimitSet

    model = crane2d(length * f, mass, gravity=9.81 * f / g**2)
    ref = sample_path(np.asarray(W, dtype=float) * f, v * f / g, [dwell * g, dwell * g], dt * g)
    pr = TrackingProblem(model, ref, tuple(mu * g**j for j, mu in enumerate(mus, start=1)), 7)
    lims = {q: {a: L * f / g**QUANT[q] for a in model.inputs} for q, L in limits.items()}
    return pr, LimitSet(model.inputs, lims)


@pytest.mark.parametrize("which", ["paper", "hoist"])
def test_same_problem_in_mm_and_ms(which):
    """Scaled data: the problem in mm and ms is the same numerical problem, so the same
    trajectory, converted back, to 1e-9 relative (positions and states; on the paper's crane
    every written derivative too; on the hoist, whose small weights leave directions along
    which the objective is flat to 1e-12, the accelerations agree to 1e-6)."""
    from gltrack.limits.hard import solve_hard

    if which == "paper":
        args = (1.316, 0.419, PAPER_W, 0.25, 1.5, 0.01, (5e-4, 5e-4), {"velocity": 0.5, "acceleration": 3.0})
    else:
        args = (2.5, 50.0, [[0, 0], [3, 0], [3, 2]], 0.5, 2.0, 0.01, (5e-4, 5e-4),
                {"velocity": 0.6, "acceleration": 0.8})
    a = solve_hard(*_crane_case(*args))
    b = solve_hard(*_crane_case(*args, f=1000.0, g=1000.0))
    assert a.info["polished"] and b.info["polished"]
    sa, sb = a.solution, b.solution

    def rel(x, y):
        return float(np.abs(x - y).max() / np.abs(x).max())

    assert rel(sa.u, sb.u / 1000) < 1e-9 and rel(sa.x[:, [0, 2]], sb.x[:, [0, 2]] / 1000) < 1e-9
    assert rel(sa.x[:, [1, 3]], sb.x[:, [1, 3]]) < 1e-9  # mm/ms = m/s
    tol = 1e-9 if which == "paper" else 1e-6
    for k in (1, 2, 3):
        assert rel(sa.du[k], sb.du[k] * 1000.0 ** (k - 1)) < tol, k


def test_no_active_limit_converges_with_the_gls_solve():
    """Where no limit is active the QP and the GLS solve state the same problem (rest
    conditions included): on the paper's crane the setpoints agree to 1e-7 m at 10 ms and
    converge together at fourth order (5e-9 m at 5 ms), the accelerations at second order."""
    from gltrack.core.model import crane2d
    from gltrack.gls.driver import solve
    from gltrack.gls.problem import TrackingProblem
    from gltrack.limits.checks import LimitSet
    from gltrack.limits.hard import solve_hard

    du, dacc = [], []
    for dt in (0.01, 0.005):
        pr = TrackingProblem(crane2d(1.316, 0.419), sample_path(PAPER_W, [0.25, 0.2, 0.25, 0.2], [1.5, 1.5], dt),
                             (5e-4, 5e-4), 7)
        g = solve(pr, "sparse")
        h = solve_hard(pr, LimitSet(pr.model.inputs)).solution
        du.append(float(np.abs(h.u - g.u).max()))
        dacc.append(float(np.abs(h.du[2] - g.du[2]).max()))
    assert du[0] < 1e-7 and du[1] < du[0] / 8, du
    assert dacc[0] < 1e-2 and dacc[1] < dacc[0] / 3, dacc


def test_failed_polish_warns_and_keeps_every_limit(tmp_path, monkeypatch, capfd):
    """A polish that fails is a warning on the console and in report.json, and the written
    values (the interior-point solution, solved against limits reduced by the margin) still
    meet every limit, jerk included (``jerk peak 0.05 > 0.05`` was exit 1)."""
    import gltrack.limits.hard as hard

    monkeypatch.setattr(hard, "_polish", lambda *a, **k: (None, None, "forced by the test"))
    case = Case("nopolish", crane(1.316, 0.419), PAPER_W, [0.25, 0.2, 0.25, 0.2], 1.5, 0.01,
                (5e-4, 5e-4), {"velocity": 0.5, "acceleration": 3.0, "jerk": 40.0})
    spec = tmp_path / "nopolish.yaml"
    spec.write_text(case.spec_text())
    code, out, err = invoke("compile", spec, "--out", tmp_path / "out", "-q")
    assert code == 0, err
    fd_out, fd_err = capfd.readouterr()
    lines = [ln for ln in (err + fd_err).splitlines() if ln.startswith("gltrack: warning:")]
    assert len(lines) == 1 and "polish failed (forced by the test)" in lines[0] and "nopolish.yaml" in lines[0]
    rep = json.loads((tmp_path / "out" / "nopolish" / "report.json").read_text())
    assert rep["hard"]["polished"] is False and rep["hard"]["polish_failed"] == "forced by the test"
    assert len(rep["hard"]["warnings"]) == 1
    assert all(c["ok"] for c in rep["limits"]), rep["limits"]
    header, data = read_setpoints(tmp_path / "out" / "nopolish")
    for ax in ("xT", "yT"):
        assert np.abs(data[:, header.index(f"{ax}_acc")]).max() <= 3.0
        assert np.abs(data[:, header.index(f"{ax}_vel")]).max() <= 0.5
    # the interior-point solution is the optimum to its tolerance: the same tracking error
    monkeypatch.undo()
    code, _, err = invoke("compile", spec, "--out", tmp_path / "out2", "-q")
    ref = json.loads((tmp_path / "out2" / "nopolish" / "report.json").read_text())
    assert ref["hard"]["polished"] and ref["hard"]["warnings"] == []
    assert rep["metrics"]["rms_error"] == pytest.approx(ref["metrics"]["rms_error"], rel=1e-5)
