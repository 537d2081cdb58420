"""The verify / evaluate commands: files, exit codes, one-line errors, the HTML report."""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pytest
from support.cli import invoke, one_line_error
from support.verify import SHORT_CRANE, SHORT_LINEAR, compile_to, write_spec

from gltrack.core.hermite import SetpointPath
from gltrack.io.outdir import load_output
from gltrack.verify.simulate import simulate_spherical


@pytest.mark.slow
def test_verify_writes_json_plots_and_report(verified):
    folder, code = verified
    assert code == 0
    doc = json.loads((folder / "verify.json").read_text())
    assert doc["ok"] is True
    assert set(doc["simulators"]) >= {"linear", "spherical"}
    for m in doc["simulators"].values():
        for k in ("max_dev_reference", "rms_dev_reference", "max_dev_prediction", "max_tilt_deg", "residual_sway_deg"):
            assert isinstance(m[k], float)
    assert doc["baselines"]["zv"]["simulators"]["spherical"]["max_dev_reference"] > 0
    assert doc["sweeps"][0]["param"] == "length"
    for stem in ("verify-path", "verify-setpoints", "verify-deviation", "verify-sweep-length"):
        png = (folder / f"{stem}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        svg = (folder / f"{stem}.svg").read_text()
        assert "<svg" in svg
    assert (folder / "verify-sweep-length.csv").read_text().startswith("value,relative,gls_linear_max_dev_reference")
    # the compile's files are untouched
    assert load_output(folder).report["ok"] is True


def test_rerun_replaces_verify_files_and_compile_removes_them(tmp_path):
    folder = compile_to(tmp_path)
    assert invoke("verify", str(folder), "--sweep", "mass=-5%:5%:2", "--no-plots", "--settle", "1", "-q").code == 0
    assert (folder / "verify-sweep-mass.csv").exists() and (folder / "report.html").exists()
    assert invoke("verify", str(folder), "--no-plots", "--settle", "1", "-q").code == 0
    assert not (folder / "verify-sweep-mass.csv").exists()  # stale results of the old run are gone
    leftovers = [p.name for p in folder.parent.iterdir() if p.name.startswith(".gltrack-")]
    assert leftovers == []
    spec = write_spec(tmp_path, SHORT_CRANE)
    assert invoke("compile", str(spec), "--out", str(folder.parent), "-q").code == 0
    assert not (folder / "verify.json").exists()  # new setpoints: the old verification no longer holds


@pytest.mark.slow
def test_compile_verify_option(tmp_path):
    spec = write_spec(tmp_path, SHORT_CRANE, "cv")
    assert invoke("compile", str(spec), "--out", str(tmp_path / "o"), "--verify", "-q").code == 0
    doc = json.loads((tmp_path / "o" / "cv" / "verify.json").read_text())
    assert doc["ok"] and doc["interpolation"] == "quintic"


def test_broken_tolerance_exits_1(tmp_path):
    folder = compile_to(tmp_path)
    code, _, err = invoke("verify", folder, "--tol-model", "1e-9", "--no-plots", "--settle", "1", "-q")
    assert code == 1
    assert "verification failed: spherical: max_dev_prediction" in err
    assert json.loads((folder / "verify.json").read_text())["ok"] is False


def test_tilt_bound_warns_without_failing(tmp_path):
    folder = compile_to(tmp_path)
    r = invoke("verify", folder, "--tilt-bound", "0.1", "--no-plots", "--settle", "1", "-q")
    assert r.code == 0
    assert "small-angle bound" in r.stderr


def test_missing_and_corrupt_folders_exit_2(tmp_path):
    r = invoke("verify", str(tmp_path / "nope"))
    assert r.code == 2
    assert "no such output folder" in one_line_error(r)
    folder = compile_to(tmp_path)
    bad = tmp_path / "bad"
    shutil.copytree(folder, bad)
    (bad / "setpoints.csv").write_text("k,t,xT,xT_vel,xT_acc,yT,yT_vel,yT_acc\n0,0.0,0,0,0,0,0,0\n1,0.02,x,0,0,0,0,0\n")
    r = invoke("verify", str(bad))
    assert r.code == 2
    assert "setpoints.csv:3: a value is not a number" in one_line_error(r)
    (bad / "setpoints.csv").unlink()
    r = invoke("verify", str(bad))
    assert r.code == 2
    assert "setpoints.csv: missing" in one_line_error(r)
    shutil.rmtree(bad)
    shutil.copytree(folder, bad)
    (bad / "spec.yaml").write_text((bad / "spec.yaml").read_text() + "\n# edited\n")
    r = invoke("verify", str(bad))
    assert r.code == 2
    assert "does not match report.json" in one_line_error(r)
    (bad / "report.json").write_text("{not json")
    r = invoke("verify", str(bad))
    assert r.code == 2
    assert "report.json: not valid JSON" in one_line_error(r)


@pytest.mark.parametrize("args,msg", [
    (["--sweep", "rope=-5%:5%:3"], "unknown model parameter 'rope'"),
    (["--sweep", "length=-5%"], "expected NAME=LO:HI:N"),
    (["--interp", "spline"], "--interp: must be one of"),
    (["--baseline", "zvdd"], "--baseline must be one of"),
    (["--tol-prediction", "-1"], "--tol-prediction must be a positive number"),
])
def test_bad_options_exit_2(tmp_path, args, msg):
    folder = compile_to(tmp_path)
    r = invoke("verify", str(folder), "--no-plots", *args)
    assert r.code == 2
    assert msg in one_line_error(r)


def test_linear_spec_verifies_with_a_note(tmp_path):
    folder = compile_to(tmp_path, SHORT_LINEAR, "axis")
    r = invoke("verify", folder, "--no-plots", "--settle", "1")
    assert r.code == 0
    doc = json.loads((folder / "verify.json").read_text())
    assert list(doc["simulators"]) == ["linear"] and "spherical" in doc["skipped"]
    assert "spherical skipped" in r.stderr


# -- evaluate ---------------------------------------------------------------------------------

def _measured_csv(folder, path, shift, noise=3e-4, n=300, seed=3, prediction=False):
    out = load_output(folder)
    t = np.arange(len(out.t) + 60) * out.dt
    if prediction:
        ys = np.column_stack([np.interp(t, out.t, out.predicted_outputs[:, j]) for j in range(2)])
    else:
        p = SetpointPath(out.dt, out.pos, out.vel, out.acc, "quintic")
        ys = simulate_spherical(p, t, length=1.0, mass=0.5).y
    rng = np.random.default_rng(seed)
    tm = np.sort(rng.uniform(0, t[-1], n))  # camera frames, irregular
    Y = np.column_stack([np.interp(tm, t, ys[:, j]) for j in range(2)]) + rng.normal(0, noise, (n, 2))
    lines = ["# laser dot, pixels converted to metres", "frame,yL,t,xL"]
    lines += [f"{i},{float(y[1])!r},{float(ti + shift)!r},{float(y[0])!r}" for i, (ti, y) in enumerate(zip(tm, Y))]
    path.write_text("\n".join(lines) + "\n")
    return out


def test_evaluate_aligns_time_and_reports_errors(tmp_path):
    folder = compile_to(tmp_path)
    csvp = tmp_path / "meas.csv"
    out = _measured_csv(folder, csvp, shift=0.237, noise=0.0, prediction=True)
    assert invoke("evaluate", str(folder), str(csvp), "--no-plots", "-q").code == 0
    doc = json.loads((folder / "evaluate.json").read_text())
    assert doc["offset_s"] == pytest.approx(0.237, abs=2e-4)  # sub-sample (dt = 20 ms)
    assert doc["prediction"]["max"] < 2e-4  # the measurement *is* the prediction, resampled
    assert doc["reference"]["max"] == pytest.approx(out.report["metrics"]["max_error"], rel=0.1)
    assert set(doc["reference"]["per_output"]) == {"xL", "yL"}
    assert (folder / "evaluate-aligned.csv").read_text().startswith("t_measured,t,measured_xL")


@pytest.mark.slow
def test_evaluate_simulated_measurement_with_noise_and_plots(tmp_path):
    folder = compile_to(tmp_path)
    csvp = tmp_path / "meas.csv"
    _measured_csv(folder, csvp, shift=-0.3)
    assert invoke("verify", str(folder), "--settle", "1", "-q").code == 0
    assert invoke("evaluate", str(folder), str(csvp), "-q").code == 0
    doc = json.loads((folder / "evaluate.json").read_text())
    assert doc["offset_s"] == pytest.approx(-0.3, abs=0.01)
    assert 3e-4 < doc["prediction"]["rms"] < 5e-3
    for f in ("evaluate-path.png", "evaluate-path.svg", "evaluate-time.png", "evaluate-time.svg"):
        assert (folder / f).stat().st_size > 1000
    html = (folder / "report.html").read_text()
    # one report with both: the verification plots stay embedded beside the measurement ones
    assert "Measured data" in html and "Verification" in html
    assert len(re.findall(r'src="data:image/png;base64,', html)) == len(doc["plots"]) + \
        len(json.loads((folder / "verify.json").read_text())["plots"])
    # offsets given or switched off; a tolerance
    assert invoke("evaluate", str(folder), str(csvp), "--offset", "none", "--no-plots", "-q").code == 0
    assert json.loads((folder / "evaluate.json").read_text())["offset_s"] == 0.0
    assert invoke("evaluate", str(folder), str(csvp), "--offset", "-0.3", "--tol-prediction", "1e-6",
                  "--no-plots", "-q").code == 1


@pytest.mark.parametrize("content,msg", [
    ("t,xL\n0,0\n1,0\n", "missing column(s) yL"),
    ("t,xL,yL\n0,0,0\n0,1,1\n", "meas.csv:3: t must increase"),
    ("t,xL,yL\n0,0,0\n0.1,a,1\n", "meas.csv:3: a value is not a number"),
    ("t,xL,yL\n0,0,0\n", "needs at least 2 data rows"),
    ("", "empty file"),
])
def test_evaluate_bad_csv_exit_2(tmp_path, content, msg):
    folder = compile_to(tmp_path)
    p = tmp_path / "meas.csv"
    p.write_text(content)
    r = invoke("evaluate", str(folder), str(p), "--no-plots")
    assert r.code == 2
    assert msg in one_line_error(r)


def test_evaluate_missing_file_exit_2(tmp_path):
    folder = compile_to(tmp_path)
    r = invoke("evaluate", str(folder), str(tmp_path / "none.csv"))
    assert r.code == 2
    assert "no such file" in one_line_error(r)


def test_mujoco_requested_but_unavailable_exits_2(tmp_path, monkeypatch):
    import gltrack.verify.mjsim

    folder = compile_to(tmp_path)
    monkeypatch.setattr(gltrack.verify.mjsim, "available", lambda: "MuJoCo is not installed (test)")
    r = invoke("verify", str(folder), "--mujoco", "--no-plots")
    assert r.code == 2
    assert "--mujoco: MuJoCo is not installed (test)" in one_line_error(r)
    assert not (folder / "verify.json").exists()
