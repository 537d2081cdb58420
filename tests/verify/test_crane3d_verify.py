"""``gltrack verify`` on a crane3d output: the issue's target on the paper's path while
lowering the load from z = 2.0 m to 1.2 m (rope 1.0 m -> 1.8 m, height 3 m), simulated on the
nonlinear spherical pendulum with the varying rope, against the plan for a fixed rope at the
mean length played with the same hoist."""

from __future__ import annotations

import json
import shutil

from support.cli import invoke
from support.paper import ROOT

SPEC = ROOT / "tests" / "data" / "crane3d-hoist.yaml"


def test_target_table(tmp_path):
    spec = tmp_path / "crane3d-hoist.yaml"
    shutil.copy(SPEC, spec)
    r = invoke("compile", spec, "-o", tmp_path / "out")
    assert r.code == 0, r.stderr
    folder = tmp_path / "out" / "crane3d-hoist"
    r = invoke("verify", folder)
    assert r.code == 0, r.stdout + r.stderr
    doc = json.loads((folder / "verify.json").read_text())
    assert doc["model"] == "crane3d" and doc["ok"]
    # the written prediction is the time-varying model's: the linear simulation replays it
    assert doc["simulators"]["linear"]["max_dev_prediction"] < 1e-6
    assert doc["simulators"]["spherical"]["constraint_error_max"] < 1e-8
    gls = doc["simulators"]["spherical"]
    base = doc["baselines"]["fixed-mean"]["simulators"]["spherical"]
    assert abs(doc["baselines"]["fixed-mean"]["length_m"] - 1.4) < 0.01
    rms, sway = gls["horizontal_rms_dev_reference"], gls["horizontal_residual_dev"]
    assert rms <= 4e-3 and sway <= 5e-3  # measured: 1.75 mm, 2.13 mm
    assert base["horizontal_rms_dev_reference"] >= 5 * rms  # measured: x11.8
    assert base["horizontal_residual_dev"] >= 5 * sway  # measured: x15.9
