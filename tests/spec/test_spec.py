"""Spec validation: one test per rule, with the message (file, key path, line) matched."""

import textwrap

import pytest

from gltrack.errors import ExprError, SpecError
from gltrack.spec.build import parse_spec
from gltrack.spec.expr import evaluate
from gltrack.spec.schema import json_schema
from gltrack.spec.yamlio import load_yaml

BASE = textwrap.dedent("""\
    name: t
    model:
      type: crane2d
      params: {length: 1.316, mass: 0.419}
    reference:
      dt: 0.01
      dwell: [1.0, 1.0]
      waypoints: [[0, 0], [0.3, 0], [0.3, 0.2]]
      speeds: [0.25, 0.2]
    weights: {mu1: 0.5e-3, mu2: 0.5e-3}
    limits: {velocity: 1.0, acceleration: 8.0}
    """)

LINEAR = textwrap.dedent("""\
    model:
      type: linear
      params: {g: 9.81, l: 1.0}
      states: [x, v]
      inputs: [u]
      A: [[0, 1], [-g/l, 0]]
      B: [[0], [g/l]]
      outputs: [x]
    reference:
      dt: 0.01
      dwell: 1.0
      waypoints: [[0], [0.5]]
      speeds: 0.3
    weights: {mu1: 1.0e-3, mu2: 1.0e-3}
    """)


def compile_text(text, source="spec.yaml"):
    from gltrack.spec.build import compile_spec

    spec, lines = parse_spec(text, source)
    return compile_spec(spec, lines, source)


def err(text):
    with pytest.raises(SpecError) as ei:
        compile_text(text)
    return str(ei.value)


def test_base_specs_are_valid():
    assert compile_text(BASE).reference.n > 100
    assert compile_text(LINEAR).model.A[1, 0] == pytest.approx(-9.81)


def test_unknown_key_names_path_and_line():
    msg = err(BASE.replace("  dt: 0.01", "  dt: 0.01\n  dtt: 0.02"))
    assert msg == "spec.yaml:7: reference.dtt: unknown key 'dtt' (did you mean 'dt'?)"


def test_unknown_top_level_key():
    assert "spec.yaml:12: limts: unknown key 'limts' (did you mean 'limits'?)" == err(BASE + "limts: {velocity: 1}\n")


def test_missing_key():
    msg = err(BASE.replace("  speeds: [0.25, 0.2]\n", ""))
    assert "reference.speeds: required key is missing" in msg and msg.startswith("spec.yaml:5:")


def test_negative_dt():
    assert err(BASE.replace("dt: 0.01", "dt: -0.01")) == "spec.yaml:6: reference.dt: must be > 0, got -0.01"


def test_number_as_string_is_refused():
    assert "reference.dt: must be a number, got '0.01'" in err(BASE.replace("dt: 0.01", 'dt: "0.01"'))


def test_yaml12_exponent_numbers():
    spec, _ = parse_spec(BASE.replace("mu1: 0.5e-3", "mu1: 5e-4").replace("dt: 0.01", "dt: 1e-2"))
    assert spec.weights.mu1 == 5e-4 and spec.reference.dt == 0.01


def test_nan_and_inf_are_refused():
    assert "must be a finite number" in err(BASE.replace("dt: 0.01", "dt: .nan"))
    assert "must be a finite number" in err(BASE.replace("mu1: 0.5e-3", "mu1: .inf"))


def test_zero_speed():
    assert "reference.speeds[1]: must be > 0" in err(BASE.replace("speeds: [0.25, 0.2]", "speeds: [0.25, 0]"))


def test_speed_count():
    assert "needs 2 speeds (one per segment)" in err(BASE.replace("speeds: [0.25, 0.2]", "speeds: [0.25]"))


def test_single_waypoint():
    msg = err(BASE.replace("waypoints: [[0, 0], [0.3, 0], [0.3, 0.2]]", "waypoints: [[0, 0]]").replace(
        "speeds: [0.25, 0.2]", "speeds: 0.2"))
    assert "reference.waypoints: needs at least 2 waypoints, got 1" in msg


def test_repeated_waypoint():
    msg = err(BASE.replace("[[0, 0], [0.3, 0], [0.3, 0.2]]", "[[0, 0], [0.3, 0], [0.3, 0]]"))
    assert "reference.waypoints[2]: repeats the previous waypoint" in msg


def test_waypoint_dimension():
    msg = err(BASE.replace("[[0, 0], [0.3, 0], [0.3, 0.2]]", "[[0, 0], [0.3, 0, 1], [0.3, 0.2]]"))
    assert "reference.waypoints[1]: needs 2 coordinates" in msg


def test_negative_dwell():
    assert "reference.dwell" in err(BASE.replace("dwell: [1.0, 1.0]", "dwell: [-1.0, 1.0]"))


def test_mu2_zero_is_ill_posed():
    assert "weights.mu2: must be > 0" in err(BASE.replace("mu2: 0.5e-3", "mu2: 0"))


def test_bad_name():
    assert "name: name may contain only" in err(BASE.replace("name: t", "name: ../evil"))
    assert "name: name may contain only" in err(BASE.replace("name: t", "name: .hidden"))


def test_unknown_model_type():
    assert "unknown model type 'crane4d'" in err(BASE.replace("type: crane2d", "type: crane4d"))


def test_crane_params_positive():
    assert "model.params.length: must be > 0" in err(BASE.replace("length: 1.316", "length: 0"))


def test_matrix_shape():
    msg = err(LINEAR.replace("A: [[0, 1], [-g/l, 0]]", "A: [[0, 1], [-g/l, 0, 1]]"))
    assert msg == "spec.yaml:6: model.A[1]: must have 2 entries, got 3"
    assert "model.B: must have 2 rows, got 1" in err(LINEAR.replace("B: [[0], [g/l]]", "B: [[0]]"))


def test_expression_unknown_name():
    msg = err(LINEAR.replace("-g/l", "-g/L"))
    assert "model.A[1][0]: unknown name 'L'" in msg


def test_expression_division_by_zero():
    assert "model.A[1][0]: division by zero" in err(LINEAR.replace("-g/l", "-g/(l-1)"))


def test_expression_overflow_is_refused_not_computed():
    assert "overflow" in err(LINEAR.replace("-g/l", "9**9**9"))


def test_expression_no_python_eval():
    assert "unknown function '__import__'" in err(LINEAR.replace("-g/l", '"__import__(\\"os\\")"'))
    assert "unsupported syntax" in err(LINEAR.replace("-g/l", '"(lambda: 1)()"'))


def test_output_must_be_a_state():
    assert "model.outputs[0]: 'y' is not a state" in err(LINEAR.replace("outputs: [x]", "outputs: [y]"))


def test_output_matrix_and_names():
    ok = LINEAR.replace("outputs: [x]", "outputs: [[1, 0]]\n  output_names: [pos]")
    assert compile_text(ok).model.outputs == ("pos",)
    assert "model.output_names: must have 1 names" in err(ok.replace("[pos]", "[a, b]"))


def test_duplicate_signal_names():
    assert "names must be unique" in err(LINEAR.replace("states: [x, v]", "states: [x, x]"))


def test_limit_axis_must_be_an_input():
    assert "limits.velocity.zT: unknown input axis 'zT'" in err(
        BASE.replace("velocity: 1.0", "velocity: {xT: 1.0, zT: 2.0}"))


def test_support_rules():
    assert "support must be an odd integer" in err(BASE + "support: 6\n")
    assert "support: must be" in err(BASE + "support: 3\n") or "too short" in err(BASE + "support: 3\n")


def test_grid_memory_budget_refused_before_allocation():
    msg = err(BASE.replace("dt: 0.01", "dt: 1.0e-9"))
    assert "reference.dt: the grid would have" in msg and "GiB" in msg


def test_yaml_syntax_error_has_line():
    msg = err(BASE.replace("  dt: 0.01", "  dt: [0.01"))
    assert msg.startswith("spec.yaml:") and "invalid YAML" in msg


def test_duplicate_yaml_key():
    assert "duplicate key 'dt'" in err(BASE.replace("  dt: 0.01", "  dt: 0.01\n  dt: 0.02"))


def test_not_a_mapping():
    assert err("- 1\n- 2\n") == "spec.yaml:1: the spec must be a YAML mapping"


def test_alias_bomb_is_bounded():
    bomb = "a: &a [1,1,1,1,1,1,1,1,1,1]\n"
    prev = "a"
    for i in range(8):
        bomb += f"b{i}: &b{i} [*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev}]\n"
        prev = f"b{i}"
    assert "more than" in err(bomb)


def test_non_utf8_bytes():
    with pytest.raises(SpecError, match="not valid UTF-8"):
        parse_spec(b"name: \xff\xfe\n", "x.yaml")


def test_yaml_loader_reads_yaml12_scalars():
    data, lines = load_yaml("a: 1e6\nb: yes\nc: .5\nd: '1e3'\ne: 0x10\n")
    assert data == {"a": 1e6, "b": "yes", "c": 0.5, "d": "1e3", "e": 16}
    assert lines[("c",)] == 3


def test_evaluator_functions_and_bounds():
    assert evaluate("sqrt(g/l)*2*pi", {"g": 9.81, "l": 1.0}) == pytest.approx(2 * 3.141592653589793 * 9.81**0.5)
    for bad in ("x.__class__", "[1, 2]", "a if b else c", "f(x=1)", "1" + "+1" * 600):
        with pytest.raises(ExprError):
            evaluate(bad, {"x": 1.0, "a": 1.0, "b": 1.0, "c": 1.0})


def test_json_schema_is_complete():
    schema = json_schema()
    props = schema["properties"]
    for key in ("name", "model", "reference", "weights", "limits", "solver", "support"):
        assert key in props
    assert schema["additionalProperties"] is False
