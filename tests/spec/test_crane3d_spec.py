"""``type: crane3d`` in the spec: what it accepts and what it refuses (one line, exit 2)."""

from __future__ import annotations

import numpy as np
import pytest
from support.export import write
from support.paper import ROOT

from gltrack.errors import SpecError
from gltrack.spec.build import load_spec

BASE = (ROOT / "tests" / "data" / "crane3d-hoist.yaml").read_text()


def test_compiles_to_a_hoist_plan_and_a_time_varying_problem(tmp_path):
    compiled = load_spec(write(tmp_path, BASE))
    pr = compiled.problem
    assert pr.model.kind == "crane3d" and pr.model.time_varying
    assert pr.model.inputs == ("xT", "yT") and pr.reference.xi.shape[1] == 2
    assert pr.reference3.xi.shape[1] == 3
    # the plan follows l = height - z: at rest at both ends, at the waypoints' rope lengths
    l0, lf = pr.hoist.length(pr.reference.t[[0, -1]])
    assert l0 == pytest.approx(1.0) and lf == pytest.approx(1.8)
    # blends sized by the l limits: acceleration 1.0 m/s^2, jerk 10 m/s^3
    assert np.all(pr.hoist.widths >= 0.5 - 1e-12)


@pytest.mark.parametrize("old,new,path,words", [
    ("[0, 0, 2.0]", "[0, 0, 3.0]", "reference.waypoints[0][2]", "not below the rope's suspension point"),
    ("[0, 0, 2.0]", "[0, 0]", "reference.waypoints[0]", "needs 3 coordinates"),
    ("  jerk: {l: 10.0}", "  jerk: {z: 10.0}", "limits.jerk.z", "unknown input axis 'z'"),
    ("weights: {mu1: 0.5e-3, mu2: 0.5e-3}", "weights: auto", "weights", "not available for crane3d"),
    ("  position: {l: [0.5, 2.5]}", "  position: {l: [0.5, 2.5]}\n  enforce: hard", "limits.enforce",
     "not available for crane3d"),
])
def test_refusals_name_the_key(tmp_path, old, new, path, words):
    assert old in BASE
    with pytest.raises(SpecError) as ei:
        load_spec(write(tmp_path, BASE.replace(old, new)))
    assert ei.value.path == path, str(ei.value)
    assert words in str(ei.value)


def test_unknown_param_is_refused(tmp_path):
    with pytest.raises(SpecError) as ei:
        load_spec(write(tmp_path, BASE.replace("height: 3.0", "height: 3.0, length: 1.0")))
    assert "unknown key" in str(ei.value)
