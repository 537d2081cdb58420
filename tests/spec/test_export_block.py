"""The export block of a spec: strict validation and the model-dependent checks."""

from __future__ import annotations

import json

import pytest
from support.export import axis_spec, compile_text, crane_spec, write

from gltrack.errors import SpecError
from gltrack.spec.build import load_spec


@pytest.mark.parametrize("export, where, message", [
    ("cycle: 0.004\nbogus: 1", "export.bogus", "unknown key"),
    ("frame: {offset: [0, 0, 0], tilt: 3}", "export.frame.tilt", "unknown key"),
    ("units: {length: cm}", "export.units.length", "must be one of"),
    ("cycle: -0.004", "export.cycle", "must be > 0"),
    ("cycle: '0.004'", "export.cycle", "must be a number"),
    ("formats: [csv, pdf]", "export.formats[1]", "must be one of"),
    ("formats: [cam, cam]", "export.formats", "must not repeat"),
    ("frame: {offset: [0, 0]}", "export.frame.offset", "at least 3"),
    ("formats: [urscript]\ncycle: 0.003", "export.cycle", "multiple of 0.002"),
    ("formats: [urscript]\ncycle: 0.004\nurscript: {controller: cb3}", "export.cycle", "multiple of 0.008"),
    ("formats: [urscript]\nurscript: {gain: 50}", "export.urscript.gain", "between 100 and 2000"),
    ("formats: [urscript]\nurscript: {lookahead_time: 0.5}", "export.urscript.lookahead_time", "0.03 and 0.2"),
    ("formats: [urscript]\ncycle: 0.002\nurscript: {max_samples: 1000}", "export.urscript.max_samples",
     "more than max_samples"),
    ("formats: [ros2]\ncycle: 0.0012345678901", "export.cycle", "whole number of nanoseconds"),
    ("formats: [ros2]\nros2: {joint_names: [a]}", "export.ros2.joint_names", "needs 2 different names"),
    ("formats: [csv]\ncam: {decimals: 3}", "export.cam", "not in export.formats"),
    ("frame: {axes: [xT, zz]}", "export.frame.axes[1]", "is not an input"),
    ("frame: {axes: [xT, xT]}", "export.frame.axes", "2 or 3 different inputs"),
    ("cam: {decimals: 30}\nformats: [cam]", "export.cam.decimals", "between 0 and 17"),
    ("json: {units: {time: h}}", "export.json.units.time", "must be one of"),
])
def test_invalid_export_blocks(tmp_path, export, where, message):
    path = write(tmp_path, crane_spec(export))
    with pytest.raises(SpecError) as ei:
        load_spec(path)
    err = ei.value
    assert err.path == where, str(err)
    assert message in err.message, str(err)
    assert err.line is not None and err.line >= 13  # the export block's line, not the top


def test_cartesian_formats_need_two_or_three_axes(tmp_path):
    with pytest.raises(SpecError) as ei:
        load_spec(write(tmp_path, axis_spec("formats: [urscript]")))
    assert ei.value.path == "export.formats[0]" and "needs 2 or 3 position axes" in ei.value.message
    with pytest.raises(SpecError) as ei:
        load_spec(write(tmp_path, axis_spec("frame: {offset: [1, 0, 0]}")))
    assert ei.value.path == "export.frame"
    # a 1-D model gets the joint trajectory, and the report says why there is no Cartesian one
    compiled, res = compile_text(tmp_path, axis_spec("formats: [ros2, cam]\ncycle: 0.005"))
    ex = res.report["export"]
    assert ex["files"] == ["setpoints.csv", "setpoints.json", "joint_trajectory.yaml", "cam.csv"]
    assert any("multi_dof_trajectory.yaml not written" in n for n in ex["notes"])


def test_height_only_with_two_axes(tmp_path):
    text = """\
model:
  type: linear
  states: [x, y, z]
  inputs: [ux, uy, uz]
  A: [[-1, 0, 0], [0, -1, 0], [0, 0, -1]]
  B: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
  outputs: [x, y, z]
reference: {dt: 0.01, dwell: 0.5, waypoints: [[0, 0, 0], [0.1, 0.2, 0.05]], speeds: 0.2}
weights: {mu1: 1.0e-3, mu2: 1.0e-3}
export:
  frame: {height: 0.2}
"""
    with pytest.raises(SpecError) as ei:
        load_spec(write(tmp_path, text))
    assert ei.value.path == "export.frame.height"
    compiled, res = compile_text(tmp_path, text.replace("frame: {height: 0.2}", "formats: [urscript, ros2]\n"
                                                        "  frame: {offset: [0.1, 0, 0.2]}\n  cycle: 0.002"))
    assert res.report["export"]["cartesian_axes"] == ["ux", "uy", "uz"]


def test_schema_includes_the_export_block():
    from gltrack.spec.schema import json_schema

    schema = json.dumps(json_schema())
    for key in ("cycle", "rotation_deg", "lookahead_time", "joint_names", "decimals"):
        assert key in schema
