"""report.html says what each number is (issue 12, section 2): which stream a limit was
checked on, the weights in words, peak/limit as in the CLI, baselines and sweeps that break
a limit or a tolerance marked."""

from __future__ import annotations

import html
import json
import re

from gltrack.report.html import build_report

REPORT = {
    "ok": True, "spec": "s", "spec_file": "s.yaml", "spec_sha256": "0" * 64, "gltrack_version": "0", "model": "crane2d",
    "n": 703, "dt": 0.01, "duration": 7.02,
    "weights": {"mode": "auto", "mu1": 0.0016, "mu2": 0.0016, "ratio": 1.0, "solves": 10,
                "binding": {"quantity": "acceleration", "axis": "xT", "k": 311, "t": 3.11, "limit": 3.0, "peak": 2.987}},
    "metrics": {"rms_error": 0.0028, "max_error": 0.0124, "max_tilt_deg": 5.5},
    "limits": [
        {"quantity": "acceleration", "axis": "xT", "limit": 3.0, "peak": 2.987, "k": 311, "t": 3.11, "ok": True},
        {"quantity": "acceleration", "axis": "xT", "limit": 3.0, "peak": 2.9901, "k": 777, "t": 3.108, "ok": True,
         "stream": "cycle", "cycle": 0.004},
    ],
    "export": {"cycle": 0.004},
}
BASE = {"shaper": {"delay_s": 1.15}, "within_limits": False, "duration": 8.2,
        "limits": [{"quantity": "acceleration", "axis": "xT", "limit": 3.0, "peak": 114.0, "k": 1, "t": 1, "ok": False},
                   {"quantity": "velocity", "axis": "xT", "limit": 0.5, "peak": 0.26, "k": 1, "t": 1, "ok": True}],
        "simulators": {"linear": {"max_dev_reference": 0.14}}}
ROW = {"max_dev_reference": 0.02, "residual_sway_deg": 0.5}
VERIFY = {
    "ok": True, "interpolation": "quintic", "settle_s": 5.0,
    "tolerances": {"sway_deg": 1.0}, "simulators": {"linear": {"max_dev_reference": 0.0124, "ok": True}},
    "baselines": {"zv": BASE},
    "sweeps": [{"param": "length", "nominal": 1.316, "values": [1.1844, 1.316], "relative": [-0.1, 0.0],
                "gls": {"spherical": [{"max_dev_reference": 0.022, "residual_sway_deg": 1.16}, ROW]},
                "baselines": {}}],
}


def text_of(page: str) -> str:
    return " ".join(html.unescape(re.sub(r"<[^>]+>", " ", page)).split())


def page() -> str:
    return build_report({"report.json": json.dumps(REPORT), "verify.json": json.dumps(VERIFY)})


def test_each_limit_says_where_it_was_checked():
    t = text_of(page())
    assert "xT acceleration solve grid (0.01 s) 2.987 / 3 m/s² 3.11 OK" in t, t
    assert "xT acceleration controller stream (0.004 s cycle) 2.99 / 3 m/s² 3.108 OK" in t, t


def test_weights_are_words_not_a_dict():
    t = text_of(page())
    assert "{" not in t.split("weights:")[1].split("predicted")[0], t
    assert ("mu1 = 0.0016, mu2 = 0.0016 (automatic, the smallest meeting every limit: ratio mu1/mu2 = 1; 10 solves; "
            "binding limit: acceleration of xT at t = 3.11 s, peak 2.987 against 3 m/s²)") in t, t


def test_baseline_breaking_a_limit_is_marked_as_peak_over_limit():
    p = page()
    assert '<span class="fail">114 / 3 m/s² (exceeds the limit 38×)</span>' in p, p
    assert "ZV: the shaped command breaks the machine limits" in text_of(p)
    assert "peak acc / limit" in p and "0.26 / 0.5 m/s" in p


def test_sweep_above_the_sway_tolerance_is_flagged():
    p = page()
    assert '<span class="fail">1.16</span>' in p
    t = text_of(p)
    assert "The GLS residual sway exceeds the 1° tolerance: GLS spherical 1.16° at length = 1.184 (-10.0%)." in t, t
    assert "Sensitivity: length (nominal 1.316 m)" in t and "length [m]" in t
