"""Numerical traps: a correct result or a clear exit 3 naming the cause; residuals and a
conditioning estimate always in report.json."""

from __future__ import annotations

import json

import numpy as np
import pytest
from support.cli import invoke
from support.fuzz import assert_nothing_written, assert_one_error_line, check_folder_consistent
from support.paper import DATA, ROOT

PAPER = (ROOT / "specs" / "paper-crane.yaml").read_text()
TRAPS = DATA / "trapspecs"
WP = "[[0, 0], [0.30, 0], [0.32, 0.16], [0.02, 0.16], [0, 0]]"


def compile_text(tmp_path, text, name="s"):
    spec = tmp_path / f"{name}.yaml"
    spec.write_text(text)
    out = tmp_path / f"out-{name}"
    code, _, err = invoke("compile", spec, "--out", out, "-q")
    return code, err, spec, out


def setpoints(folder):
    return np.loadtxt(folder / "setpoints.csv", delimiter=",", skiprows=1)


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("paper")
    code, err, _, out = compile_text(tmp, PAPER)
    assert code == 0, err
    return setpoints(out / "paper-crane")


@pytest.mark.parametrize("mu", ["1.0e-9", "1.0e-14"])
def test_tiny_mu_is_a_clear_exit_3(tmp_path, mu):
    code, err, spec, out = compile_text(tmp_path, PAPER.replace("mu1: 0.5e-3, mu2: 0.5e-3", f"mu1: {mu}, mu2: {mu}"))
    assert code == 3, err
    assert_one_error_line(err, spec)
    # too small for the grid (its exponents need more than 16x refinement) or ill-conditioned: said so
    assert ("too coarse for these weights" in err or ("ill-conditioned" in err and "condition estimate" in err)) \
        and "larger weights" in err, err
    assert_nothing_written(out)


def test_far_from_origin_is_the_shifted_result(tmp_path, paper):
    far = "[[10000, 10000], [10000.30, 10000], [10000.32, 10000.16], [10000.02, 10000.16], [10000, 10000]]"
    code, err, _, out = compile_text(tmp_path, PAPER.replace(WP, far))
    assert code == 0, err
    rep = check_folder_consistent(out / "paper-crane")
    s = setpoints(out / "paper-crane")
    for j in (2, 5):  # positions: translation invariance, to 1e-8 m (1e-12 relative to the 1e4 m offset)
        assert np.abs(s[:, j] - 1e4 - paper[:, j]).max() < 2e-8
    for j in (3, 6):
        assert np.abs(s[:, j] - paper[:, j]).max() < 5e-7
    for j in (4, 7):
        assert np.abs(s[:, j] - paper[:, j]).max() < 1e-5
    assert rep["metrics"]["max_error"] == pytest.approx(0.009163, abs=1e-5)


def test_long_dwell_converges(tmp_path):
    # 60 s at rest at each end: the motion part equals that with 30 s (the anticipation has died out)
    outs = {}
    for d in (30, 60):
        code, err, _, out = compile_text(tmp_path, PAPER.replace("dwell: [1.5, 1.5]", f"dwell: [{d}, {d}]"), f"d{d}")
        assert code == 0, err
        rep = check_folder_consistent(out / "paper-crane")
        assert rep["residuals"]["condition_estimate"] is not None
        outs[d] = setpoints(out / "paper-crane")
    sh = 3000  # 30 s more dwell at 10 ms
    a, b = outs[30], outs[60][sh:sh + len(outs[30])]
    assert np.abs(a[:, 2] - b[:, 2]).max() < 1e-6 and np.abs(a[:, 5] - b[:, 5]).max() < 1e-6
    assert np.abs(outs[60][:sh, 2]).max() < 1e-6  # at rest during the extra dwell


def test_unstable_model_is_correct(tmp_path):
    # positive eigenvalue (sqrt(2)-ish): the result must converge under refinement and track the path
    text = (TRAPS / "unstable.yaml").read_text()
    res = {}
    for dt in ("0.01", "0.005"):
        code, err, _, out = compile_text(tmp_path, text.replace("dt: 0.01", f"dt: {dt}"), f"u{dt}")
        assert code == 0, err
        rep = check_folder_consistent(out / "unstable")
        assert "condition_estimate" in rep["residuals"] and rep["residuals"]["dynamics_rel"] < 1e-7
        res[dt] = setpoints(out / "unstable")
    coarse, fine = res["0.01"], res["0.005"][::2]
    n = min(len(coarse), len(fine))
    # converges, but only to first order on this model (measured: 9.6e-4 m between 10 and 5 ms,
    # 4.7e-4 m between 5 and 2.5 ms); see test_unstable_model_second_order below
    assert np.abs(coarse[:n, 2] - fine[:n, 2]).max() < 2e-3
    assert np.linalg.eigvals(np.array([[0, 1], [2.0, -0.5]])).real.max() > 1  # really unstable


def test_unstable_model_second_order(tmp_path):
    # Was first order only (9.6e-4 m at 10 ms) while the rest conditions over-determined the
    # problem (u'' = 0 forced at the ends); with the conditions of the problem as stated the
    # unstable force-input model converges like the rest.
    text = (TRAPS / "unstable.yaml").read_text()
    res = {}
    for dt in ("0.01", "0.005"):
        code, err, _, out = compile_text(tmp_path, text.replace("dt: 0.01", f"dt: {dt}"), f"u{dt}")
        res[dt] = setpoints(out / "unstable")
    coarse, fine = res["0.01"], res["0.005"][::2]
    assert np.abs(coarse[:, 2] - fine[:, 2]).max() < 1e-4


def test_uncontrollable_tracked_output_is_a_clear_exit_3(tmp_path):
    # the only tracked state cannot be moved by the input
    code, err, spec, out = compile_text(tmp_path, (TRAPS / "uncontrollable.yaml").read_text())
    assert code == 3, err
    assert_one_error_line(err, spec)
    assert "numerically singular" in err or "cannot be moved by the inputs" in err, err
    assert_nothing_written(out)


def test_partly_uncontrollable_outputs_give_the_optimum(tmp_path):
    # b cannot move (b' = -b, no input): the optimum tracks a and leaves b at rest; the report says
    # how far b is from the path
    code, err, _, out = compile_text(tmp_path, (TRAPS / "uncontrollable2.yaml").read_text())
    if code == 3:  # the banded factorisation sees the (near) singular direction: refused, named
        assert "cannot be moved by the inputs" in err and err.count("\n") == 1, err
        assert_nothing_written(out)
        return
    assert code == 0, err
    rep = json.loads((out / "uncontrollable2" / "report.json").read_text())
    traj = np.loadtxt(out / "uncontrollable2" / "trajectory.csv", delimiter=",", skiprows=1)
    assert np.abs(traj[:, -1]).max() < 1e-9  # state b never moves
    assert rep["metrics"]["max_error"] >= 0.2 - 1e-6


def test_exit_3_names_the_spec_in_a_batch(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text((TRAPS / "uncontrollable.yaml").read_text())
    code, _, err = invoke("compile", ROOT / "specs" / "paper-crane.yaml", bad, "--out", tmp_path / "o", "-q",
                          "--keep-going")
    assert code == 3 and err.startswith(f"gltrack: error: {bad}: the tracked output b cannot be moved by the inputs"), err
