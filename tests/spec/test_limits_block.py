"""The weights and limits blocks of a spec: one error per path, message matched."""

from __future__ import annotations

import pytest
from support.cli import invoke
from support.limits import paper_spec


@pytest.mark.parametrize("weights, limits, message", [
    ("5", "{}", "weights: must be 'auto', {mode: auto, ratio: R} or a mapping with mu1, mu2"),
    ("{mode: manual}", "{}", "weights.mode: must be one of 'auto', got 'manual'"),
    ("{mode: auto, ratio: -1}", "{}", "weights.ratio: must be > 0"),
    ("{mode: auto, range: [1, 0.1]}", "{}", "weights.range: must be [lo, hi] with lo < hi"),
    ("{mode: auto, mu1: 1}", "{}", "weights.mu1: unknown key"),
    ("{mu1: 1.0e-3, mu2: 1.0e-3}", "{norm: true, velocity: {xT: 1}}",
     "limits: with norm: true, velocity must be one number"),
    ("{mu1: 1.0e-3, mu2: 1.0e-3}", "{position: {xT: [1, 0]}}", "limits.position: xT: must be [lo, hi] with lo < hi"),
    ("{mu1: 1.0e-3, mu2: 1.0e-3}", "{position: {zT: [0, 1]}}", "limits.position.zT: unknown input axis 'zT'"),
    ("{mu1: 1.0e-3, mu2: 1.0e-3}", "{position: {xT: [0]}}", "limits.position.xT: List should have at least 2 items"),
    ("{mu1: 1.0e-3, mu2: 1.0e-3}", "{enforce: soft}", "limits.enforce: must be one of 'check' or 'hard', got 'soft'"),
    ("{mu1: 1.0e-3, mu2: 1.0e-3}", "{norm: 1}", "limits.norm: Input should be a valid boolean"),
    ("auto", "{velocity: 1, enforce: hard}", "limits.enforce: enforce: hard minimises the tracking error with the given"),
    ("{mu1: 1.0e-3, mu2: 1.0e-3, mu3: 1.0e-4}", "{}\nsupport: 5", "support 5 is too short for derivative weights up to order 3"),
])
def test_spec_errors(tmp_path, weights, limits, message):
    spec = paper_spec(tmp_path, "bad", weights, limits, dt=0.02)
    code, _, err = invoke("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 2, err
    assert message in err, err
    assert err.count("\n") == 1 and "bad.yaml:" in err


def test_mu3_support_too_short(tmp_path):
    spec = paper_spec(tmp_path, "short", "{mu1: 1.0e-3, mu2: 5.0e-4, mu3: 2.0e-4}", "{}\nsupport: 5", dt=0.02)
    code, _, err = invoke("compile", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 2 and "support 5 is too short for derivative weights up to order 3: needs >= 7" in err
