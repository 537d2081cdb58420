"""weights: auto, the limit forms (per axis, norm, position, jerk) and their checks, end to end."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from support.cli import invoke
from support.limits import paper_spec, read_setpoints

from gltrack.gls.driver import solve
from gltrack.limits.checks import limit_checks, limit_set, violations
from gltrack.spec.build import load_spec


@pytest.fixture(scope="module")
def auto_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("auto")
    spec = paper_spec(tmp, "auto", "auto", "{velocity: 0.5, acceleration: 3.0}")
    code, out, err = invoke("compile", str(spec), "--out", str(tmp / "out"), "-q")
    return tmp, spec, code, err


def test_auto_meets_limits_and_is_smallest(auto_run):
    tmp, spec, code, err = auto_run
    assert code == 0, err
    rep = json.loads((tmp / "out" / "auto" / "report.json").read_text())
    w = rep["weights"]
    assert w["mode"] == "auto" and w["ratio"] == 1.0 and w["mu1"] == w["mu2"]
    assert 3 <= w["solves"] <= 30
    assert w["binding"]["quantity"] in ("velocity", "acceleration") and w["binding"]["axis"] in ("xT", "yT")
    assert rep["limit_mode"] == "per-axis" and rep["ok"]
    # the written file meets both limits
    header, data = read_setpoints(tmp / "out" / "auto")
    for col, lim in (("xT_vel", 0.5), ("yT_vel", 0.5), ("xT_acc", 3.0), ("yT_acc", 3.0)):
        assert np.abs(data[:, header.index(col)]).max() <= lim * (1 + 1e-9)
    # brute force, independent of the search: 5 % smaller breaks a limit, 1 % smaller too
    compiled = load_spec(spec)
    lset = limit_set(compiled.spec.limits, compiled.problem.model.inputs)
    for f in (0.95, 1 / 1.01):
        sol = solve(replace(compiled.problem, mus=(f * w["mu1"], f * w["mu2"])))
        assert violations(limit_checks(sol.t, sol.du, lset)), f
    b = w["binding"]
    assert abs(b["peak"] / b["limit"] - 1) < 0.02  # the binding limit is (nearly) reached


def test_auto_ratio(tmp_path):
    spec = paper_spec(tmp_path, "ratio", "{mode: auto, ratio: 4}", "{velocity: 0.5, acceleration: 3.0}", dt=0.02)
    code, _, err = invoke("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 0, err
    w = json.loads((tmp_path / "out" / "ratio" / "report.json").read_text())["weights"]
    assert w["mu1"] == pytest.approx(4 * w["mu2"], rel=1e-12) and w["ratio"] == 4


def test_auto_reference_faster_than_limit(tmp_path):
    spec = paper_spec(tmp_path, "fast", "auto", "{velocity: 0.2}", dt=0.02)
    code, _, err = invoke("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 1
    assert "velocity limit 0.2 on axis xT cannot be met while following the path" in err
    assert "reference itself moves xT at 0.25" in err
    assert not (tmp_path / "out" / "fast").exists()


def test_auto_not_met_at_top_of_range(tmp_path):
    spec = paper_spec(tmp_path, "top", "{mode: auto, range: [1.0e-4, 1.0e-3]}", "{acceleration: 0.5}", dt=0.02)
    code, _, err = invoke("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 1
    assert "the limits cannot be met by weighting alone: " in err
    assert "acceleration peak" in err and "> 0.5" in err and "even at the top of the search range" in err


def test_auto_met_at_bottom_of_range(tmp_path):
    spec = paper_spec(tmp_path, "bottom", "{mode: auto, range: [1.0e-3, 1.0]}", "{velocity: 5.0}", dt=0.02)
    code, _, err = invoke("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 0, err
    w = json.loads((tmp_path / "out" / "bottom" / "report.json").read_text())["weights"]
    assert w["mu2"] == 1e-3 and "bottom of the search range" in w["note"]


def test_auto_norm(tmp_path):
    spec = paper_spec(tmp_path, "norm", "auto", "{velocity: 0.5, norm: true}", dt=0.02)
    code, _, err = invoke("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 0, err
    rep = json.loads((tmp_path / "out" / "norm" / "report.json").read_text())
    assert rep["limit_mode"] == "norm"
    header, data = read_setpoints(tmp_path / "out" / "norm")
    speed = np.hypot(data[:, header.index("xT_vel")], data[:, header.index("yT_vel")])
    assert speed.max() <= 0.5 * (1 + 1e-9) and speed.max() > 0.49
    assert rep["weights"]["binding"]["axis"] == "norm"


def test_position_limit_checked(tmp_path):
    spec = paper_spec(tmp_path, "rails", "{mu1: 0.5e-3, mu2: 0.5e-3}", "{position: {yT: [-0.001, 0.15]}}", dt=0.02)
    code, _, err = invoke("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 1
    assert "limit violated: yT position" in err and "outside [-0.001, 0.15]" in err
    rep = json.loads((tmp_path / "out" / "rails" / "report.json").read_text())
    v = rep["violations"][0]
    assert v["quantity"] == "position" and v["lower"] == -0.001 and v["limit"] == 0.15


def test_jerk_always_reported(tmp_path):
    spec = paper_spec(tmp_path, "jerk", "{mu1: 0.5e-3, mu2: 0.5e-3}", "{jerk: 10}", dt=0.02)
    code, _, err = invoke("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 1 and "jerk peak" in err
    rep = json.loads((tmp_path / "out" / "jerk" / "report.json").read_text())
    assert {c["quantity"] for c in rep["limits"]} == {"velocity", "acceleration", "jerk"}


def test_mu3_spec_end_to_end(tmp_path):
    spec = paper_spec(tmp_path, "jerkw", "{mu1: 1.0e-3, mu2: 5.0e-4, mu3: 2.0e-4}", "{jerk: 1000}", dt=0.02)
    code, _, err = invoke("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 0, err
    rep = json.loads((tmp_path / "out" / "jerkw" / "report.json").read_text())
    assert rep["weights"] == {"mu1": 1e-3, "mu2": 5e-4, "mu3": 2e-4}
    jerk = [c for c in rep["limits"] if c["quantity"] == "jerk"]
    assert len(jerk) == 2 and all(c["limit"] == 1000 and c["ok"] for c in jerk)
    # the jerk weight lowers the peak jerk
    spec2 = paper_spec(tmp_path, "nojerkw", "{mu1: 1.0e-3, mu2: 5.0e-4}", "{jerk: 1000}", dt=0.02)
    assert invoke("compile", str(spec2), "--out", str(tmp_path / "out"), "-q")[0] == 0
    rep2 = json.loads((tmp_path / "out" / "nojerkw" / "report.json").read_text())
    peak = lambda r: max(c["peak"] for c in r["limits"] if c["quantity"] == "jerk")  # noqa: E731
    assert peak(rep) < peak(rep2)
