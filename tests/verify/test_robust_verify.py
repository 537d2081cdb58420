"""``gltrack verify`` on a robust program (issue 15): the nominal program runs beside it."""

from __future__ import annotations

import json

from support.cli import invoke
from support.limits import PAPER_MODEL, PAPER_REF


def test_verify_shows_the_nominal_program_beside_the_robust_one(tmp_path):
    text = (f"name: rb\n{PAPER_MODEL}{PAPER_REF.replace('dt: 0.01', 'dt: 0.02')}"
            "weights: {mu1: 0.5e-3, mu2: 0.5e-3}\nlimits: {velocity: 1.0, acceleration: 8.0}\n"
            "robust:\n  params: {length: ['-20%', '+20%']}\n  scenarios: 3\n  residual: 0.005\n")
    spec = tmp_path / "rb.yaml"
    spec.write_text(text)
    assert invoke("compile", spec, "-o", tmp_path / "out", "-q").code == 0
    folder = tmp_path / "out" / "rb"
    r = invoke("verify", folder, "--sweep", "length=-20%:+20%:3", "--no-plots", "-q", "--tol-sway", "5")
    assert r.code == 0, r.stderr
    doc = json.loads((folder / "verify.json").read_text())
    nominal = doc["baselines"]["nominal"]["simulators"]["linear"]
    robust = doc["simulators"]["linear"]
    # the nominal program tracks far better on the nominal model, and sways far more off it
    assert nominal["rms_dev_reference"] < 0.2 * robust["rms_dev_reference"]
    sw = doc["sweeps"][0]
    worst_robust = max(row["residual_dev"] for row in sw["gls"]["linear"])
    worst_nominal = max(row["residual_dev"] for row in sw["baselines"]["nominal"]["linear"])
    assert worst_robust <= 0.005 * (1 + 1e-3) < worst_nominal
