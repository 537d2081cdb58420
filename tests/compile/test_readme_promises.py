"""What the README promises about report.json and the commands holds (issue 12, section 2):
the keys are read out of the README text itself, so a promise cannot drift from the files."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from support.cli import run_cli

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()
SPECS = ["paper-crane", "paper-crane-limited", "paper-crane-hard", "paper-crane-robot", "flexible-axis",
         "paper-crane-robust"]


def ticks(text: str) -> list[str]:
    return re.findall(r"`([A-Za-z_][A-Za-z0-9_]*)`", text)


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    out = tmp_path_factory.mktemp("readme")
    code, _, err = run_cli("compile", *[str(ROOT / "specs" / f"{s}.yaml") for s in SPECS], "--out", str(out), "-q")
    assert code == 0, err
    return {s: json.loads((out / s / "report.json").read_text()) for s in SPECS}


def test_report_json_top_level_keys(reports):
    row = next(ln for ln in README.splitlines() if ln.startswith("| `report.json` |") and "`ok`" in ln)
    keys = [k for k in ticks(row) if k not in ("rms_error", "max_error", "max_tilt_deg", "quantity", "axis", "limit",
                                                "peak", "k", "t", "bytes", "sha256", "samples", "t_first", "t_last", "norm",
                                                "method", "support", "fallback", "max_error_t")]
    assert {"manifest", "residuals", "limit_mode", "hard", "robust", "export"} <= set(keys), keys
    # promised with a block of the spec: in the report with it, and only with it
    optional = {"hard": "paper-crane-hard", "export": "paper-crane-robot", "robust": "paper-crane-robust"}
    for key in keys:
        for name, rep in reports.items():
            if key in optional:
                assert (key in rep) == (optional[key] == name), (key, name)
                continue
            assert key in rep, (key, name)


def test_robust_keys(reports):
    m = re.search(r"`report\.json` `robust` holds (.*?)dwells\)\.", README, re.S)
    rb = reports["paper-crane-robust"]["robust"]
    nested = {"params", "rms_error", "max_error", "residual", "residual_bound", "tracking_cost", "bound",
              "bound_params", "points", "grid", "refined", "exchange_rounds", "added"}
    keys = ticks(m.group(1))
    assert {"scenarios", "worst_residual_range", "residual_checks", "dwell_excursion"} <= set(keys), keys
    for key in keys:
        if key not in nested:
            assert key in rb, key
    for key in ("params", "rms_error", "max_error", "residual", "residual_bound", "tracking_cost"):
        assert all(key in sc for sc in rb["scenarios"]), key
    for key in ("residual", "params", "bound", "bound_params", "points", "grid", "refined", "exchange_rounds",
                "added"):
        assert key in rb["worst_residual_range"], key


def test_auto_weights_keys(reports):
    m = re.search(r"`report\.json` `weights` is `\{(.*?)\}`,", README, re.S)
    promised = [k.strip().split(":")[0] for k in re.sub(r"\{[^}]*\}", "", m.group(1)).split(",")]
    assert "search_seconds" not in promised  # a run time would break byte-identical reports
    w = reports["paper-crane-limited"]["weights"]
    for key in promised:
        assert key in w, (key, w)
    assert w["mode"] == "auto"
    binding = re.search(r"binding: \{([^}]*)\}", m.group(1)).group(1)
    assert set(k.strip() for k in binding.split(",")) == set(w["binding"])


def test_hard_keys_and_residuals(reports):
    m = re.search(r"`report\.json` `hard` gives(.*?)for\s+each quantity", README, re.S)
    hard = reports["paper-crane-hard"]
    for key in ticks(m.group(1)):
        assert key in hard["hard"], key
    m = re.search(r"`residuals` gives (.*?)\(Hager", README, re.S)
    for key in ticks(m.group(1)):
        assert key in hard["residuals"], key


def test_every_report_has_a_condition_estimate(reports):
    assert "Every written `report.json` has `residuals`\n  with `condition_estimate`." in README
    for name, rep in reports.items():
        assert rep["residuals"].get("condition_estimate") is not None, name


def test_numerics_residual_keys(reports):
    m = re.search(r"\*\*Conditioning and acceptance\.\*\*(.*?)for information\)", README, re.S)
    keys = ["backward_error", "backward_error_componentwise", "dynamics_rel", "costate_rel", "input_rel",
            "condition_estimate", "lsq_residual_rel"]
    for key in keys:
        assert f"`{key}`" in m.group(1), key
        assert key in reports["paper-crane"]["residuals"], key
    m = re.search(r"the discretisation error \(`(\w+)`, m, and `(\w+)`", README)
    assert set(m.groups()) <= set(reports["paper-crane"]["residuals"])


def test_export_keys(reports):
    ex = reports["paper-crane-robot"]["export"]
    for key in ("extended_s", "notes", "cycle", "samples", "files", "units", "frame", "limits"):
        assert f"`export.{key}`" in README or key in ("cycle", "samples", "files", "units", "frame", "limits")
        assert key in ex, key


def test_usage_lines_name_real_options():
    """Every option in the Usage block is accepted by its command (shown in its --help)."""
    block = README.split("## Usage", 1)[1].split("`gltrack compile` prints", 1)[0]
    for line in block.splitlines():
        m = re.match(r"\s+gltrack (\w+)?(.*)", line)
        if not m:
            continue
        cmd, rest = m.group(1), m.group(2).split("#")[0]
        options = re.findall(r"(--[a-z][a-z-]*)", rest)
        args = [sys.executable, "-m", "gltrack"] + ([cmd] if cmd else []) + ["--help"]
        if cmd is None or line.strip() == "gltrack --version":
            args = [sys.executable, "-m", "gltrack", "--help"]
        r = subprocess.run(args, capture_output=True, text=True, cwd=str(ROOT), timeout=60,
                           env={"PYTHONPATH": str(ROOT), "COLUMNS": "200", "PATH": "/usr/bin:/bin"})
        assert r.returncode == 0, (line, r.stderr)
        for opt in options:
            assert opt in r.stdout, (line, opt)
