"""The export pipeline: limits checked on the controller stream, the extended dwell, the report it keeps."""

from __future__ import annotations

import json

import pytest
from support.cli import invoke
from support.export import compile_text, crane_spec, write
from support.paper import ROOT

ROBOT = (ROOT / "specs" / "paper-crane-robot.yaml").read_text()


def _compile(tmp_path, text, name):
    spec = tmp_path / f"{name}.yaml"
    spec.write_text(text.replace("name: paper-crane-robot", f"name: {name}"))
    assert invoke("compile", spec, "--out", tmp_path / "out", "-q").code == 0
    return tmp_path / "out" / name


def test_a_resampled_stream_that_breaks_a_limit_is_a_violation(tmp_path):
    # the grid peak velocity as the limit: the quintic between grid samples goes a bit beyond
    _, base = compile_text(tmp_path, crane_spec())
    vpeak = max(c.peak for c in base.limits if c.quantity == "velocity")
    lim = f"{{velocity: {vpeak * (1 + 1e-9)!r}, acceleration: 8.0}}"
    _, grid_only = compile_text(tmp_path, crane_spec(limits=lim))
    assert grid_only.ok
    path = write(tmp_path, crane_spec("cycle: 0.004", limits=lim, name="tight"), "tight.yaml")
    code, _, err = invoke("compile", path, "--out", tmp_path / "out", "--quiet")
    assert code == 1
    assert "limit violated: xT velocity" in err and "on the 0.004 s controller stream" in err
    rep = json.loads((tmp_path / "out" / "tight" / "report.json").read_text())
    assert rep["ok"] is False
    assert [v["stream"] for v in rep["violations"]] == ["cycle"]
    assert rep["export"]["violations"][0]["quantity"] == "velocity"
    assert (tmp_path / "out" / "tight" / "setpoints.csv").exists()  # files written, as for any violation


def test_extended_dwell_is_reported(tmp_path):
    _, res = compile_text(tmp_path, crane_spec("cycle: 0.008"))
    ex = res.report["export"]
    assert ex["extended_s"] == pytest.approx(0.004) and ex["samples"] == 879
    assert any("extended by 0.004 s" in n for n in ex["notes"])


def test_export_keeps_the_automatic_weights_in_the_report(tmp_path):
    text = ROBOT.replace("weights: {mu1: 0.5e-3, mu2: 0.5e-3}", "weights: auto").replace(
        "limits: {velocity: 1.0, acceleration: 8.0}", "limits: {velocity: 0.5, acceleration: 3.0}")
    folder = _compile(tmp_path, text, "auto")
    rep = json.loads((folder / "report.json").read_text())
    assert rep["weights"]["mode"] == "auto" and rep["weights"]["solves"] > 1
    assert rep["export"]["resampled"] is True
    assert any(c.get("stream") == "cycle" for c in rep["limits"])
    assert rep["ok"] is True
