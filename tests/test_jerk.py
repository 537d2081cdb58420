"""Jerk (issue 4, item 3): weights.mu3 end to end, against the independent truth."""

from __future__ import annotations

import json

import numpy as np

from gltrack.core.model import crane2d, rest_state
from gltrack.core.reference import sample_path
from gltrack.gls.driver import solve
from gltrack.gls.problem import TrackingProblem

from .limhelp import paper_spec, run_cli
from .truth import zoh_tracking

W = [[0, 0], [0.3, 0], [0.32, 0.16]]
V = [0.25, 0.2]
MUS = (1e-3, 5e-4, 2e-4)


def test_mu3_against_truth_and_rest_conditions():
    """u, u', u'' at rest at both ends (the jerk is the natural boundary value); setpoints and
    jerk close to the continuous optimum of the problem as stated."""
    m = crane2d(1.316, 0.419)
    dt, F = 0.02, 8
    ref = sample_path(W, V, [1, 1], dt)
    sol = solve(TrackingProblem(m, ref, MUS, 9))  # the default support with a jerk weight
    for k in (1, 2):
        assert np.abs(sol.du[k][[0, -1]]).max() < 1e-8
    fine = sample_path(W, V, [1, 1], dt / F, n=(ref.n - 1) * F + 1)
    x0, u0 = rest_state(m, fine.xi[0])
    xf, uf = rest_state(m, fine.xi[-1])
    _, d = zoh_tracking(m.A, m.B, m.C, MUS, fine.xi, dt / F, x0, u0, xf, uf)
    assert np.abs(sol.u - d[0][::F]).max() < 2e-5
    assert np.abs(sol.du[3] - d[3][::F]).max() < 0.05 * np.abs(d[3]).max()
    assert np.abs(sol.du[3][[0, -1]] - d[3][[0, -1]]).max() < 0.05 * np.abs(d[3]).max()  # natural end jerk


def test_mu3_spec_end_to_end(tmp_path):
    spec = paper_spec(tmp_path, "jerkw", "{mu1: 1.0e-3, mu2: 5.0e-4, mu3: 2.0e-4}", "{jerk: 1000}", dt=0.02)
    code, _, err = run_cli("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 0, err
    rep = json.loads((tmp_path / "out" / "jerkw" / "report.json").read_text())
    assert rep["weights"] == {"mu1": 1e-3, "mu2": 5e-4, "mu3": 2e-4}
    jerk = [c for c in rep["limits"] if c["quantity"] == "jerk"]
    assert len(jerk) == 2 and all(c["limit"] == 1000 and c["ok"] for c in jerk)
    # the jerk weight lowers the peak jerk
    spec2 = paper_spec(tmp_path, "nojerkw", "{mu1: 1.0e-3, mu2: 5.0e-4}", "{jerk: 1000}", dt=0.02)
    assert run_cli("compile", str(spec2), "--out", str(tmp_path / "out"), "-q")[0] == 0
    rep2 = json.loads((tmp_path / "out" / "nojerkw" / "report.json").read_text())
    peak = lambda r: max(c["peak"] for c in r["limits"] if c["quantity"] == "jerk")  # noqa: E731
    assert peak(rep) < peak(rep2)


def test_mu3_support_too_short(tmp_path):
    spec = paper_spec(tmp_path, "short", "{mu1: 1.0e-3, mu2: 5.0e-4, mu3: 2.0e-4}", "{}\nsupport: 5", dt=0.02)
    code, _, err = run_cli("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 2 and "support 5 is too short for derivative weights up to order 3: needs >= 7" in err
