"""The command line: exit codes, files written (or not), messages, every shipped spec."""

import json
import os

import numpy as np
import pytest
from support.cli import invoke, run_cli
from support.paper import PAPER, SPECS

from gltrack import __version__


@pytest.mark.parametrize("spec", SPECS, ids=[s.stem for s in SPECS])
def test_every_shipped_spec_compiles_within_limits(spec, tmp_path):
    assert invoke("compile", str(spec), "--out", str(tmp_path), "-q").code == 0
    folders = [p for p in tmp_path.iterdir()]
    assert len(folders) == 1
    rep = json.loads((folders[0] / "report.json").read_text())
    assert rep["ok"] is True
    for f in ("setpoints.csv", "trajectory.csv", "setpoints.json", "spec.yaml"):
        assert (folders[0] / f).is_file()


def test_paper_outputs_formats(tmp_path):
    assert invoke("compile", str(PAPER), "--out", str(tmp_path), "-q").code == 0
    d = tmp_path / "paper-crane"
    rep = json.loads((d / "report.json").read_text())
    for key in ("ok", "spec", "spec_sha256", "gltrack_version", "n", "dt", "weights", "metrics", "limits",
                "residuals"):
        assert key in rep
    assert rep["gltrack_version"] == __version__ and rep["n"] == 703 and rep["dt"] == 0.01
    assert set(rep["metrics"]) >= {"rms_error", "max_error", "max_tilt_deg"}
    for c in rep["limits"]:
        assert set(c) >= {"quantity", "axis", "limit", "peak", "k", "t", "ok"}
    header = (d / "setpoints.csv").read_text().splitlines()[0]
    assert header == "k,t,xT,xT_vel,xT_acc,yT,yT_vel,yT_acc"
    data = np.loadtxt(d / "setpoints.csv", delimiter=",", skiprows=1)
    assert data.shape == (703, 8)
    assert np.array_equal(data[:, 0], np.arange(703))
    assert np.allclose(data[:, 1], np.arange(703) * 0.01, atol=1e-12)
    # the written velocities/accelerations agree with the written positions
    u, v, a = data[:, 2], data[:, 3], data[:, 4]
    assert np.abs((u[2:] - u[:-2]) / 0.02 - v[1:-1]).max() < 1e-3
    assert np.abs((u[2:] - 2 * u[1:-1] + u[:-2]) / 1e-4 - a[1:-1]).max() < 0.02
    traj = (d / "trajectory.csv").read_text().splitlines()[0]
    assert traj == "k,t,ref_xL,ref_yL,xL,vxL,yL,vyL"
    sp = json.loads((d / "setpoints.json").read_text())
    assert sp["axes"] == ["xT", "yT"] and sp["dt"] == 0.01 and sp["spec_sha256"] == rep["spec_sha256"]
    assert (d / "spec.yaml").read_bytes() == PAPER.read_bytes()
    # peaks in the report are those of the written file
    vel = [c for c in rep["limits"] if c["quantity"] == "velocity" and c["axis"] == "xT"][0]
    assert vel["peak"] == pytest.approx(np.abs(v).max(), rel=1e-12)


def test_limit_violation_exit_1_files_written(tmp_path):
    spec = tmp_path / "tight.yaml"
    spec.write_text(PAPER.read_text().replace("limits: {velocity: 1.0, acceleration: 8.0}",
                                              "limits: {velocity: 0.5, acceleration: 8.0}").replace(
        "name: paper-crane", "name: tight"))
    rc, out, err = run_cli("compile", spec, "--out", tmp_path / "o")
    assert rc == 1
    assert "limit violated" in err and "xT velocity" in err
    rep = json.loads((tmp_path / "o" / "tight" / "report.json").read_text())
    assert rep["ok"] is False and rep["violations"]
    assert "FAIL" in out


def test_invalid_spec_exit_2_one_line_nothing_written(tmp_path):
    spec = tmp_path / "bad.yaml"
    spec.write_text(PAPER.read_text().replace("dt: 0.01", "dt: -0.01"))
    rc, out, err = run_cli("compile", spec, "--out", tmp_path / "o")
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "bad.yaml:" in lines[0] and "reference.dt" in lines[0]
    assert "Traceback" not in err
    assert not (tmp_path / "o" / "paper-crane").exists()


def test_missing_file_and_usage_errors_exit_2(tmp_path):
    rc, _, err = run_cli("compile", tmp_path / "nope.yaml")
    assert rc == 2 and "no such file" in err and "Traceback" not in err
    rc, _, err = run_cli("compile", PAPER, "--solver", "magic", "--out", tmp_path)
    assert rc == 2 and "--solver" in err
    rc, _, err = run_cli("compile", PAPER, "--no-such-option")
    assert rc == 2 and "Traceback" not in err


def test_solve_failure_exit_3(tmp_path):
    spec = tmp_path / "unmovable.yaml"
    spec.write_text(
        "model:\n  type: linear\n  states: [a, b]\n  inputs: [u]\n"
        "  A: [[-1, 0], [0, -1]]\n  B: [[1], [0]]\n  outputs: [b]\n"
        "reference: {dt: 0.01, dwell: 1.0, waypoints: [[0], [1]], speeds: 0.5}\n"
        "weights: {mu1: 1.0e-3, mu2: 1.0e-3}\n")
    rc, _, err = run_cli("compile", spec, "--out", tmp_path / "o")
    assert rc == 3 and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o" / "unmovable").exists()


def test_failed_recompile_keeps_previous_complete_set(tmp_path):
    spec = tmp_path / "s.yaml"
    spec.write_text(PAPER.read_text().replace("name: paper-crane", "name: s"))
    assert invoke("compile", str(spec), "--out", str(tmp_path / "o"), "-q").code == 0
    before = {p.name: p.read_bytes() for p in (tmp_path / "o" / "s").iterdir()}
    spec.write_text(spec.read_text().replace("dt: 0.01", "dt: 0"))
    assert invoke("compile", str(spec), "--out", str(tmp_path / "o"), "-q").code == 2
    after = {p.name: p.read_bytes() for p in (tmp_path / "o" / "s").iterdir()}
    assert before == after
    assert [p.name for p in (tmp_path / "o").iterdir()] == ["s"]  # no staging leftovers


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores permissions")
def test_read_only_output_dir_exit_2(tmp_path):
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o500)
    try:
        rc, _, err = run_cli("compile", PAPER, "--out", out)
        assert rc == 2 and "not writable" in err
    finally:
        out.chmod(0o700)


def test_output_path_is_a_file_exit_2(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    rc, _, err = run_cli("compile", PAPER, "--out", f)
    assert rc == 2 and "Traceback" not in err


def test_version_and_schema():
    rc, out, _ = run_cli("--version")
    assert rc == 0 and out.strip() == f"gltrack {__version__}"
    rc, out, _ = run_cli("schema")
    schema = json.loads(out)
    assert rc == 0 and "reference" in schema["properties"]


def test_many_specs_worst_exit_code_and_keep_going(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [1]\n")
    assert invoke("compile", str(bad), str(PAPER), "--out", str(tmp_path / "a"), "-q").code == 2
    assert not (tmp_path / "a" / "paper-crane").exists()
    assert invoke("compile", str(bad), str(PAPER), "--out", str(tmp_path / "b"), "-q", "--keep-going").code == 2
    assert (tmp_path / "b" / "paper-crane" / "report.json").exists()


def test_symlink_in_out_is_replaced_not_followed(tmp_path):
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "keep.txt").write_text("precious")
    out = tmp_path / "o"
    out.mkdir()
    (out / "paper-crane").symlink_to(victim)
    assert invoke("compile", str(PAPER), "--out", str(out), "-q").code == 0
    assert (victim / "keep.txt").read_text() == "precious"
    assert not (victim / "report.json").exists()
    assert not (out / "paper-crane").is_symlink()
