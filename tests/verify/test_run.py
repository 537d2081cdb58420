"""gltrack.verify on compiled folders: consistency, baselines, sweeps, metrics."""

from __future__ import annotations

import numpy as np
import pytest
from support.verify import SHORT_LINEAR, compile_to

from gltrack.errors import OptionError
from gltrack.io.outdir import load_output
from gltrack.verify.run import VerifyOptions, contour_distance, model_params, parse_sweep, rest_start, verify_output


@pytest.fixture(scope="module")
def crane(tmp_path_factory):
    return load_output(compile_to(tmp_path_factory.mktemp("v")))


@pytest.mark.parametrize("interp,tol,sway", [("quintic", 1e-6, 1e-4), ("cubic", 1e-5, 1e-3),
                                             ("linear", 2e-4, 2e-2)])
def test_linear_model_simulation_reproduces_the_prediction(crane, interp, tol, sway):
    # a consistency check of the solve and the files: the written setpoints, played through the
    # model they were computed for, give the written prediction (to the interpolation's order)
    r = verify_output(crane, VerifyOptions(interp=interp, simulators=("linear",), settle=3.0))
    m = r.doc["simulators"]["linear"]
    assert m["max_dev_prediction"] < tol
    # the linear model ends at rest: (almost) no residual sway, as the GLS boundary conditions say
    assert m["residual_sway_deg"] < sway
    # deviation from the reference is the GLS tracking error the compiler reported
    assert m["max_dev_reference"] == pytest.approx(crane.report["metrics"]["max_error"], abs=tol)
    assert r.ok


def test_verify_document_has_the_promised_fields(crane):
    r = verify_output(crane, VerifyOptions(baselines=("zv", "zvd"), settle=3.0))
    d = r.doc
    assert set(d["simulators"]) == {"linear", "spherical"}
    for m in d["simulators"].values():
        for k in ("max_dev_reference", "rms_dev_reference", "max_dev_prediction", "max_tilt_deg",
                  "residual_sway_deg", "small_angle_ok", "checks", "ok"):
            assert k in m
    sph = d["simulators"]["spherical"]
    assert 0 < sph["max_dev_prediction"] < 5e-3  # nonlinear effects: small but not nothing
    assert sph["max_tilt_deg"] == pytest.approx(d["simulators"]["linear"]["max_tilt_deg"], rel=0.05)
    assert sph["constraint_error_max"] < 1e-9
    for k in ("zv", "zvd"):
        b = d["baselines"][k]
        assert b["shaper"]["kind"] == k
        # the shaped command leaves (almost) no sway on the nominal pendulum, but lags the reference
        assert b["simulators"]["linear"]["residual_sway_deg"] < 0.02
        assert b["simulators"]["spherical"]["max_dev_reference"] > 3 * sph["max_dev_reference"]
    assert d["baselines"]["zvd"]["shaper"]["delay_s"] == pytest.approx(2 * d["baselines"]["zv"]["shaper"]["delay_s"])


def test_tolerances_and_tilt_bound(crane):
    r = verify_output(crane, VerifyOptions(tol_prediction=1e-15, tilt_bound=0.5, settle=2.0))
    assert not r.ok
    assert any("linear: max_dev_prediction" in f for f in r.doc["failures"])
    assert any("small-angle bound" in w for w in r.doc["warnings"])
    assert r.doc["simulators"]["spherical"]["small_angle_ok"] is False


def test_sweep_nominal_point_equals_the_plain_run_and_mismatch_costs(crane):
    sw = parse_sweep("length=-10%:+10%:3", model_params(crane.model))
    r = verify_output(crane, VerifyOptions(sweeps=(sw,), baselines=("zvd",), settle=3.0,
                                           simulators=("spherical",), sweep_simulators=("spherical",)))
    s = r.doc["sweeps"][0]
    assert s["values"] == pytest.approx([0.9, 1.0, 1.1])
    nominal = s["gls"]["spherical"][1]
    assert nominal["max_dev_reference"] == pytest.approx(r.doc["simulators"]["spherical"]["max_dev_reference"])
    for end in (0, 2):
        assert s["gls"]["spherical"][end]["residual_sway_deg"] > 2 * nominal["residual_sway_deg"]
        assert s["gls"]["spherical"][end]["max_dev_reference"] > nominal["max_dev_reference"]
    # ZVD is the robust one: at +-10 % it keeps the sway below what the GLS feedforward leaves
    for end in (0, 2):
        assert s["baselines"]["zvd"]["spherical"][end]["residual_sway_deg"] < \
            s["gls"]["spherical"][end]["residual_sway_deg"]


def test_parse_sweep_forms_and_errors():
    p = {"length": 2.0, "damping": 0.0}
    assert parse_sweep("length=-10%:+10%:3", p).values == pytest.approx([1.8, 2.0, 2.2])
    assert parse_sweep("damping=0:0.4:3", p).values == pytest.approx([0.0, 0.2, 0.4])
    for bad in ("length", "mass=-1%:1%:3", "length=-1%:1:3", "damping=-10%:10%:3", "length=1:2:1"):
        with pytest.raises(OptionError):
            parse_sweep(bad, p)


def test_linear_type_model_skips_the_pendulum_and_sweeps_its_params(tmp_path):
    out = load_output(compile_to(tmp_path, SHORT_LINEAR, "axis"))
    sw = parse_sweep("wn=-5%:+5%:3", model_params(out.model))
    r = verify_output(out, VerifyOptions(simulators=("linear", "spherical"), baselines=("zv",), sweeps=(sw,)))
    assert set(r.doc["simulators"]) == {"linear"}
    assert "spherical" in r.doc["skipped"] and "baseline zv" in r.doc["skipped"]
    m = r.doc["simulators"]["linear"]
    assert m["max_dev_prediction"] < 1e-5 and m["residual_sway_deg"] is None and m["max_tilt_deg"] is None
    s = r.doc["sweeps"][0]["gls"]["linear"]
    assert s[0]["residual_dev"] > 10 * s[1]["residual_dev"]


def test_rest_start_is_the_perturbed_equilibrium(crane):
    from gltrack.verify.run import perturbed_model

    m = perturbed_model(crane, "length", 1.3)
    x0 = rest_start(m, crane.states[0], crane.pos[0])
    assert np.allclose(m.A @ x0 + m.B @ crane.pos[0], 0, atol=1e-12)


def test_contour_distance():
    W = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    P = np.array([[0.5, 0.2], [1.3, 0.5], [2.0, 2.0], [0.5, 0.0]])
    assert contour_distance(P, W) == pytest.approx([0.2, 0.3, np.sqrt(2.0), 0.0])
