"""Each export format against its definition, on specs/paper-crane-robot.yaml."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
import yaml
from support.export import compile_text, crane_spec, robot_outputs, robot_result

from gltrack.compile.outputs import output_files
from gltrack.core.frames import Frame
from gltrack.export.cam import cam_columns, cam_csv
from gltrack.export.csvfmt import read_setpoints_csv, setpoints_csv
from gltrack.export.jsonfmt import read_setpoints_json
from gltrack.export.ros2 import yaml_float
from gltrack.export.units import Units
from gltrack.export.urscript import parse_program

# --------------------------------------------------------------------------------------------
# ROS 2 message definitions (trajectory_msgs, geometry_msgs, std_msgs, builtin_interfaces),
# written out from the .msg files: field name -> type; [T] is an unbounded sequence of T.
TIME = {"sec": "int32", "nanosec": "uint32"}  # builtin_interfaces/Time
DURATION = {"sec": "int32", "nanosec": "uint32"}  # builtin_interfaces/Duration
HEADER = {"stamp": TIME, "frame_id": "string"}  # std_msgs/Header
JOINT_TRAJECTORY_POINT = {"positions": ["float64"], "velocities": ["float64"], "accelerations": ["float64"],
                          "effort": ["float64"], "time_from_start": DURATION}
JOINT_TRAJECTORY = {"header": HEADER, "joint_names": ["string"], "points": [JOINT_TRAJECTORY_POINT]}
VECTOR3 = {"x": "float64", "y": "float64", "z": "float64"}
QUATERNION = {"x": "float64", "y": "float64", "z": "float64", "w": "float64"}
TRANSFORM = {"translation": VECTOR3, "rotation": QUATERNION}
TWIST = {"linear": VECTOR3, "angular": VECTOR3}
MULTI_DOF_POINT = {"transforms": [TRANSFORM], "velocities": [TWIST], "accelerations": [TWIST],
                   "time_from_start": DURATION}
MULTI_DOF_TRAJECTORY = {"header": HEADER, "joint_names": ["string"], "points": [MULTI_DOF_POINT]}


def load_yaml11(text):
    """What ROS 2 tools do with a message YAML: PyYAML's safe loader (YAML 1.1)."""
    return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))


def conforms(value, schema, where="msg"):
    if isinstance(schema, dict):
        assert isinstance(value, dict), where
        assert set(value) == set(schema), f"{where}: fields {sorted(value)} != {sorted(schema)}"
        for k, sub in schema.items():
            conforms(value[k], sub, f"{where}.{k}")
    elif isinstance(schema, list):
        assert isinstance(value, list), where
        for i, v in enumerate(value):
            conforms(v, schema[0], f"{where}[{i}]")
    elif schema == "float64":
        assert type(value) is float and math.isfinite(value), f"{where}: {value!r}"
    elif schema == "int32":
        assert type(value) is int and -2**31 <= value < 2**31, where
    elif schema == "uint32":
        assert type(value) is int and 0 <= value < 2**32, where
    elif schema == "string":
        assert type(value) is str, where
    else:
        raise AssertionError(schema)


def test_schema_checker_catches_mistakes():
    ok = {"sec": 1, "nanosec": 5}
    conforms(ok, DURATION)
    for bad in ({"sec": 1}, {"sec": 1, "nanosec": 5, "extra": 0}, {"sec": 1.0, "nanosec": 5},
                {"sec": 1, "nanosec": -1}):
        with pytest.raises(AssertionError):
            conforms(bad, DURATION)


def stream():
    _, res = robot_result()
    return res.export.stream


# --------------------------------------------------------------------------------------------
def test_yaml_float_reads_back_as_float_in_yaml_1_1():
    for v in (1e-05, 5e20, -3e-300, 0.0, -0.0, 1.5, 1.6263032587282567e-19, 123456789.0, 1e16):
        s = yaml_float(v)
        back = yaml.safe_load(f"v: {s}")["v"]
        assert type(back) is float and back == v, s


def test_joint_trajectory_matches_the_message_definition():
    doc = load_yaml11(robot_outputs()["joint_trajectory.yaml"])
    conforms(doc, JOINT_TRAJECTORY)
    s = stream()
    assert doc["joint_names"] == ["xT", "yT"]
    assert len(doc["points"]) == s.n
    for k in (0, 1, 2, s.n // 3, s.n - 1):
        pt = doc["points"][k]
        assert pt["positions"] == s.position[k].tolist()
        assert pt["velocities"] == s.velocity[k].tolist()
        assert pt["accelerations"] == s.acceleration[k].tolist()
        assert pt["effort"] == []
        ns = pt["time_from_start"]["sec"] * 10**9 + pt["time_from_start"]["nanosec"]
        assert ns == k * 4_000_000 and pt["time_from_start"]["nanosec"] < 10**9
    assert doc["header"] == {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}


def test_multi_dof_trajectory_matches_the_message_definition_and_the_frame():
    doc = load_yaml11(robot_outputs()["multi_dof_trajectory.yaml"])
    conforms(doc, MULTI_DOF_TRAJECTORY)
    s = stream()
    assert doc["joint_names"] == ["tool0"] and doc["header"]["frame_id"] == "base_link"
    frame = Frame((0.40, -0.15, 0.0), 90.0, 0.30, (0.0, math.pi, 0.0))
    pos = frame.position(s.position)
    vel = frame.vector(s.velocity)
    for k in (0, 5, s.n // 2, s.n - 1):
        pt = doc["points"][k]
        tr = pt["transforms"][0]["translation"]
        assert [tr["x"], tr["y"], tr["z"]] == pos[k].tolist()
        rot = pt["transforms"][0]["rotation"]
        np.testing.assert_allclose([rot["x"], rot["y"], rot["z"], rot["w"]], [0, 1, 0, 0], atol=1e-15)
        lin = pt["velocities"][0]["linear"]
        assert [lin["x"], lin["y"], lin["z"]] == vel[k].tolist()
        assert pt["velocities"][0]["angular"] == {"x": 0.0, "y": 0.0, "z": 0.0}
        assert pt["time_from_start"]["sec"] * 10**9 + pt["time_from_start"]["nanosec"] == k * 4_000_000
    # rotated 90 degrees about z: path x -> base y, path y -> base -x; z is the height
    assert pos[:, 2].min() == pos[:, 2].max() == 0.3
    np.testing.assert_allclose(pos[:, 1], -0.15 + s.position[:, 0], atol=1e-15)
    np.testing.assert_allclose(pos[:, 0], 0.40 - s.position[:, 1], atol=1e-15)


# --------------------------------------------------------------------------------------------
def test_urscript_structure_and_poses():
    text = robot_outputs()["program.script"]
    prog = parse_program(text)
    s = stream()
    assert prog["name"] == "program"
    frame = Frame((0.40, -0.15, 0.0), 90.0, 0.30, (0.0, math.pi, 0.0))
    pos = frame.position(s.position)
    np.testing.assert_allclose(prog["start"][:3], pos[0], atol=5e-8)
    assert len(prog["poses"]) == s.n - 1  # movej to k = 0, then one servoj per cycle
    np.testing.assert_allclose(prog["poses"][:, :3], pos[1:], atol=5e-8)
    np.testing.assert_allclose(prog["poses"][:, 3:], [[0, math.pi, 0]] * (s.n - 1), atol=5e-8)
    assert set(prog["servoj"]) == {(0.004, 0.1, 300.0)}
    assert prog["movej"] == (1.0, 0.5)
    code = [ln for ln in text.splitlines() if not ln.lstrip().startswith("#")]
    assert not any(re.search(r"\de[-+]?\d", ln) for ln in code)  # no exponents
    with pytest.raises(ValueError):
        parse_program(text.replace("  servoj(q", "  servoj(x", 1))


# --------------------------------------------------------------------------------------------
def test_setpoints_csv_round_trip():
    header, data = read_setpoints_csv(robot_outputs()["setpoints.csv"])
    s = stream()
    assert header == ["k", "t", "xT", "xT_vel", "xT_acc", "yT", "yT_vel", "yT_acc"]
    assert np.array_equal(data[:, 0], np.arange(s.n))
    assert np.array_equal(data[:, 1], np.round(np.arange(s.n) * 0.004, 12))
    for j in range(2):
        assert np.array_equal(data[:, 2 + 3 * j], s.position[:, j])
        assert np.array_equal(data[:, 3 + 3 * j], s.velocity[:, j])
        assert np.array_equal(data[:, 4 + 3 * j], s.acceleration[:, j])


def test_setpoints_csv_in_mm_and_ms():
    s = stream()
    header, data = read_setpoints_csv(setpoints_csv(s, ["xT", "yT"], Units("mm", "ms")))
    assert header[:5] == ["k", "t_ms", "xT_mm", "xT_vel_mm_per_ms", "xT_acc_mm_per_ms2"]
    np.testing.assert_allclose(data[:, 1], np.arange(s.n) * 4.0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(data[:, 2], s.position[:, 0] * 1000, rtol=1e-15)
    np.testing.assert_allclose(data[:, 3], s.velocity[:, 0], rtol=1e-15)  # mm/ms = m/s
    np.testing.assert_allclose(data[:, 4], s.acceleration[:, 0] / 1000, rtol=1e-15)
    header, data = read_setpoints_csv(setpoints_csv(s, ["xT", "yT"], Units("mm", "s")))
    assert header[2:5] == ["xT_mm", "xT_vel_mm_per_s", "xT_acc_mm_per_s2"]
    np.testing.assert_allclose(data[:, 4], s.acceleration[:, 0] * 1000, rtol=1e-15)


def test_setpoints_json_round_trip_and_metadata():
    doc, t, arrs = read_setpoints_json(robot_outputs()["setpoints.json"])
    compiled, res = robot_result()
    s = stream()
    assert doc["schema"] == "gltrack.setpoints/2"
    assert doc["spec_sha256"] == compiled.sha256 and doc["gltrack_version"] == res.report["gltrack_version"]
    assert doc["dt"] == doc["cycle"] == 0.004 and doc["solve_dt"] == 0.01 and doc["resampled"] is True
    assert doc["axes"] == ["xT", "yT"] and doc["n"] == s.n
    assert doc["units"] == {"t": "s", "position": "m", "velocity": "m/s", "acceleration": "m/s^2"}
    assert {(c["quantity"], c["axis"]) for c in doc["limits"]} == {
        (q, a) for q in ("velocity", "acceleration", "jerk") for a in ("xT", "yT")}
    lim = {(c["quantity"], c["axis"]): c for c in doc["limits"]}
    assert lim[("velocity", "xT")]["limit"] == 1.0
    assert doc["peaks"]["xT"]["acceleration"] == np.abs(s.acceleration[:, 0]).max()
    assert np.array_equal(t, np.round(np.arange(s.n) * 0.004, 12))
    for j, ax in enumerate(("xT", "yT")):
        assert np.array_equal(arrs[ax], np.column_stack([s.position[:, j], s.velocity[:, j],
                                                         s.acceleration[:, j]]))
    assert doc["frame"]["rotation_deg"] == 90.0


def test_cam_table_layout():
    text = robot_outputs()["cam.csv"]  # mm and s, 9 decimals
    lines = text.splitlines()
    assert lines[0] == ("time_s,xT_pos_mm,xT_vel_mm_per_s,xT_acc_mm_per_s2,"
                        "yT_pos_mm,yT_vel_mm_per_s,yT_acc_mm_per_s2")
    s = stream()
    assert len(lines) == s.n + 1
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    assert data[0, 0] == 0.0 and data[-1, 0] == pytest.approx((s.n - 1) * 0.004, abs=1e-12)
    assert np.allclose(np.diff(data[:, 0]), 0.004, rtol=0, atol=1e-9)  # fixed-cycle master
    np.testing.assert_allclose(data[:, 1], s.position[:, 0] * 1000, atol=5e-10)
    np.testing.assert_allclose(data[:, 2], s.velocity[:, 0] * 1000, atol=5e-10)
    np.testing.assert_allclose(data[:, 3], s.acceleration[:, 0] * 1000, atol=5e-10)
    ms = cam_csv(s, ["xT", "yT"], Units("mm", "ms"))
    assert ms.splitlines()[0].startswith("time_ms,xT_pos_mm,xT_vel_mm_per_ms,xT_acc_mm_per_ms2")
    assert ms.splitlines()[2].startswith("4.000000000,")
    assert "e" not in text.split("\n", 1)[1] and "-0.000000000," not in text
    # options
    alt = cam_csv(s, ["xT", "yT"], Units(), ";", False, None)
    first = alt.splitlines()[0].split(";")
    assert len(first) == 7 and float(first[1]) == s.position[0, 0]
    rows = np.array([[float(v) for v in ln.split(";")] for ln in alt.splitlines()])
    assert np.array_equal(rows[:, 4], s.position[:, 1])  # shortest exact form round-trips
    assert "\t" in cam_csv(s, ["xT", "yT"], Units(), "tab").splitlines()[0]
    assert cam_columns(["a"], Units()) == ["time_s", "a_pos_m", "a_vel_m_per_s", "a_acc_m_per_s2"]


def test_default_export_block_reproduces_the_standard_files(tmp_path):
    """cycle = dt and SI units: setpoints.csv is byte-identical to the output without export."""
    plain_c, plain = compile_text(tmp_path, crane_spec(), "plain.yaml")
    ex_c, ex = compile_text(tmp_path, crane_spec("formats: [csv, json]"), "ex.yaml")
    a, b = output_files(plain, plain_c), output_files(ex, ex_c)
    assert a["setpoints.csv"] == b["setpoints.csv"]
    assert a["trajectory.csv"] == b["trajectory.csv"]
    old = json.loads(a["setpoints.json"])
    new = json.loads(b["setpoints.json"])
    assert old["t"] == new["t"] and old["setpoints"] == new["setpoints"]
    assert ex.report["export"]["resampled"] is False
    assert len(ex.limits) == len(plain.limits)  # nothing resampled, nothing checked twice
