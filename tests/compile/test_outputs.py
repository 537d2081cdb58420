"""output_files / write_outputs: the exact set of files, and every number in them read back
equal, bit for bit, to the solution arrays it was written from."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
from support.export import robot_outputs
from support.verify import SHORT_CRANE, SHORT_LINEAR, write_spec

from gltrack.compile.compiler import compile_problem
from gltrack.compile.outputs import output_files, write_outputs
from gltrack.spec.build import load_spec

STANDARD = {"setpoints.csv", "trajectory.csv", "setpoints.json", "report.json", "spec.yaml"}


@pytest.fixture(scope="module")
def crane(tmp_path_factory):
    spec = write_spec(tmp_path_factory.mktemp("outputs"), SHORT_CRANE, "crane")
    compiled = load_spec(spec)
    result = compile_problem(compiled)
    return compiled, result, output_files(result, compiled)


def read_csv(text: str) -> tuple[list[str], list[list[str]]]:
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], rows[1:]


def test_the_standard_set_and_nothing_else(crane):
    assert set(crane[2]) == STANDARD


def test_an_export_block_adds_exactly_its_formats():
    assert set(robot_outputs()) == STANDARD | {"cam.csv", "joint_trajectory.yaml", "multi_dof_trajectory.yaml",
                                               "program.script"}


def test_setpoints_csv_floats_round_trip_bit_for_bit(crane):
    compiled, result, files = crane
    sol = result.solution
    header, rows = read_csv(files["setpoints.csv"])
    assert header == ["k", "t", "xT", "xT_vel", "xT_acc", "yT", "yT_vel", "yT_acc"]
    assert len(rows) == len(sol.t) and all(len(r) == 8 for r in rows)
    assert [int(r[0]) for r in rows] == list(range(len(sol.t)))
    assert [float(r[1]) for r in rows] == [round(k * 0.02, 12) for k in range(len(sol.t))]
    for j in range(2):
        for o in range(3):  # position, velocity, acceleration
            col = np.array([float(r[2 + 3 * j + o]) for r in rows])
            assert np.array_equal(col, sol.du[o][:, j]), (j, o)


def test_trajectory_csv_is_the_reference_and_the_predicted_states(crane):
    compiled, result, files = crane
    header, rows = read_csv(files["trajectory.csv"])
    assert header == ["k", "t", "ref_xL", "ref_yL", "xL", "vxL", "yL", "vyL"]
    data = np.array([[float(v) for v in r[2:]] for r in rows])
    assert np.array_equal(data[:, :2], compiled.problem.reference.xi)
    assert np.array_equal(data[:, 2:], result.solution.x)


def test_setpoints_json_and_report_json(crane):
    compiled, result, files = crane
    sol = result.solution
    doc = json.loads(files["setpoints.json"])
    assert doc["schema"] == "gltrack.setpoints/1" and doc["n"] == len(sol.t) and doc["axes"] == ["xT", "yT"]
    assert doc["spec_sha256"] == compiled.sha256 and doc["units"]["position"] == "m"
    for j, ax in enumerate(("xT", "yT")):
        for o, key in enumerate(("position", "velocity", "acceleration")):
            assert np.array_equal(np.array(doc["setpoints"][ax][key]), sol.du[o][:, j])
    written = json.loads(files["report.json"])
    manifest = written.pop("manifest")  # what report.json adds about the other files
    assert written == json.loads(json.dumps(result.report))
    assert set(manifest) == set(files) - {"report.json"}
    assert files["report.json"].endswith("\n")
    assert files["spec.yaml"] == compiled.raw


def test_a_linear_model_names_its_units_si(tmp_path):
    compiled = load_spec(write_spec(tmp_path, SHORT_LINEAR, "axis"))
    result = compile_problem(compiled)
    files = output_files(result, compiled)
    assert json.loads(files["setpoints.json"])["units"] == {"t": "s", "position": "SI", "velocity": "SI/s",
                                                            "acceleration": "SI/s^2"}
    assert files["setpoints.csv"].splitlines()[0] == "k,t,u,u_vel,u_acc"


def test_write_outputs_writes_those_bytes(tmp_path, crane):
    compiled, result, files = crane
    folder = write_outputs(result, compiled, tmp_path / "out")
    assert folder == tmp_path / "out" / "crane"
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == {
        k: (v.encode() if isinstance(v, str) else v) for k, v in files.items()}
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["crane"]  # no staging folder left
