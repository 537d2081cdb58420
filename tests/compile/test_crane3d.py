"""crane3d end to end: three axes written (xT, yT, l), limits on all three, every format
carries the hoist; the written setpoints are the solve's (no re-derivation)."""

from __future__ import annotations

import numpy as np
from support.cli import invoke
from support.export import compile_text, write
from support.paper import ROOT

from gltrack.compile.outputs import output_files

BASE = (ROOT / "tests" / "data" / "crane3d-hoist.yaml").read_text()


def test_three_axes_and_limits_on_all(tmp_path):
    compiled, res = compile_text(tmp_path, BASE)
    assert res.ok
    assert list(res.setpoints) == ["xT", "yT", "l"]
    assert {c.axis for c in res.limits} >= {"xT", "yT", "l"}
    sp = res.setpoints["l"]
    t = res.solution.t
    # the hoist setpoints are the plan, its derivatives in closed form
    plan = compiled.problem.hoist
    d = plan.derivatives(t, 4)
    for k in range(4):
        assert np.abs(sp[:, k] - d[k]).max() < 1e-12
    # zL = height - l tracks the z reference within the blends' lag, and ends at rest on it
    zl = res.solution.x[:, 4]
    zref = compiled.problem.reference3.xi[:, 2]
    assert abs(zl[-1] - zref[-1]) < 1e-12 and abs(zl[0] - zref[0]) < 1e-12
    assert np.abs(zl - zref).max() < 0.02
    files = output_files(res, compiled)
    head = files["setpoints.csv"].splitlines()[0]
    assert head == "k,t,xT,xT_vel,xT_acc,yT,yT_vel,yT_acc,l,l_vel,l_acc"
    assert '"zL"' in files["setpoints.json"] or "zL" in files["report.json"]


def test_hoist_limit_violation_exits_1(tmp_path):
    text = BASE.replace("velocity: {l: 0.3}", "velocity: {l: 0.05}")
    r = invoke("compile", write(tmp_path, text), "-o", tmp_path / "out")
    assert r.code == 1, r.stderr
    assert "l velocity peak" in r.stderr


def test_every_format_carries_the_hoist(tmp_path):
    text = BASE + "export:\n  cycle: 0.008\n  formats: [csv, json, cam, ros2, urscript]\n" \
                  "  frame: {offset: [0.4, 0.0, 0.1]}\n"
    compiled, res = compile_text(tmp_path, text)
    files = output_files(res, compiled)
    assert "l_pos_m" in files["cam.csv"].splitlines()[0]
    assert 'joint_names: ["xT", "yT", "l"]' in files["joint_trajectory.yaml"]
    # URScript and the multi-DOF trajectory: the hoist is the pose's z (offset 0.1 + l = 1.1 at the start)
    assert "p[0.4000000, 0.0000000, 1.1000000" in files["program.script"]
    assert "translation: {x: 0.4, y: 0.0, z: 1.1}" in files["multi_dof_trajectory.yaml"]
    end = 0.1 + 1.8
    assert f"{end:.7f}" in files["program.script"].split("servoj")[-2]


def test_deployment_gate_passes_every_stream(tmp_path):
    """`gltrack check` re-reads every stream (the hoist axis included) against the limits and
    the rest at both ends (trolley above the load, rope length height - z)."""
    text = BASE.replace("name: crane3d-hoist", "name: gate3d") + \
        "export:\n  cycle: 0.008\n  formats: [csv, json, cam, ros2, urscript]\n  frame: {offset: [0.4, 0.0, 0.1]}\n"
    spec = write(tmp_path, text, "gate3d.yaml")
    r = invoke("compile", spec, "-o", tmp_path / "out", "-q")
    assert r.code == 0, r.stderr
    r = invoke("check", tmp_path / "out" / "gate3d")
    assert r.code == 0, r.stdout + r.stderr
    assert "6 streams" in r.stdout + r.stderr
