"""``weights: auto`` across the envelope (issue 11, items 2, 4, 6): the time-constant family,
the smallest tau against an independent dense scan, the too-fast pre-check for
velocity-command inputs, the tracking tolerance, a non-monotonic case, the default.

The truth for "smallest" is a dense scan (ratio 1.01) over the searched range with its own
feasibility test written here from the public solve/accept/limit-check functions: a tau is
feasible when its solve is accepted, every limit holds and the discretisation check passes
(what the compile would write).  It must find no feasible tau more than 5 % below the one the
search returned.  The written file is checked against the limits by reading setpoints.csv.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from support.cli import run_cli
from support.limits import paper_spec, read_setpoints

from gltrack.errors import IllPosedError, SolveError
from gltrack.gls.driver import accept_discretisation, solve_accepted
from gltrack.limits.auto import ramp_inputs
from gltrack.limits.checks import limit_checks, limit_set, violations
from gltrack.spec.build import load_spec


def crane_spec(name, *, length, mass, waypoints, speed, dt, dwell, limits, weights="auto"):
    return (f"name: {name}\nmodel: {{type: crane2d, params: {{length: {length}, mass: {mass}}}}}\n"
            f"reference: {{dt: {dt}, dwell: {dwell}, waypoints: {waypoints}, speeds: {speed}}}\n"
            + (f"weights: {weights}\n" if weights is not None else "") + f"limits: {limits}\n")


def feasible(problem, lset, tau: float, ratio: float = 1.0) -> bool:
    """Independent of the search: would the compile write a program meeting every limit?"""
    prob = replace(problem, mus=(ratio * tau, tau * tau))
    try:
        with np.errstate(all="ignore"):
            sol = solve_accepted(prob)
            if violations(limit_checks(sol.t, sol.du, lset)):
                return False
            _, sol = accept_discretisation(prob, sol, None)  # a longer stencil may be needed: its setpoints count
            if violations(limit_checks(sol.t, sol.du, lset)):
                return False
    except (SolveError, IllPosedError):
        return False
    return True


def dense_smaller(problem, lset, lo: float, tau: float, ratio: float = 1.0) -> float | None:
    """The first feasible tau of a ratio-1.01 scan from ``lo`` up to ``tau / 1.05``, or None."""
    k = 0
    while (t := lo * 1.01**k) < tau / 1.05:
        if feasible(problem, lset, t, ratio):
            return t
        k += 1
    return None


def compile_spec(tmp: Path, text: str, name: str):
    path = tmp / f"{name}.yaml"
    path.write_text(text)
    t0 = time.perf_counter()
    code, out, err = run_cli("compile", str(path), "--out", str(tmp / "out"), "-q")
    return path, code, err, time.perf_counter() - t0


# Seeded points of the envelope: ropes 0.3-30 m, speeds 0.05-4 m/s, limits 0.1-10, dt 1-20 ms,
# each with a short L path (300-1500 samples) so the dense scan stays cheap.  A draw is
# kept only if weighting can meet it at all: the velocity limit above the path speed (else the
# pre-check refuses it) and the acceleration limit above 3x the smoothest rest-to-rest motion's
# (6 D / T^2 over the whole horizon T).  The range starts at dt/4: far below dt the discrete
# optimum is a grid artefact (1e13 m/s peaks at tau = dt/10 on a hoist), so a smaller start adds only
# solves that every scan rejects.
def _cases(seed: int = 11, count: int = 8):
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < count:
        i = len(cases)  # stratified: case i draws rope and speed from the i-th slice of their ranges
        length = float(np.exp(np.log(0.3) + np.log(100) * (i + rng.uniform()) / count))
        speed = float(np.exp(np.log(0.05) + np.log(80) * ((3 * i) % count + rng.uniform()) / count))
        dt = float(rng.choice([0.001, 0.002, 0.005, 0.01, 0.02]))
        acc = float(np.exp(rng.uniform(np.log(0.1), np.log(10))))
        vel = float(min(5.0, speed * np.exp(rng.uniform(np.log(1.1), np.log(3)))))
        if vel <= 1.05 * speed:
            continue
        horizon = max(13 * speed / acc * rng.uniform(1, 2), 300 * dt)  # 6 D / T^2 <= acc / 3
        if horizon / dt > 1500:
            continue
        dwell = round(0.2 * horizon, 6)
        dist = speed * 0.6 * horizon
        a, b = round(0.6 * dist, 6), round(0.4 * dist, 6)
        lim = f"{{velocity: {vel:.4g}, acceleration: {acc:.4g}}}"
        cases.append(pytest.param(dict(length=round(length, 4), mass=100.0, waypoints=[[0, 0], [a, 0], [a, b]],
                                       speed=round(speed, 4), dt=dt, dwell=dwell, limits=lim),
                                  id=f"L{length:.3g}-v{speed:.3g}-a{acc:.3g}-dt{dt:g}"))
    return cases


@pytest.mark.slow  # the dense scan: up to ~1000 solves per case
@pytest.mark.parametrize("case", _cases())
def test_smallest_tau_against_dense_scan(tmp_path, case):
    lo = case["dt"] / 4
    weights = f"{{mode: auto, range: [{lo:g}, 30], tolerance: 1.0e9}}"
    text = crane_spec("env", weights=weights, **case)
    path, code, err, seconds = compile_spec(tmp_path, text, "env")
    compiled = load_spec(path)
    lset = limit_set(compiled.spec.limits, compiled.problem.model.inputs)
    if code == 1:  # no tau meets the limits: the dense scan over the whole range agrees
        assert "the limits cannot be met by weighting alone" in err, err
        assert dense_smaller(compiled.problem, lset, lo, 30 * 1.05) is None
        print(f"{case}: exit 1 ({err.strip()[:160]}), {seconds:.2f} s")
        return
    assert code == 0, err
    rep = json.loads((tmp_path / "out" / "env" / "report.json").read_text())
    w = rep["weights"]
    tau = w["tau"]
    assert w["mu1"] == tau and w["mu2"] == pytest.approx(tau**2, rel=1e-15)
    # the written file meets every limit
    header, data = read_setpoints(tmp_path / "out" / "env")
    vel, acc = (float(v) for v in case["limits"].strip("{}").replace("velocity:", "").replace(
        "acceleration:", "").split(","))
    for ax in ("xT", "yT"):
        assert np.abs(data[:, header.index(f"{ax}_vel")]).max() <= vel * (1 + 1e-9)
        assert np.abs(data[:, header.index(f"{ax}_acc")]).max() <= acc * (1 + 1e-9)
    # and no feasible tau is more than 5 % smaller
    smaller = dense_smaller(compiled.problem, lset, lo, tau)
    assert smaller is None, f"dense scan: tau = {smaller:.6g} feasible, search found {tau:.6g}"
    print(f"{case}: tau {tau:.6g} s, solves {w['solves']} ({w['refused']} refused), {seconds:.2f} s, "
          "dense scan: nothing 5 % smaller")


@pytest.mark.slow
def test_non_monotonic_peaks(tmp_path):
    """25 m trolley at 20 ms: the peak acceleration dips below 0.65 m/s^2 near tau = 0.38 s,
    rises above it to tau = 0.6 s and falls again; the smallest tau is in the first dip."""
    text = crane_spec("trolley", length=25, mass=40000, waypoints=[[0, 0], [40, 0], [40, 20]], speed=2.0,
                      dt=0.02, dwell=5, limits="{acceleration: 0.65}",
                      weights="{mode: auto, range: [0.1, 30], tolerance: 5}")
    path, code, err, seconds = compile_spec(tmp_path, text, "trolley")
    assert code == 0, err
    tau = json.loads((tmp_path / "out" / "trolley" / "report.json").read_text())["weights"]["tau"]
    compiled = load_spec(path)
    lset = limit_set(compiled.spec.limits, compiled.problem.model.inputs)
    assert tau < 0.45
    assert not feasible(compiled.problem, lset, 0.5)  # infeasible above the island: not monotonic
    assert feasible(compiled.problem, lset, 0.68)
    assert dense_smaller(compiled.problem, lset, 0.1, tau) is None


def _drive_spec(name: str, speed: float, bound: float, lag: float | None = None) -> str:
    if lag is None:  # x' = v: the input is the commanded velocity
        model = ("model: {type: linear, states: [x], inputs: [v], A: [[0]], B: [[1]], outputs: [x]}\n")
    else:  # a velocity loop with a lag: w' = (v - w)/T
        model = (f"model: {{type: linear, params: {{T: {lag}}}, states: [x, w], inputs: [v], "
                 "A: [[0, 1], [0, -1/T]], B: [[0], [1/T]], outputs: [x]}\n")
    return (f"name: {name}\n{model}reference: {{dt: 0.005, dwell: 0.5, waypoints: [[0], [1.0], [0.2]], "
            f"speeds: {speed}}}\nweights: auto\nlimits: {{position: {{v: [-{bound}, {bound}]}}, acceleration: 50}}\n")


@pytest.mark.parametrize("lag", [None, 0.05])
def test_velocity_command_too_fast(tmp_path, lag):
    """A velocity-command input bounded to 0.5 m/s on a 0.8 m/s path: exit 1 before any solve,
    with the speed that would do (0.5); the steady ramp input is the commanded speed."""
    path, code, err, _ = compile_spec(tmp_path, _drive_spec("drive", 0.8, 0.5, lag), "drive")
    assert code == 1, err
    assert "v position bounds [-0.5, 0.5] cannot be met while following the path" in err
    assert "slow that segment to 0.5 " in err
    assert not (tmp_path / "out" / "drive").exists()
    segs = ramp_inputs(load_spec(path).problem)
    assert [s.u0[0] for s in segs] == pytest.approx([0.8, -0.8]) and [s.u1[0] for s in segs] == pytest.approx([0, 0])


def test_velocity_command_within_bounds(tmp_path):
    path, code, err, _ = compile_spec(tmp_path, _drive_spec("slow", 0.3, 0.5, 0.05), "slow")
    assert code == 0, err
    header, data = read_setpoints(tmp_path / "out" / "slow")
    assert np.abs(data[:, header.index("v")]).max() <= 0.5 * (1 + 1e-9)


def test_crane_ramp_input_is_the_path_velocity(paper_problem):
    """For the crane the steady ramp input is the load's own path: u0 = xi0, u1 = v."""
    for s in ramp_inputs(paper_problem):
        assert s.u1 == pytest.approx(s.v, abs=1e-12) and s.u0 == pytest.approx(s.xi0, abs=1e-12)


def test_tolerance_refuses_a_program_that_does_not_follow(tmp_path):
    """2.5 m hoist, 0.3 m/s^2: the smallest tau meeting the limit cuts the corner by about 9 cm;
    with weights.tolerance 0.06 m that is exit 1, naming the acceleration limit that a tau
    within the tolerance would need; with the default (20 % of 3 m) it compiles."""
    text = crane_spec("hoist", length=2.5, mass=50, waypoints=[[0, 0], [3, 0], [3, 2]], speed=0.5, dt=0.01,
                      dwell=2, limits="{acceleration: 0.3}", weights="{mode: auto, tolerance: 0.06}")
    path, code, err, _ = compile_spec(tmp_path, text, "hoist")
    assert code == 1, err
    assert "does not follow the path: max tracking error 0.0" in err and "> tolerance 0.06 " in err
    assert "the binding limit is" in err and "acceleration 0.3" in err
    assert "within the tolerance: there raise the" in err and "acceleration limit to" in err
    assert not (tmp_path / "out" / "hoist").exists()
    # the figure is true: at the tau named, the error is within 0.06 and the peak is the one named
    tau = float(err.split("within the tolerance")[0].split("at tau = ")[-1].split(" s")[0])
    need = float(err.split("acceleration limit to ")[1].split(",")[0])
    compiled = load_spec(path)
    sol = solve_accepted(replace(compiled.problem, mus=(tau, tau * tau)))
    e = np.linalg.norm(sol.x @ compiled.problem.model.C.T - compiled.problem.reference.xi, axis=1).max()
    assert e <= 0.06 and np.abs(sol.du[2]).max() == pytest.approx(need, rel=1e-5)
    path.write_text(text.replace(", tolerance: 0.06", ""))
    code, _, err = run_cli("compile", str(path), "--out", str(tmp_path / "out"), "-q")
    assert code == 0, err
    rep = json.loads((tmp_path / "out" / "hoist" / "report.json").read_text())
    assert 0.06 < rep["weights"]["max_error"] <= 0.6 and rep["weights"]["tolerance"] == pytest.approx(0.6)  # 20 % of 3 m
    assert rep["metrics"]["max_error"] == pytest.approx(rep["weights"]["max_error"], rel=1e-12)


def test_tolerance_refuses_on_the_paper_crane(tmp_path):
    """The paper's crane at 20 ms with mu1 = 4 tau: the smallest tau meeting 0.5 m/s, 3 m/s^2
    misses the path by 1.6 cm (at the first kink); with a 1 cm tolerance that is exit 1, with
    the default (20 % of the 0.32 m extent) it compiles."""
    spec = paper_spec(tmp_path, "paper", "{mode: auto, ratio: 4, tolerance: 0.01}", "{velocity: 0.5, acceleration: 3.0}",
                      dt=0.02)
    code, _, err = run_cli("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 1, err
    assert "does not follow the path" in err and "> tolerance 0.01 " in err
    spec.write_text(spec.read_text().replace(", tolerance: 0.01", ""))
    code, _, err = run_cli("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 0, err


def test_limits_without_weights_mean_auto(tmp_path):
    text = crane_spec("noweights", length=2.5, mass=50, waypoints=[[0, 0], [3, 0], [3, 2]], speed=0.5, dt=0.02,
                      dwell=2, limits="{velocity: 0.6, acceleration: 0.8}", weights=None)
    _, code, err, _ = compile_spec(tmp_path, text, "noweights")
    assert code == 0, err
    w = json.loads((tmp_path / "out" / "noweights" / "report.json").read_text())["weights"]
    assert w["mode"] == "auto" and w["range"] == [1e-4, 30.0] and math.isclose(w["mu2"], w["tau"] ** 2)


def test_neither_weights_nor_limits(tmp_path):
    text = crane_spec("neither", length=2.5, mass=50, waypoints=[[0, 0], [3, 0]], speed=0.5, dt=0.02,
                      dwell=2, limits="{}", weights=None)
    _, code, err, _ = compile_spec(tmp_path, text, "neither")
    assert code == 2
    assert "neither.yaml:1: weights: missing: give weights {mu1, mu2}" in err and "or limits" in err
