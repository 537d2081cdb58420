"""compile_one: one spec from file to folder, its exit status and one-line messages, and
which files it leaves (all of them, or none)."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest
from support.verify import SHORT_CRANE, write_spec

from gltrack.compile.batch import Outcome, compile_one
from gltrack.errors import ExitStatus, SpecError

FILES = {"setpoints.csv", "trajectory.csv", "setpoints.json", "report.json", "spec.yaml"}

UNMOVABLE = ("model:\n  type: linear\n  states: [a, b]\n  inputs: [u]\n"
             "  A: [[-1, 0], [0, -1]]\n  B: [[1], [0]]\n  outputs: [b]\n"
             "reference: {dt: 0.01, dwell: 1.0, waypoints: [[0], [1]], speeds: 0.5}\n"
             "weights: {mu1: 1.0e-3, mu2: 1.0e-3}\n")


def test_ok_writes_the_set_and_says_nothing(tmp_path):
    spec = write_spec(tmp_path, SHORT_CRANE, "ok")
    out = tmp_path / "out"
    o = compile_one(spec, out, None)
    assert isinstance(o, Outcome)
    assert o.status == ExitStatus.OK == 0 and o.messages == [] and o.path == str(spec)
    assert sorted(p.name for p in out.iterdir()) == ["ok"]
    assert {p.name for p in (out / "ok").iterdir()} == FILES
    brief, result, elapsed = o.data
    rep = json.loads((out / "ok" / "report.json").read_text())
    assert brief.name == "ok" and result.report["n"] == rep["n"] and result.report["samples"] == rep["n"] and elapsed > 0
    assert [c.as_dict() for c in result.limits] == rep["limits"] and result.metrics == rep["metrics"]
    assert (out / "ok" / "spec.yaml").read_bytes() == spec.read_bytes()
    assert o.row == (str(spec), o.data, ExitStatus.OK)
    # what a worker process sends back
    back = pickle.loads(pickle.dumps(o))
    assert back.status == o.status and back.data[1].report == o.data[1].report


def test_a_limit_violation_is_exit_1_with_the_files_written(tmp_path):
    text = SHORT_CRANE.replace("limits: {{velocity: 1.5, acceleration: 12.0}}", "limits: {{velocity: 0.2, acceleration: 12.0}}")
    spec = write_spec(tmp_path, text, "tight")
    out = tmp_path / "out"
    o = compile_one(spec, out, None)
    assert o.status == ExitStatus.LIMIT_VIOLATED == 1
    assert {p.name for p in (out / "tight").iterdir()} == FILES
    rep = json.loads((out / "tight" / "report.json").read_text())
    assert rep["ok"] is False and len(o.messages) == len(rep["violations"]) >= 1
    # the written file shows the violation the message names
    data = np.loadtxt(out / "tight" / "setpoints.csv", delimiter=",", skiprows=1)
    assert np.abs(data[:, 3]).max() > 0.2  # column xT_vel
    for msg, v in zip(o.messages, rep["violations"]):
        assert msg.startswith(f"{spec}: limit violated: {v['axis']} {v['quantity']} peak") and "\n" not in msg


def test_a_bad_spec_is_exit_2_one_message_nothing_written(tmp_path):
    spec = write_spec(tmp_path, SHORT_CRANE.replace("dt: 0.02", "dt: -0.02"), "bad")
    out = tmp_path / "out"
    o = compile_one(spec, out, None)
    assert o.status == ExitStatus.INVALID_INPUT == 2 and o.data is None
    assert len(o.messages) == 1 and o.messages[0].startswith(f"{spec}:") and "reference.dt" in o.messages[0]
    assert not out.exists()
    with pytest.raises(SpecError):
        compile_one(spec, out, None, raise_errors=True)
    assert not out.exists()


def test_a_failed_solve_is_exit_3_naming_the_spec_nothing_written(tmp_path):
    spec = tmp_path / "unmovable.yaml"
    spec.write_text(UNMOVABLE)
    out = tmp_path / "out"
    o = compile_one(spec, out, None)
    assert o.status == ExitStatus.SOLVE_FAILED == 3 and o.data is None
    assert len(o.messages) == 1 and o.messages[0].startswith(f"{spec}: ") and "\n" not in o.messages[0]
    assert not (out / "unmovable").exists()


def test_an_unknown_solver_is_exit_2(tmp_path):
    spec = write_spec(tmp_path, SHORT_CRANE, "s")
    o = compile_one(spec, tmp_path / "out", "magic")
    assert o.status == 2 and "solver 'magic' is not available" in o.messages[0]
    assert not (tmp_path / "out").exists()


def test_a_long_program_gives_the_same_bytes_with_one_solve_thread_or_two(tmp_path, monkeypatch):
    """A program long enough for the two-sided elimination (two threads in a compile alone,
    one in a ``--jobs`` worker): every file the same bytes either way."""
    from gltrack.gls import banded  # noqa: PLC0415

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[2] / "bench"))
    from long_spec import spec as long_spec  # noqa: PLC0415

    path = tmp_path / "long.yaml"
    path.write_text(long_spec(22))  # n = 9 148 samples: 45 740 unknowns per axis
    outs = []
    for threads in (1, 2):
        out = tmp_path / f"out{threads}"
        assert compile_one(path, out, None, solve_threads=threads).status == 0
        outs.append({p.name: p.read_bytes() for p in sorted((out / "long-22").iterdir())})
    assert outs[0] == outs[1]
    rep = json.loads(outs[1]["report.json"])
    assert rep["n"] * 5 >= banded.TWO_SIDED_FROM  # two-sided indeed
