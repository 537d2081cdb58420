"""Exported streams (another cycle, other units) read back by verify and by the gate."""

import json

import pytest
from support.cli import invoke
from support.paper import ROOT

ROBOT = (ROOT / "specs" / "paper-crane-robot.yaml").read_text()


def _compile(tmp_path, text, name):
    spec = tmp_path / f"{name}.yaml"
    spec.write_text(text.replace("name: paper-crane-robot", f"name: {name}"))
    assert invoke("compile", spec, "--out", tmp_path / "out", "-q").code == 0
    return tmp_path / "out" / name


@pytest.mark.slow
def test_verify_reads_an_exported_stream_in_other_units(tmp_path):
    folder = _compile(tmp_path, ROBOT.replace("  units: {length: m, time: s}", "  units: {length: mm, time: ms}"),
                      "mm")
    assert invoke("verify", folder).code == 0
    doc = json.loads((folder / "verify.json").read_text())
    # the 4 ms stream, interpolated back to the grid, reproduces the grid's prediction
    assert doc["simulators"]["linear"]["max_dev_prediction"] < 1e-5
    assert invoke("check", folder).code == 0


